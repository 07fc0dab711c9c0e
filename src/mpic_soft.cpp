// The soft problem (solver.soft_constraints): when the hard one is infeasible (a start outside a bound, limits that
// contradict each other), the least position excess the velocity bounds allow, with an exact L1 penalty on one slack
// per position row. It is always feasible; the update tries it whenever the hard problem gave nothing.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"
#include "mpic/mpic.hpp"
#include "mpic_internal.hpp"

namespace mpic {

using namespace mpic_internal;

void Mpic::buildSoftProblem() {
  // Velocity rows stay hard, relaxed only as far as braking at the acceleration limit needs (without an
  // acceleration limit nothing is relaxed: a_c is free, v_1 = v_0 + Ts a_0); acceleration rows stay hard
  // (u = 0 meets them); position rows get one slack each with an exact L1 penalty. The soft problem is
  // therefore always feasible and returns the least position excess the velocity bounds allow.
  // z = [Δu; s]:  rows r: A_r Δu − s_j <= ub_r (velocity rows: lb_r <= A_r Δu <= ub_r),
  //               rows m + j: A_r Δu + s_j >= lb_r,  s >= 0.
  soft_rows_.clear();
  for (int r = 0; r < m_; ++r)
    if (rows_[r].kind == RowKind::Position) soft_rows_.push_back(r);
  const int ms = static_cast<int>(soft_rows_.size());
  const int ns = n_ + ms;
  Hs_.setZero(ns, ns);
  Hs_.topLeftCorner(n_, n_) = H_;
  Hs_.bottomRightCorner(ms, ms).diagonal().setConstant(kSoftSlackWeight * lambda_max_R_);
  As_.setZero(m_ + ms, ns);
  As_.topLeftCorner(m_, n_) = A_;
  for (int j = 0; j < ms; ++j) {
    As_(soft_rows_[j], n_ + j) = -1.0;
    As_.block(m_ + j, 0, 1, n_) = A_.row(soft_rows_[j]);
    As_(m_ + j, n_ + j) = 1.0;
  }
  soft_g_.setZero(ns);
  soft_g_.tail(ms).setConstant(params_.solver.soft_penalty * lambda_max_R_);
  soft_lb_.resize(ns);
  soft_ub_.setConstant(ns, kInf);
  soft_lb_.head(n_).setConstant(-kInf);
  soft_lb_.tail(ms).setZero();
  soft_lbA_.resize(m_ + ms);
  soft_ubA_.setConstant(m_ + ms, kInf);
  fillSoftBounds();
  soft_x_.setZero(ns);
  soft_Ax_.setZero(m_);
  soft_operator_ = std::make_unique<RowOperator>(*this, true);
  // Whichever backend solves the hard problem, the soft one is the dual active set's, started with every slack at
  // 0 (startAtLowerBounds): the slacks' unconstrained optimum is −soft_penalty/kSoftSlackWeight (1e10 on scaled
  // rows), and a solver that starts there loses the bounds' accuracy to rounding. Measured on random instances
  // with contradicting limits (docs/solvers.md): eiquadprog from there ended at max_iterations or up to 5e-6 off
  // the least-excess command, qpOASES was right but 17 ms at the median.
  SolverParameters soft_settings = params_.solver;
  soft_settings.backend = QpBackend::Dual;
  soft_ = makeQpSolver(Hs_, As_, soft_lb_, soft_ub_, soft_lbA_, soft_ubA_, soft_settings, soft_operator_.get());
  if (params_.solver.soft_interior_point) {
    std::vector<SoftInteriorPoint::Row> rows;
    rows.reserve(m_);
    for (const Row& row : rows_)
      rows.push_back({row.step, row.kind == RowKind::Position   ? SoftInteriorPoint::Kind::Position
                                : row.kind == RowKind::Velocity ? SoftInteriorPoint::Kind::Velocity
                                                                : SoftInteriorPoint::Kind::Acceleration});
    soft_ipm_ = std::make_unique<SoftInteriorPoint>(params_.Np, rows);
    ipm_lo_.setZero(m_);
    ipm_hi_.setZero(m_);
    ipm_du_.setZero(n_);
    ipm_slack_.setZero(m_);
  }
}

void Mpic::fillSoftBounds() {
  const int ms = static_cast<int>(soft_rows_.size());
  soft_lbA_.head(m_) = lbA_;
  soft_ubA_.head(m_) = ubA_;
  if (std::isfinite(brake_accel_) && reset_) {
    // The braking plan from v_0 meets every acceleration row; velocity rows are widened to admit it.
    Eigen::Vector3d v = state_.v;
    for (int k = 0; k < params_.Np; ++k) {
      v += model_.period() * model_.brakingInput(v, brake_accel_);
      pred_v_.col(k) = v;
    }
    for (int r = 0; r < m_; ++r) {
      const Row& row = rows_[r];
      if (row.kind != RowKind::Velocity) continue;
      const double vb = row.w.dot(pred_v_.col(row.step - 1));
      if (std::isfinite(row_hi_[r]) && vb > row_hi_[r]) soft_ubA_[r] = (vb - offset_[r]) * row.scale;
      if (std::isfinite(row_lo_[r]) && vb < row_lo_[r]) soft_lbA_[r] = (vb - offset_[r]) * row.scale;
    }
  }
  for (int j = 0; j < ms; ++j) {
    soft_lbA_[soft_rows_[j]] = -kInf;
    soft_lbA_[m_ + j] = lbA_[soft_rows_[j]];
  }
}

Status Mpic::solveSoft(SolveClock& clock, MpicOutput& out, bool& use_plan) {
  completeOffsets();
  fillSoftBounds();
  soft_g_.head(n_) = g_;
  // The dual and the interior point share the soft problem's iterations (max_iterations).
  const int iterations_before = out.info.iterations;
  const auto iterations_left = [&] {
    return params_.solver.max_iterations - (out.info.iterations - iterations_before);
  };
  // The dual active set with `work` multiply-adds: a hot start from its last soft solve, in this update or the last,
  // which may have been cut short by a budget (work, iterations, time): its working set is valid, and this solve goes
  // on from it. Else every slack at 0, the rest free.
  const auto dual = [&](double work) {
    if (iterations_left() <= 0) return QpOutcome::MaxIterations;
    if (soft_kept_at_ != updates_ - 1 && soft_kept_at_ != updates_) soft_->startAtLowerBounds(n_);
    soft_->setWorkLimit(work);
    const QpResult sres =
        soft_->solve(soft_g_, soft_lb_, soft_ub_, soft_lbA_, soft_ubA_, soft_x_, clock.remaining(), iterations_left());
    clock.solved();
    out.info.iterations += sres.iterations;
    out.info.work += sres.work;
    out.info.used_soft = true;
    if (sres.outcome == QpOutcome::Solved || sres.outcome == QpOutcome::MaxIterations ||
        sres.outcome == QpOutcome::OverBudget)
      soft_kept_at_ = updates_;
    return sres.outcome == QpOutcome::Solved && soft_x_.allFinite() ? QpOutcome::Solved
           : sres.outcome == QpOutcome::Solved                      ? QpOutcome::Failed
                                                                    : sres.outcome;
  };
  // The interior point takes a cold soft problem (its iterations are few whatever the active set); the dual active
  // set one that goes on from the last update's (hot, it is done in a few changes). In a soft episode the dual gets
  // a share of the update's work first (kSoftDualShare, and no more than kSoftDualIterations of the interior point's
  // iterations), and the interior point solves the update where that share did not finish. The share is given
  // where the dual can finish in it: it solved the last update (it goes on from that answer), or the interior point
  // did and the fewest changes from the dual's cold start to that answer (changes()) fit in kSoftDualReach shares.
  // Else the interior point takes the update alone: a vertex of 100–200 active rows is out of the dual's reach.
  QpOutcome outcome = QpOutcome::Failed;
  if (soft_ipm_) {
    const double share = std::min({work_limit_ - out.info.work, kSoftDualShare * work_limit_,
                                   kSoftDualIterations * soft_ipm_->workPerIteration()});
    if (soft_dual_at_ == updates_ - 1 ||
        (soft_ipm_at_ == updates_ - 1 && soft_ipm_->changes() * soft_->leastChangeWork() <= kSoftDualReach * share))
      outcome = dual(share);
    if (outcome != QpOutcome::Solved && iterations_left() > 0 &&
        solveSoftInteriorPoint(clock, out, iterations_left())) {
      clock.solved();
      soft_ipm_at_ = updates_;
      return Status::SolvedSoft;
    }
  }
  if (outcome != QpOutcome::Solved) outcome = dual(work_limit_ - out.info.work);
  if (outcome == QpOutcome::Solved) {
    soft_dual_at_ = updates_;
    du_ = soft_x_.head(n_);
    return Status::SolvedSoft;
  }
  use_plan = false;
  return failedStatus(outcome);
}

bool Mpic::solveSoftInteriorPoint(SolveClock& clock, MpicOutput& out, int max_iterations) {
  // The same problem in stage form: a position row's bounds are those of its two rows with the slack, the others'
  // those of their one row. The model is set each solve (a soft solve is rare; the impedance may have moved).
  const double lambda = lambda_max_R_;
  soft_ipm_->setModel(model_.period(), model_.beta(), kappa_, delta_, Rblk_, params_.solver.soft_penalty * lambda,
                      kSoftSlackWeight * lambda);
  for (int r = 0; r < m_; ++r) {
    ipm_lo_[r] = soft_lbA_[r];
    ipm_hi_[r] = soft_ubA_[r];
  }
  for (std::size_t j = 0; j < soft_rows_.size(); ++j) ipm_lo_[soft_rows_[j]] = soft_lbA_[m_ + static_cast<int>(j)];
  const QpResult res = soft_ipm_->solve(r0_, dir_, cv_, scale_, ipm_lo_, ipm_hi_, ipm_du_, ipm_slack_,
                                        work_limit_ - out.info.work, max_iterations, clock.remaining());
  out.info.iterations += res.iterations;
  out.info.work += res.work;
  if (res.outcome != QpOutcome::Solved || !ipm_du_.allFinite()) return false;
  du_ = ipm_du_;
  soft_x_.head(n_) = du_;
  for (std::size_t j = 0; j < soft_rows_.size(); ++j) soft_x_[n_ + static_cast<int>(j)] = ipm_slack_[soft_rows_[j]];
  out.info.used_soft = out.info.soft_interior_point = true;
  return true;
}

}  // namespace mpic
