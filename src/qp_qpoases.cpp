// qpOASES backend: online active set, hot-started each cycle from the previous working set.
#include <Eigen/Cholesky>
#include <cmath>
#include <qpOASES.hpp>

#include "qp_solver.hpp"

namespace mpic {
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void finite(const Eigen::VectorXd& in, Eigen::VectorXd& out) {
  out = in.cwiseMax(-kQpInfinity).cwiseMin(kQpInfinity);
}

// qpOASES reports through one global message handler whose visibility any QProblem's printLevel (set at
// construction, or reset when one is destroyed) changes for all: a real-time loop must not print, so every
// solve hides it again (three stores).
void quiet() {
  qpOASES::MessageHandling* handler = qpOASES::getGlobalMessageHandler();
  handler->setErrorVisibilityStatus(qpOASES::VS_HIDDEN);
  handler->setWarningVisibilityStatus(qpOASES::VS_HIDDEN);
  handler->setInfoVisibilityStatus(qpOASES::VS_HIDDEN);
}

class QpOasesSolver final : public QpSolver {
 public:
  QpOasesSolver(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const SolverParameters& s)
      : H_(H),
        A_(A),
        Hm_(static_cast<int>(H.rows()), static_cast<int>(H.cols()), static_cast<int>(H.cols()), H_.data()),
        Am_(static_cast<int>(A.rows()), static_cast<int>(A.cols()), static_cast<int>(A.cols()), A_.data()),
        qp_(static_cast<int>(H.rows()), static_cast<int>(A.rows()), qpOASES::HST_POSDEF),
        warm_(s.warm_start) {
    // qpOASES keeps shallow copies of H and A: they live here. Its initial factor is computed once.
    const Eigen::LLT<Eigen::MatrixXd> llt(H);
    Rchol_ = llt.matrixU();
    quiet();
    qpOASES::Options options;
    options.printLevel = qpOASES::PL_NONE;
    options.enableRegularisation = qpOASES::BT_FALSE;  // H is positive definite by construction
    qp_.setOptions(options);
    lb_.resize(H.rows());
    ub_.resize(H.rows());
    lbA_.resize(A.rows());
    ubA_.resize(A.rows());
    x_.resize(H.rows());
  }

  QpResult solve(const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                 const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA, Eigen::VectorXd& x, double time_limit_s,
                 int max_iterations) override {
    quiet();
    finite(lb, lb_);
    finite(ub, ub_);
    finite(lbA, lbA_);
    finite(ubA, ubA_);
    qpOASES::int_t nwsr = max_iterations;
    // In: the CPU time allowed; out: the time taken (qpOASES stops its homotopy when it runs out).
    qpOASES::real_t cputime = time_limit_s;
    qpOASES::real_t* limit = std::isfinite(time_limit_s) ? &cputime : nullptr;
    qpOASES::returnValue rv;
    if (initialised_ && warm_ && changed_) {
      // New H or A: qpOASES refactors from the previous working set (the matrices are ours, no copy made).
      rv = qp_.hotstart(&Hm_, g.data(), &Am_, lb_.data(), ub_.data(), lbA_.data(), ubA_.data(), nwsr, limit);
    } else if (initialised_ && warm_) {
      rv = qp_.hotstart(g.data(), lb_.data(), ub_.data(), lbA_.data(), ubA_.data(), nwsr, limit);
    } else {
      rv = qp_.init(&Hm_, g.data(), &Am_, lb_.data(), ub_.data(), lbA_.data(), ubA_.data(), nwsr, limit, nullptr,
                    nullptr, nullptr, nullptr, factor_stale_ ? nullptr : Rchol_.data());
    }
    changed_ = false;
    QpResult res;
    res.iterations = static_cast<int>(nwsr);
    if (rv == qpOASES::SUCCESSFUL_RETURN) {
      qp_.getPrimalSolution(x_.data());
      x = x_;
      initialised_ = true;
      res.outcome = QpOutcome::Solved;
      return res;
    }
    if (rv == qpOASES::RET_MAX_NWSR_REACHED) {
      // Stopped part-way along the homotopy: the working set is that of an intermediate problem, a valid start
      // for the next hot start (starting cold instead would cost more than the budget every cycle).
      res.outcome = limit && nwsr < max_iterations ? QpOutcome::OverBudget : QpOutcome::MaxIterations;
      initialised_ = true;
      return res;
    }
    initialised_ = false;  // a failed homotopy leaves no usable working set: start afresh next time
    if (qp_.isInfeasible() || rv == qpOASES::RET_INIT_FAILED_INFEASIBILITY ||
        rv == qpOASES::RET_HOTSTART_STOPPED_INFEASIBILITY || rv == qpOASES::RET_QP_INFEASIBLE)
      res.outcome = QpOutcome::Infeasible;
    else
      res.outcome = QpOutcome::Failed;
    return res;
  }

  void updateMatrices(const Eigen::MatrixXd* H, const Eigen::MatrixXd* A) override {
    if (H) H_ = *H;  // same size: copied in place
    if (A) A_ = *A;
    changed_ = changed_ || H || A;
    factor_stale_ = factor_stale_ || H;
  }

 private:
  RowMajor H_, A_, Rchol_;
  qpOASES::SymDenseMat Hm_;  // qpOASES' views of H_ and A_
  qpOASES::DenseMatrix Am_;
  qpOASES::SQProblem qp_;
  bool changed_ = false;       // H or A replaced since the last solve
  bool factor_stale_ = false;  // H replaced once: Rchol_ no longer its factor (a cold start factors it itself)
  bool warm_;
  bool initialised_ = false;
  Eigen::VectorXd lb_, ub_, lbA_, ubA_, x_;
};

}  // namespace

std::unique_ptr<QpSolver> makeQpOases(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A,
                                      const SolverParameters& settings) {
  return std::make_unique<QpOasesSolver>(H, A, settings);
}

}  // namespace mpic
