// eiquadprog backend: Goldfarb-Idnani dual active set with the inverse Cholesky factor of the constant
// Hessian computed once. Two-sided rows become one-sided rows CI x + ci0 >= 0, finite sides only.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <eiquadprog/eiquadprog-fast.hpp>
#include <vector>

#include "qp_solver.hpp"

namespace mpic {
namespace {

class EiquadprogSolver final : public QpSolver {
 public:
  EiquadprogSolver(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const Eigen::VectorXd& lb,
                   const Eigen::VectorXd& ub, const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA,
                   const SolverParameters& s)
      : H_(H) {
    const int n = static_cast<int>(H.rows());
    // Sides: +1 for "row >= lower", -1 for "row <= upper"; index < n is a variable bound.
    auto add = [&](int index, bool variable, double sign) { sides_.push_back({index, variable, sign}); };
    for (int i = 0; i < n; ++i) {
      if (std::isfinite(lb[i])) add(i, true, 1.0);
      if (std::isfinite(ub[i])) add(i, true, -1.0);
    }
    for (int r = 0; r < A.rows(); ++r) {
      if (std::isfinite(lbA[r])) add(r, false, 1.0);
      if (std::isfinite(ubA[r])) add(r, false, -1.0);
    }
    const int p = static_cast<int>(sides_.size());
    CI_.setZero(p, n);
    for (int j = 0; j < p; ++j) {
      const Side& sd = sides_[j];
      if (sd.variable)
        CI_(j, sd.index) = sd.sign;
      else
        CI_.row(j) = sd.sign * A.row(sd.index);
    }
    ci0_.setZero(p);
    CE_.resize(0, n);
    ce0_.resize(0);
    llt_.compute(H);
    J0_ = llt_.matrixU().solve(Eigen::MatrixXd::Identity(n, n));  // L^-T, what the solver starts from
    qp_.reset(n, 0, p);
    qp_.setMaxIter(s.max_iterations);
    qp_.is_inverse_provided_ = true;
    qp_.m_J = J0_;
    negate_gradient_ = providedInverseFlipsSign();
    g_.setZero(n);
  }

  QpResult solve(const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                 const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA, Eigen::VectorXd& x,
                 double /*time_limit_s: not interruptible, bounded by max_iterations*/, int max_iterations) override {
    qp_.setMaxIter(max_iterations);
    for (std::size_t j = 0; j < sides_.size(); ++j) {
      const Side& sd = sides_[j];
      const double bound =
          sd.sign > 0 ? (sd.variable ? lb[sd.index] : lbA[sd.index]) : (sd.variable ? ub[sd.index] : ubA[sd.index]);
      ci0_[j] = -sd.sign * std::clamp(bound, -kQpInfinity, kQpInfinity);  // sign·(row) − sign·bound >= 0
    }
    qp_.m_J = J0_;  // the solver rotates J in place during a solve
    if (negate_gradient_)
      g_ = -g;
    else
      g_ = g;
    const auto status = qp_.solve_quadprog(H_, g_, CE_, ce0_, CI_, ci0_, x);
    QpResult res;
    res.iterations = qp_.getIteratios();
    switch (status) {
      case eiquadprog::solvers::EIQUADPROG_FAST_OPTIMAL: res.outcome = QpOutcome::Solved; break;
      case eiquadprog::solvers::EIQUADPROG_FAST_MAX_ITER_REACHED: res.outcome = QpOutcome::MaxIterations; break;
      case eiquadprog::solvers::EIQUADPROG_FAST_INFEASIBLE:
      case eiquadprog::solvers::EIQUADPROG_FAST_UNBOUNDED:  // eiquadprog's word for "no primal step exists"
        res.outcome = QpOutcome::Infeasible;
        break;
      default: res.outcome = QpOutcome::Failed;
    }
    return res;
  }

  void updateMatrices(const Eigen::MatrixXd* H, const Eigen::MatrixXd* A) override {
    if (H) {
      H_ = *H;
      llt_.compute(H_);  // in place: the factor's storage has this size already
      J0_.setIdentity();
      llt_.matrixU().solveInPlace(J0_);
    }
    if (A)
      for (std::size_t j = 0; j < sides_.size(); ++j)
        if (!sides_[j].variable) CI_.row(static_cast<int>(j)) = sides_[j].sign * A->row(sides_[j].index);
  }

 private:
  // eiquadprog 1.3.2 starts from x = +H⁻¹g instead of −H⁻¹g when the inverse factor is provided (its
  // optimised unconstrained step skips the negation); g is not used after that start, so passing −g
  // compensates. Probed on a 1-D problem so that a fixed release needs no change here.
  static bool providedInverseFlipsSign() {
    eiquadprog::solvers::EiquadprogFast probe;
    const Eigen::MatrixXd H = Eigen::MatrixXd::Identity(1, 1), CE(0, 1), CI(0, 1);
    const Eigen::VectorXd g = Eigen::VectorXd::Ones(1), ce0(0), ci0(0);
    Eigen::VectorXd x(1);
    probe.reset(1, 0, 0);
    probe.is_inverse_provided_ = true;
    probe.m_J = H;
    probe.solve_quadprog(H, g, CE, ce0, CI, ci0, x);
    return x[0] > 0.0;
  }

  struct Side {
    int index;
    bool variable;
    double sign;
  };
  Eigen::MatrixXd H_, CI_, CE_, J0_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd ci0_, ce0_, g_;
  bool negate_gradient_ = false;
  std::vector<Side> sides_;
  eiquadprog::solvers::EiquadprogFast qp_;
};

}  // namespace

std::unique_ptr<QpSolver> makeEiquadprog(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const Eigen::VectorXd& lb,
                                         const Eigen::VectorXd& ub, const Eigen::VectorXd& lbA,
                                         const Eigen::VectorXd& ubA, const SolverParameters& settings) {
  return std::make_unique<EiquadprogSolver>(H, A, lb, ub, lbA, ubA, settings);
}

}  // namespace mpic
