// The dual active-set backend's solve (the method is described in qp_dual.hpp): the hot start on the kept active
// set, then the iterations of Goldfarb and Idnani's method until no row is violated, each within the iteration and
// time budgets.
#include "qp_dual.hpp"

namespace mpic {
namespace dual {

void DualActiveSet::takeBounds(const Eigen::VectorXd& lb, const Eigen::VectorXd& ub, const Eigen::VectorXd& lbA,
                               const Eigen::VectorXd& ubA) {
  const auto bound = [](double b) { return std::abs(b) >= kQpInfinity ? std::copysign(kInf, b) : b; };
  for (int i = 0; i < m_; ++i) {
    lo_[i] = bound(lbA[i]);
    hi_[i] = bound(ubA[i]);
  }
  checked_ = m_;  // the variable bounds are checked only where one is finite (the MPIC's hard problem: none)
  for (int j = 0; j < n_; ++j) {
    lo_[m_ + j] = bound(lb[j]);
    hi_[m_ + j] = bound(ub[j]);
    if (std::isfinite(lo_[m_ + j]) || std::isfinite(hi_[m_ + j])) checked_ = m_ + n_;
  }
}

void DualActiveSet::refreshIfDue() {
  if (stale_) {
    factorIfStale();
    refresh();
  } else if (changes_ >= kRefreshChanges && (q_ <= n_ / 4 || changes_ >= 4 * kRefreshChanges) &&
             work_used_ + refreshWork() <= work_limit_ && affordable(refresh_cost_, false, refreshWork())) {
    // Due: the drift comes from the rotations of adds and drops (a set that does not change does not drift), and
    // it is slow. The rebuild costs O(q n²) (5 ms at Np = 200 with 175 rows active), so it waits for a small
    // active set (or four times as many changes) and for the time left to cover it.
    refresh();
    affordable(refresh_cost_, true, 0.0);
  }
}

QpOutcome DualActiveSet::addViolated(int p, int sp, double slack, int& iterations) {
  double up = 0.0;  // the multiplier p builds up
  normal(p, sp);
  for (;;) {
    if (changes_left_ <= 0) return QpOutcome::MaxIterations;
    if (!affordable(iteration_cost_, iterations > 0, iterationWork())) return QpOutcome::OverBudget;
    ++iterations;
    --changes_left_;
    // Primal direction z = J₂ J₂ᵀ n_p, dual direction r = R⁻¹ J₁ᵀ n_p.
    project(p);
    const int f = n_ - q_;
    combine(q_, n_, d_, z_, false);  // z = J₂ d₂
    r_.head(q_) = d_.head(q_);
    upperSolve(r_);
    // Partial step: the first active multiplier to reach 0. Full step: p becomes active.
    double t1 = kInf;
    int l = -1;
    for (int k = 0; k < q_; ++k)
      if (r_[k] > 0.0 && u_[k] / r_[k] < t1) {
        t1 = u_[k] / r_[k];
        l = k;
      }
    const double zn = d_.tail(f).squaredNorm();  // zᵀ n_p
    const bool dependent = zn <= kDependentTolerance * d_.squaredNorm();
    const double t2 = dependent ? kInf : -slack / zn;
    const double t = std::min(t1, t2);
    if (!std::isfinite(t)) return QpOutcome::Infeasible;  // n_p: a nonnegative combination of the active normals
    u_.head(q_) -= t * r_.head(q_);
    up += t;
    if (!dependent) {
      x_ += t * z_;
      slack += t * zn;
    }
    if (t2 <= t1) {
      add(p, sp, up);
      return QpOutcome::Solved;
    }
    drop(l);
  }
}

QpResult DualActiveSet::solve(const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                              const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA, Eigen::VectorXd& x,
                              double time_limit_s, int max_iterations) {
  work_used_ = 0.0;
  out_of_work_ = false;
  QpResult res = solveWithin(g, lb, ub, lbA, ubA, x, time_limit_s, max_iterations);
  if (out_of_work_ && res.outcome == QpOutcome::OverBudget) res.outcome = QpOutcome::MaxIterations;
  res.work = work_used_;
  return res;
}

QpResult DualActiveSet::solveWithin(const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                                    const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA, Eigen::VectorXd& x,
                                    double time_limit_s, int max_iterations) {
  start_ = std::chrono::steady_clock::now();
  time_limit_s_ = time_limit_s;
  takeBounds(lb, ub, lbA, ubA);
  refreshIfDue();

  // Hot start: the equality-constrained optimum on the kept active set, reached in one exact step from the
  // previous solution (a point of the right scale: no cancellation against a far unconstrained optimum). Rows
  // freed this cycle and rows with a negative multiplier leave the set, most negative first, until every
  // multiplier is >= 0. An empty set gives the unconstrained optimum −H⁻¹ g.
  QpResult res;
  res.outcome = QpOutcome::OverBudget;  // what an early return says; the factors and the active set stay valid
  // max_iterations bounds the active-set changes: the iterations and the settles' drops (a kept set far from this
  // cycle's can take as many drops as it has rows, each O(n q)).
  changes_left_ = max_iterations;
  const auto stopped = [&](Settled s) {
    res.outcome = s == Settled::OutOfTime ? QpOutcome::OverBudget : QpOutcome::MaxIterations;
    return res;
  };
  if (!finite(x_)) x_.setZero();
  screened_ = false;  // this solve's bounds: no violation known yet
  for (int k = q_ - 1; k >= 0; --k)
    if (!std::isfinite(level(active_[k], side_[k]))) drop(k);
  if (const Settled s = timedSettle(g); s != Settled::Done) return stopped(s);

  int polished = 0;
  bool restarted = false;
  for (;;) {
    if (!finite(x_)) {
      // Broken by rounding (a nearly dependent active set, built up over many hot starts: measured at Np = 200 with
      // interior_point_after = 2, where the settle on the kept set gave ±inf). Its row values are ±inf or NaN, so
      // nothing can be concluded from it, infeasibility least of all: once per solve the active set is emptied and
      // the solve starts again from the unconstrained optimum; a second time, it reports failure.
      restart();
      if (restarted) {
        res.outcome = QpOutcome::Failed;
        return res;
      }
      restarted = true;
      if (const Settled s = timedSettle(g); s != Settled::Done) return stopped(s);
      continue;
    }
    // The most violated constraint at x, the active rows aside.
    int p = -1, sp = 0;
    double worst = -kPrimalTolerance;
    if (checked_ > 0 && !screenedViolation(p)) fullViolation(p);
    if (p >= 0) {
      worst = -std::max(lo_[p] - values_[p], values_[p] - hi_[p]);
      sp = lo_[p] - values_[p] >= values_[p] - hi_[p] ? 1 : -1;
    }
    if (p < 0 && res.iterations > 0 && polished < kPolishSteps) {
      // Optimal up to the rounding of the updates: one more exact step on this active set, then check again
      // (the hot start was such a step already: with no iteration after it, nothing to polish).
      ++polished;
      if (const Settled s = timedSettle(g); s != Settled::Done) return stopped(s);
      continue;
    }
    if (p < 0 && !finite(x_)) continue;  // a polish step broke it (no violation is found at a NaN)
    if (p < 0) {
      x = x_;
      res.outcome = QpOutcome::Solved;
      return res;
    }
    const QpOutcome added = addViolated(p, sp, worst, res.iterations);  // worst: sp·(a_p x − b_p) < 0
    if (added != QpOutcome::Solved) {
      res.outcome = added;
      return res;
    }
  }
}

}  // namespace dual

std::unique_ptr<QpSolver> makeDualActiveSet(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A,
                                            const SolverParameters& settings, const RowProduct* rows) {
  return std::make_unique<dual::DualActiveSet>(H, A, settings, rows);
}

}  // namespace mpic
