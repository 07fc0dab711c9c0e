// The MPIC (Sec. 3; spec §4-6): the impedance law as the cost of a condensed QP over the horizon, the bounds as its
// rows. This file is the update's solve cascade and the lifecycle; the parts it calls live beside it:
//   mpic_condensed.cpp  the condensed problem: the prediction, the residual map r = T Δu + r0 and H = Tᵀ R̄ T, their
//                       structured products, and each cycle's linear term
//   mpic_rows.cpp       the constraint rows: built once, their values every cycle (the user's moving limits), their
//                       products on a plan and the feasibility check
//   mpic_split.cpp      the split axes: one small QP per axis where the problem separates
//   mpic_soft.cpp       the soft problem: the least position excess when the hard one is infeasible
//   mpic_ramp.cpp       the impedance ramp: new gains reached without a jump, the problem rebuilt in place
// One update: take the inputs (a ramp step, the limits' values), the linear term, IC as the unconstrained optimum;
// if IC breaks a row, the split axes, then the coupled QP, then the soft problem; a plan that none gives is the
// fallback (the last plan shifted and braking). Every update allocates nothing and never throws.
#include "mpic/mpic.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "mpic/errors.hpp"
#include "mpic_internal.hpp"

namespace mpic {

using namespace mpic_internal;

MpicInput::MpicInput(int Np) : p_d(3, Np), v_d(3, Np), a_d(3, Np) {
  p_d.setZero();
  v_d.setZero();
  a_d.setZero();
}

void MpicInput::holdReference(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a) {
  p_d.colwise() = p;
  v_d.colwise() = v;
  a_d.colwise() = a;
}

MpicOutput::MpicOutput(int Np) : planned_p(3, Np), planned_v(3, Np), planned_a(3, Np), planned_f(3, Np) {
  planned_f.setZero();
  planned_p.setZero();
  planned_v.setZero();
  planned_a.setZero();
}

Mpic::Mpic(const MpicParameters& params, double period)
    : params_((params.validate(), params)), model_(params.impedance, period), n_(3 * params.Np), m_(0) {
  tail_cost_ = std::make_unique<StepCost>();
  work_limit_ = params_.solver.work_rate * period;
  buildCondensedProblem();
  last_f_.setZero();
  last_pd_.setZero(3, params_.Np);
  last_vd_.setZero(3, params_.Np);
  last_ad_.setZero(3, params_.Np);
  plan_u_.setZero(3, params_.Np);
  brake_in_ = MpicInput(params_.Np);
}

Mpic::AxisProblem::AxisProblem() = default;
Mpic::AxisProblem::AxisProblem(AxisProblem&&) noexcept = default;
Mpic::AxisProblem::~AxisProblem() = default;

Mpic::~Mpic() = default;

double Mpic::reset(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c, const Eigen::Vector3d& a_prev) {
  state_.p = p_c;
  state_.v = v_c;
  state_.a = a_prev;
  last_f_.setZero();
  last_pd_.colwise() = p_c;
  last_vd_.colwise() = v_c;
  last_ad_.setZero();
  plan_valid_steps_ = 0;
  reset_ = true;
  return params_.constraints.excess(p_c, v_c);
}

void Mpic::correct(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c) {
  state_.p = p_c;
  state_.v = v_c;
  plan_valid_steps_ = 0;
}

Status Mpic::brake(MpicOutput& out, const ConstraintValues* limits) {
  MpicInput& in = brake_in_;
  in.f_ext.setZero();
  CartesianCommand x = state_;
  for (int k = 0; k < params_.Np; ++k) {
    in.p_d.col(k) = x.p;
    in.v_d.col(k) = x.v;
    in.a_d.col(k) = model_.brakingInput(x.v, brake_accel_);
    model_.integrate(x.p, x.v, in.a_d.col(k));
  }
  const bool limits_ok = !limits || m_ == 0 || applyValues(*limits, nullptr);
  braking_ = true;  // the values are applied above (or kept), not from the stop's own input
  Status status = update(in, out);
  braking_ = false;
  if (!limits_ok && isSolved(status)) status = out.status = Status::InvalidInput;
  return status;
}

void Mpic::applyPlan(const Eigen::VectorXd& du, MpicOutput& out, bool predicted) {
  if (!predicted) {
    predict(du);
    checkRows(0.0);
  }
  plan_u_ = pred_u_;
  out.planned_a = pred_u_;
  out.planned_p = pred_p_;
  out.planned_v = pred_v_;
  for (int k = 0; k < params_.Np; ++k)  // the environment model's force (f_0 held without one)
    out.planned_f.col(k) =
        last_f_ - env_k_.cwiseProduct(pred_p_.col(k) - state_.p) - env_d_.cwiseProduct(pred_v_.col(k) - state_.v);
  double plan_excess = 0.0;
  for (int k = 0; k < params_.Np; ++k)
    plan_excess =
        std::max(plan_excess, steps_[k].excessWithInverseNorms(pred_p_.col(k), pred_v_.col(k),
                                                               inv_norm_p_.col(k).data(), inv_norm_v_.col(k).data()));
  state_.a = plan_u_.col(0);
  model_.integrate(state_.p, state_.v, state_.a);
  out.command = state_;
  out.info.plan_excess = plan_excess;
  out.info.command_excess = steps_[0].excess(state_.p, state_.v);
  residualTimes(du, resid_);
  resid_ += r0_;
  out.info.residual_norm = resid_.norm();
  out.info.active_constraints = check_.active;
  plan_valid_steps_ = params_.Np;
}

void Mpic::fallbackPlan(MpicOutput& out) {
  // The previous plan shifted by one step was feasible for this state (the command follows the model exactly and
  // the bounds do not depend on f_ext), completed by braking; without one, brake within the acceleration limit.
  const int Np = params_.Np;
  const int keep = plan_valid_steps_ - 1;
  Eigen::Vector3d prev = state_.a, p = state_.p, v = state_.v;
  for (int k = 0; k < Np; ++k) {
    const Eigen::Vector3d u =
        keep >= 1 && k + 1 < Np ? Eigen::Vector3d(plan_u_.col(k + 1)) : model_.brakingInput(v, brake_accel_);
    model_.integrate(p, v, u);
    du_.segment<3>(3 * k) = u - prev;
    prev = u;
  }
  applyPlan(du_, out);
  plan_valid_steps_ = std::max(keep, 0);
}

bool Mpic::takeInputs(const MpicInput& in) {
  const int Np = params_.Np;
  bool valid = detail::acceptSample(in.f_ext, last_f_);
  if (in.p_d.cols() == Np && in.v_d.cols() == Np && in.a_d.cols() == Np) {
    valid = detail::acceptSample(in.p_d, last_pd_) && valid;
    valid = detail::acceptSample(in.v_d, last_vd_) && valid;
    valid = detail::acceptSample(in.a_d, last_ad_) && valid;
  } else {
    valid = false;
  }
  const bool rebuild = applyEnvironment(braking_ ? EnvironmentModel{} : in.environment, valid);
  if (ramp_done_ < ramp_cycles_ && ramp_pace_ > 0.0)
    stepImpedanceRamp();
  else if (rebuild)
    refreshHessian();
  if (m_ > 0 && !braking_) valid = applyValues(in.limits, &in.margins) && valid;
  if (m_ > 0 && force_moved_)  // the contact-force levels moved with p_0 and f_0, or the model
    for (const int r : level_rows_[0]) rewriteRow(r);
  return valid;
}

QpOutcome Mpic::solveHard(SolveClock& clock, MpicOutput& out) {
  // First the axes on their own where the problem separates (their answer is the full one when it meets the rows
  // that couple the axes; one axis infeasible, the full problem is too), else or then the coupled QP.
  QpOutcome outcome = QpOutcome::Failed;
  if (separable_ && !axes_.empty() && !skip_split_) {
    outcome = solveAxes(clock, out.info.iterations, out.info.interior_point_axes, params_.solver.skip_when_inactive);
    clock.solved();
    if (outcome == QpOutcome::Solved && du_.allFinite() && planIsFeasible(du_, kFeasibleTolerance) && check_.holds)
      out.info.split_axes = true;
    else if (outcome == QpOutcome::Solved)
      outcome = QpOutcome::Failed;  // a coupled row broken: the coupled QP decides
    if (!out.info.split_axes) out.info.interior_point_axes = 0;
  }
  if (!out.info.split_axes && outcome != QpOutcome::OverBudget && outcome != QpOutcome::Infeasible &&
      outcome != QpOutcome::MaxIterations) {
    const int hard_left = params_.solver.max_iterations - out.info.iterations;  // shared with the axes
    completeOffsets();
    hard_->setWorkLimit(work_limit_);
    const QpResult res = hard_left > 0
                             ? hard_->solve(g_, free_lb_, free_ub_, lbA_, ubA_, du_, clock.remaining(), hard_left)
                             : QpResult{QpOutcome::MaxIterations, 0};
    clock.solved();
    out.info.iterations += res.iterations;
    out.info.work += res.work;
    outcome = res.outcome;
    if (outcome == QpOutcome::Solved && !(du_.allFinite() && planIsFeasible(du_, kFeasibleTolerance)))
      outcome = QpOutcome::Failed;
  }
  return outcome;
}

Status Mpic::solveConstrained(SolveClock& clock, MpicOutput& out, bool& use_plan) {
  QpOutcome outcome = solveHard(clock, out);
  // Margins that leave no feasible plan are dropped before the soft problem is: the bounds themselves may still be
  // kept (a wall that moved in faster than the margin can follow it, a start within the margin).
  if (outcome == QpOutcome::Infeasible && clock.remaining() > 0.0 && out.info.work < work_limit_ && dropMargins()) {
    out.info.margin_dropped = true;
    if (!params_.solver.warm_start) du_.setZero();
    outcome = solveHard(clock, out);
  }
  if (outcome == QpOutcome::Solved) return Status::Solved;
  // The soft problem is always feasible: tried whenever the hard one gave nothing and time and work are left.
  if (soft_ && outcome != QpOutcome::OverBudget && clock.remaining() > 0.0 && out.info.work < work_limit_)
    return solveSoft(clock, out, use_plan);
  use_plan = false;
  return outcome == QpOutcome::OverBudget || clock.remaining() <= 0.0 ? Status::OverBudget : failedStatus(outcome);
}

Status Mpic::update(const MpicInput& in, MpicOutput& out) {
  SolveClock clock;
  clock.t0 = std::chrono::steady_clock::now();
  out.info = SolverInfo{};
  ++updates_;
  if (out.planned_p.cols() != params_.Np) out = MpicOutput(params_.Np);  // allocates: size outputs once
  if (!reset_) {
    out.command = state_;
    return out.status = Status::NotReset;
  }
  const bool valid = takeInputs(in);
  fillLinearTerms(in.speed_limit);

  Status status = Status::SolvedUnconstrained;
  resid_ = -r0_;
  residualSolve(resid_, du_);  // unconstrained optimum T Δu = −r0: every residual zero, i.e. IC (spec §4)
  ic_ = du_;
  bool use_plan = true;
  // The check of IC stops at its first step out of bounds: a solve follows, and checks its own plan in full.
  if (m_ > 0 && !(params_.solver.skip_when_inactive && planIsFeasible(du_, 0.0, true))) {
    if (!params_.solver.warm_start) du_.setZero();
    clock.budget_s = params_.solver.time_budget_us * 1e-6;
    clock.reserve(kStepMargin * tail_cost_->rate, params_.solver.time_budget_margin_us * 1e-6);
    status = solveConstrained(clock, out, use_plan);
  } else {
    out.info.solver_skipped = true;
  }
  if (!use_plan)
    fallbackPlan(out);
  else  // a solved or unconstrained plan was just checked by planIsFeasible(du_): its prediction is current
    applyPlan(du_, out, m_ > 0 && (status == Status::Solved || status == Status::SolvedUnconstrained));

  // The split is tried next cycle unless the coupled QP decided this one with a row that couples the axes active:
  // that row would most likely bind again, and the axes' solves would be made for nothing.
  skip_split_ = !out.info.split_axes && !out.info.solver_skipped && check_.coupled_active;

  // Forward Euler fixes p_1 by the current state, outside the QP: a p_1 beyond a bound means the hard set
  // was infeasible after all, and the command carries the least excess the model allows.
  if ((status == Status::Solved || status == Status::SolvedUnconstrained) && out.info.plan_excess > kFeasibleTolerance)
    status = Status::SolvedSoft;
  if (!valid && isSolved(status)) status = Status::InvalidInput;
  out.status = status;
  const auto end = std::chrono::steady_clock::now();
  if (clock.tail_begun)
    tail_cost_->recordCapped(std::chrono::duration<double>(end - *clock.tail_begun).count(), kTailCap);
  out.info.solve_time_us = std::chrono::duration<double, std::micro>(end - clock.t0).count();
  out.info.over_time = out.info.solve_time_us > params_.solver.time_budget_us;  // never without a budget (inf)
  return status;
}

}  // namespace mpic
