// ProxQP backend (proxsuite dense): proximal augmented Lagrangian, warm-started from the previous
// result; H and the rows are set once, each cycle updates only g and the bounds.
#include <cmath>
#include <proxsuite/proxqp/dense/dense.hpp>

#include "qp_solver.hpp"

namespace mpic {
namespace {

namespace pq = proxsuite::proxqp;

class ProxQpSolver final : public QpSolver {
 public:
  ProxQpSolver(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
               const SolverParameters& s)
      : n_(static_cast<int>(H.rows())), m_(static_cast<int>(A.rows())), qp_(n_, 0, rowsWithBounds(A, lb, ub)) {
    // Finite variable bounds become identity rows after the general rows.
    for (int i = 0; i < n_; ++i)
      if (std::isfinite(lb[i]) || std::isfinite(ub[i])) bounded_.push_back(i);
    const int rows = m_ + static_cast<int>(bounded_.size());
    C_.setZero(rows, n_);
    C_.topRows(m_) = A;
    for (std::size_t j = 0; j < bounded_.size(); ++j) C_(m_ + static_cast<int>(j), bounded_[j]) = 1.0;
    l_.setConstant(rows, -kQpInfinity);
    u_.setConstant(rows, kQpInfinity);
    qp_.settings.eps_abs = s.tolerance;
    qp_.settings.eps_rel = 0.0;
    qp_.settings.max_iter = s.max_iterations;
    qp_.settings.verbose = false;
    // The rows are in metres and metres per second: the default infeasibility threshold (1e-4) is coarser than
    // the bounds themselves and declares feasible problems infeasible.
    qp_.settings.eps_primal_inf = 1e-10;
    qp_.settings.eps_dual_inf = 1e-10;
    // proxsuite 0.8 reads out of bounds when asked to warm start before any solve: start cold.
    qp_.settings.initial_guess = pq::InitialGuessStatus::NO_INITIAL_GUESS;
    warm_ = s.warm_start;
    const Eigen::VectorXd g0 = Eigen::VectorXd::Zero(n_);
    H_ = H;
    qp_.init(H, g0, proxsuite::nullopt, proxsuite::nullopt, C_, l_, u_);
  }

  QpResult solve(const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                 const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA, Eigen::VectorXd& x,
                 double /*time_limit_s: not interruptible, bounded by max_iterations*/, int max_iterations) override {
    qp_.settings.max_iter = max_iterations;
    l_.head(m_) = lbA.cwiseMax(-kQpInfinity);
    u_.head(m_) = ubA.cwiseMin(kQpInfinity);
    for (std::size_t j = 0; j < bounded_.size(); ++j) {
      l_[m_ + static_cast<int>(j)] = std::max(lb[bounded_[j]], -kQpInfinity);
      u_[m_ + static_cast<int>(j)] = std::min(ub[bounded_[j]], kQpInfinity);
    }
    if (new_H_ || new_C_)
      qp_.update(new_H_ ? proxsuite::optional<pq::dense::MatRef<double>>(H_) : proxsuite::nullopt, g,
                 proxsuite::nullopt, proxsuite::nullopt,
                 new_C_ ? proxsuite::optional<pq::dense::MatRef<double>>(C_) : proxsuite::nullopt, l_, u_);
    else
      qp_.update(proxsuite::nullopt, g, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, l_, u_);
    new_H_ = new_C_ = false;
    qp_.solve();
    QpResult res;
    res.iterations = static_cast<int>(qp_.results.info.iter);
    switch (qp_.results.info.status) {
      case pq::QPSolverOutput::PROXQP_SOLVED:
        x = qp_.results.x;
        if (warm_) qp_.settings.initial_guess = pq::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
        res.outcome = QpOutcome::Solved;
        break;
      case pq::QPSolverOutput::PROXQP_MAX_ITER_REACHED: res.outcome = QpOutcome::MaxIterations; break;
      case pq::QPSolverOutput::PROXQP_PRIMAL_INFEASIBLE:
      case pq::QPSolverOutput::PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: res.outcome = QpOutcome::Infeasible; break;
      default: res.outcome = QpOutcome::Failed;
    }
    return res;
  }

  void updateMatrices(const Eigen::MatrixXd* H, const Eigen::MatrixXd* A) override {
    if (H) H_ = *H;
    if (A) C_.topRows(m_) = *A;
    new_H_ = new_H_ || H;
    new_C_ = new_C_ || A;
  }

 private:
  static int rowsWithBounds(const Eigen::MatrixXd& A, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub) {
    int rows = static_cast<int>(A.rows());
    for (int i = 0; i < lb.size(); ++i)
      if (std::isfinite(lb[i]) || std::isfinite(ub[i])) ++rows;
    return rows;
  }

  int n_, m_;
  pq::dense::QP<double> qp_;
  bool warm_ = true;
  std::vector<int> bounded_;
  Eigen::MatrixXd C_, H_;
  bool new_H_ = false, new_C_ = false;  // replaced since the last solve
  Eigen::VectorXd l_, u_;
};

}  // namespace

std::unique_ptr<QpSolver> makeProxQp(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const Eigen::VectorXd& lb,
                                     const Eigen::VectorXd& ub, const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA,
                                     const SolverParameters& settings) {
  (void)lbA;
  (void)ubA;
  return std::make_unique<ProxQpSolver>(H, A, lb, ub, settings);
}

}  // namespace mpic
