#include "mpic/mpic.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "qp_solver.hpp"

namespace mpic {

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

MpicOutput::MpicOutput(int Np) : planned_p(3, Np), planned_v(3, Np), planned_a(3, Np) {
  planned_p.setZero();
  planned_v.setZero();
  planned_a.setZero();
}

namespace {
constexpr double kActiveTolerance = 1e-9;    // normalised rows: [m/s²] of Δu along the row
constexpr double kFeasibleTolerance = 1e-9;  // physical excess a solved plan may show [m, m/s]
constexpr double kSoftSlackWeight = 1e-4;    // quadratic slack weight, relative to λmax(R)
}  // namespace

Mpic::Mpic(const MpicParameters& params, double period)
    : params_((params.validate(), params)), model_(params.impedance, period), n_(3 * params.Np), m_(0) {
  buildCondensedProblem();
  last_f_.setZero();
  last_pd_.setZero(3, params_.Np);
  last_vd_.setZero(3, params_.Np);
  last_ad_.setZero(3, params_.Np);
  plan_u_.setZero(3, params_.Np);
  brake_in_ = MpicInput(params_.Np);
}

Mpic::~Mpic() = default;

void Mpic::buildCondensedProblem() {
  const int Np = params_.Np;
  const double Ts = model_.period();
  const double beta = model_.beta();
  const auto& imp = params_.impedance;

  // Coefficient of u_j in p_k (j < k): p_k = p_0 + k Ts v_0 + Σ_j c(k, j) u_j, v_k = v_0 + Ts Σ_{j<k} u_j.
  auto c = [&](int k, int j) { return j < k ? beta + Ts * Ts * (k - 1 - j) : 0.0; };

  // Residual r_k = u_k + Γ x_k − (a_d,k + Γ x_d,k), k = 0…Np−1 (Eq. 14-16), as T Δu + r0.
  T_.setZero(n_, n_);
  w_.setZero(n_);
  for (int i = 0; i < 3; ++i) {
    const double kappa = imp.K[i] / imp.M[i], delta = imp.D[i] / imp.M[i];
    Eigen::MatrixXd G = Eigen::MatrixXd::Identity(Np, Np);  // r = G u + ..., lower triangular
    for (int k = 0; k < Np; ++k)
      for (int j = 0; j < k; ++j) G(k, j) += kappa * c(k, j) + delta * Ts;
    for (int k = 0; k < Np; ++k) {
      double acc = 0.0;  // T = G Φ with Φ the cumulative sum (Eq. 23)
      for (int l = k; l >= 0; --l) {
        acc += G(k, l);
        T_(3 * k + i, 3 * l + i) = acc;
      }
      w_[3 * k + i] = acc;  // G Φ applied to u_{-1}: Σ_j G(k, j)
    }
  }
  Eigen::MatrixXd Rbar = Eigen::MatrixXd::Zero(n_, n_);
  for (int k = 0; k < Np; ++k) Rbar.block<3, 3>(3 * k, 3 * k) = std::pow(params_.residual_decay, k) * params_.R;
  TtR_ = T_.transpose() * Rbar;
  H_ = TtR_ * T_;  // (Eq. 28), strictly convex: T has an identity diagonal
  H_ = 0.5 * (H_ + H_.transpose());
  Tinv_ = T_.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(n_, n_));
  lambda_max_R_ = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(params_.R).eigenvalues().maxCoeff();

  // Predicted p_k, v_k at steps k = 1…Np as functions of Δu (Eq. 25), the same for every axis.
  Ap_.setZero(Np, Np);
  Av_.setZero(Np, Np);
  cp_u_.setZero(Np);
  for (int k = 1; k <= Np; ++k) {
    for (int j = 0; j < k; ++j) cp_u_[k - 1] += c(k, j);
    for (int l = 0; l < k; ++l) {
      double s = 0.0;
      for (int j = l; j < k; ++j) s += c(k, j);
      Ap_(k - 1, l) = s;
      Av_(k - 1, l) = Ts * (k - l);
    }
  }

  // Rows, step-major. Position rows whose Δu coefficients vanish (forward Euler, step 1: p_1 is fixed
  // by the current state) carry no decision and are left out of the QP.
  const auto& cs = params_.constraints;
  const NormPolytope poly(cs.norm_facets);
  const bool speed = std::isfinite(cs.speed_limit), accel = std::isfinite(cs.acceleration_limit);
  const double r_v = cs.speed_limit * poly.offset, r_a = cs.acceleration_limit * poly.offset;
  brake_accel_ = accel ? r_a : kInf;
  speed_offset_ = poly.offset;
  // With both norm limits, position rows get a terminal twin w·(p_Np + c v_Np) within the same limits,
  // c = v_max / a_brake: braking from the end of any admissible plan at a_brake then stays inside, and so
  // does the shifted plan completed by one braking step (recursive feasibility under the acceleration limit).
  const double c_term = speed && accel ? cs.speed_limit / r_a : 0.0;
  const auto positionDecided = [&](int k, double cv) {
    return (Ap_.row(k - 1) + cv * Av_.row(k - 1)).cwiseAbs().maxCoeff() > 0.0;
  };
  rows_.clear();
  for (int k = 1; k <= Np; ++k) {
    const int n_terms = k == Np && c_term > 0.0 ? 2 : 1;
    for (int t = 0; t < n_terms; ++t) {
      const double cv = t == 0 ? 0.0 : c_term;
      if (!positionDecided(k, cv)) continue;
      for (int i = 0; i < 3; ++i)
        if (std::isfinite(cs.position_lower[i]) || std::isfinite(cs.position_upper[i]))
          rows_.push_back(
              {k, RowKind::Position, Eigen::Vector3d::Unit(i), cv, cs.position_lower[i], cs.position_upper[i], 1.0});
      for (const auto& h : cs.halfspaces) rows_.push_back({k, RowKind::Position, h.n, cv, -kInf, h.d, 1.0});
    }
    for (int i = 0; i < 3; ++i)
      if (std::isfinite(cs.velocity_lower[i]) || std::isfinite(cs.velocity_upper[i]))
        rows_.push_back(
            {k, RowKind::Velocity, Eigen::Vector3d::Unit(i), 0.0, cs.velocity_lower[i], cs.velocity_upper[i], 1.0});
    for (const auto& h : cs.velocity_halfspaces) rows_.push_back({k, RowKind::Velocity, h.n, 0.0, -kInf, h.d, 1.0});
    if (speed)
      for (const auto& n : poly.normals) rows_.push_back({k, RowKind::Velocity, n, 0.0, -kInf, r_v, 1.0, true});
    if (accel)
      for (const auto& n : poly.normals) rows_.push_back({k, RowKind::Acceleration, n, 0.0, -kInf, r_a, 1.0});
  }
  m_ = static_cast<int>(rows_.size());
  A_.setZero(m_, n_);
  for (int r = 0; r < m_; ++r) {
    Row& row = rows_[r];
    for (int l = 0; l < Np; ++l) {
      double s = 0.0;
      switch (row.kind) {
        case RowKind::Position: s = Ap_(row.step - 1, l) + row.cv * Av_(row.step - 1, l); break;
        case RowKind::Velocity: s = Av_(row.step - 1, l); break;
        case RowKind::Acceleration: s = l < row.step ? 1.0 : 0.0; break;
      }
      A_.block<1, 3>(r, 3 * l) = s * row.w.transpose();
    }
    row.scale = 1.0 / A_.row(r).norm();  // unit rows: conditioning, and one penalty scale for all
    A_.row(r) *= row.scale;
  }
  offset_.setZero(m_);
  pred_p_.setZero(3, Np);
  pred_v_.setZero(3, Np);
  pred_u_.setZero(3, Np);

  g_.setZero(n_);
  r0_.setZero(n_);
  resid_.setZero(n_);
  du_.setZero(n_);
  lbA_.resize(m_);
  ubA_.resize(m_);
  for (int r = 0; r < m_; ++r) {
    lbA_[r] = std::isfinite(rows_[r].lo) ? 0.0 : -kInf;
    ubA_[r] = std::isfinite(rows_[r].hi) ? 0.0 : kInf;
  }
  if (m_ == 0) return;

  free_lb_.setConstant(n_, -kInf);
  free_ub_.setConstant(n_, kInf);
  hard_ = makeQpSolver(H_, A_, free_lb_, free_ub_, lbA_, ubA_, params_.solver);

  if (params_.solver.soft_constraints) {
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
    Eigen::MatrixXd Hs = Eigen::MatrixXd::Zero(ns, ns);
    Hs.topLeftCorner(n_, n_) = H_;
    Hs.bottomRightCorner(ms, ms).diagonal().setConstant(kSoftSlackWeight * lambda_max_R_);
    Eigen::MatrixXd As = Eigen::MatrixXd::Zero(m_ + ms, ns);
    As.topLeftCorner(m_, n_) = A_;
    for (int j = 0; j < ms; ++j) {
      As(soft_rows_[j], n_ + j) = -1.0;
      As.block(m_ + j, 0, 1, n_) = A_.row(soft_rows_[j]);
      As(m_ + j, n_ + j) = 1.0;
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
    soft_ = makeQpSolver(Hs, As, soft_lb_, soft_ub_, soft_lbA_, soft_ubA_, params_.solver);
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
      if (std::isfinite(row.hi) && vb > row.hi) soft_ubA_[r] = (vb - offset_[r]) * row.scale;
      if (std::isfinite(row.lo) && vb < row.lo) soft_lbA_[r] = (vb - offset_[r]) * row.scale;
    }
  }
  for (int j = 0; j < ms; ++j) {
    soft_lbA_[soft_rows_[j]] = -kInf;
    soft_lbA_[m_ + j] = lbA_[soft_rows_[j]];
  }
}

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

Status Mpic::brake(MpicOutput& out) {
  MpicInput& in = brake_in_;
  in.f_ext.setZero();
  CartesianCommand x = state_;
  for (int k = 0; k < params_.Np; ++k) {
    in.p_d.col(k) = x.p;
    in.v_d.col(k) = x.v;
    in.a_d.col(k) = model_.brakingInput(x.v, brake_accel_);
    model_.integrate(x.p, x.v, in.a_d.col(k));
  }
  return update(in, out);
}

void Mpic::fillLinearTerms(double speed_limit) {
  const auto& imp = params_.impedance;
  const double Ts = model_.period();
  const Eigen::Vector3d& p0 = state_.p;
  const Eigen::Vector3d& v0 = state_.v;
  const Eigen::Vector3d& um = state_.a;
  // The speed rows of this cycle: a lower limit is met as fast as braking along −v_0 at the acceleration limit
  // allows (that plan scales v_0 by λ_k = 1 − k Ts a / ‖v_0‖, so rows n·v_k <= λ_k max_n n·v_0 stay feasible),
  // never above the configured one.
  const double v_max = params_.constraints.speed_limit;
  const double target = speed_offset_ * (speed_limit < v_max ? std::max(speed_limit, 0.0) : v_max);  // NaN: v_max
  const double v0_norm = v0.norm();
  double m0 = 0.0;
  for (const Row& row : rows_)
    if (row.speed && row.step == 1) m0 = std::max(m0, row.w.dot(v0));
  for (int k = 0; k < params_.Np; ++k)
    for (int i = 0; i < 3; ++i) {
      const double kappa = imp.K[i] / imp.M[i], delta = imp.D[i] / imp.M[i];
      const double ref = last_ad_(i, k) + kappa * last_pd_(i, k) + delta * last_vd_(i, k);
      r0_[3 * k + i] =
          w_[3 * k + i] * um[i] + kappa * (p0[i] + k * Ts * v0[i]) + delta * v0[i] - last_f_[i] / imp.M[i] - ref;
    }
  g_.noalias() = TtR_ * r0_;
  for (int r = 0; r < m_; ++r) {
    const Row& row = rows_[r];
    const int k = row.step;
    double offset = 0.0;
    switch (row.kind) {
      case RowKind::Position:
        offset = row.w.dot(p0 + k * Ts * v0 + cp_u_[k - 1] * um) + row.cv * row.w.dot(v0 + k * Ts * um);
        break;
      case RowKind::Velocity: offset = row.w.dot(v0 + k * Ts * um); break;
      case RowKind::Acceleration: offset = row.w.dot(um); break;
    }
    offset_[r] = offset;
    if (row.speed) {
      const double lambda = v0_norm > 0.0 ? std::max(0.0, 1.0 - k * Ts * brake_accel_ / v0_norm) : 0.0;
      rows_[r].hi = std::min(speed_offset_ * v_max, std::max(target, lambda * m0));
    }
    if (std::isfinite(row.lo)) lbA_[r] = (row.lo - offset) * row.scale;
    if (std::isfinite(row.hi)) ubA_[r] = (row.hi - offset) * row.scale;
  }
}

void Mpic::predict(const Eigen::VectorXd& du) {
  Eigen::Vector3d u = state_.a, p = state_.p, v = state_.v;
  for (int k = 0; k < params_.Np; ++k) {
    u += du.segment<3>(3 * k);
    model_.integrate(p, v, u);
    pred_u_.col(k) = u;
    pred_p_.col(k) = p;
    pred_v_.col(k) = v;
  }
}

double Mpic::rowValue(const Row& row) const {
  const int j = row.step - 1;
  switch (row.kind) {
    case RowKind::Position: return row.w.dot(pred_p_.col(j) + row.cv * pred_v_.col(j));
    case RowKind::Velocity: return row.w.dot(pred_v_.col(j));
    case RowKind::Acceleration: return row.w.dot(pred_u_.col(j));
  }
  return 0.0;
}

bool Mpic::planIsFeasible(const Eigen::VectorXd& du, double tolerance) {
  predict(du);
  for (const Row& row : rows_) {
    const double a = rowValue(row);
    if (a - row.hi > tolerance || row.lo - a > tolerance) return false;
  }
  return true;
}

void Mpic::applyPlan(const Eigen::VectorXd& du, MpicOutput& out) {
  predict(du);
  plan_u_ = pred_u_;
  out.planned_a = pred_u_;
  out.planned_p = pred_p_;
  out.planned_v = pred_v_;
  double plan_excess = 0.0;
  for (int k = 0; k < params_.Np; ++k)
    plan_excess = std::max(plan_excess, params_.constraints.excess(pred_p_.col(k), pred_v_.col(k)));
  state_.a = plan_u_.col(0);
  model_.integrate(state_.p, state_.v, state_.a);
  out.command = state_;
  out.info.plan_excess = plan_excess;
  out.info.command_excess = params_.constraints.excess(state_.p, state_.v);
  resid_.noalias() = T_ * du;
  resid_ += r0_;
  out.info.residual_norm = resid_.norm();
  int active = 0;
  for (const Row& row : rows_) {
    const double a = rowValue(row);
    if ((a - row.lo) * row.scale < kActiveTolerance || (row.hi - a) * row.scale < kActiveTolerance) ++active;
  }
  out.info.active_constraints = active;
  plan_valid_steps_ = params_.Np;
}

Status Mpic::update(const MpicInput& in, MpicOutput& out) {
  const auto t0 = std::chrono::steady_clock::now();
  out.info = SolverInfo{};
  if (out.planned_p.cols() != params_.Np) out = MpicOutput(params_.Np);  // allocates: size outputs once
  if (!reset_) {
    out.command = state_;
    return out.status = Status::NotReset;
  }
  const int Np = params_.Np;
  bool valid = detail::acceptSample(in.f_ext, last_f_);
  if (in.p_d.cols() == Np && in.v_d.cols() == Np && in.a_d.cols() == Np) {
    valid = detail::acceptSample(in.p_d, last_pd_) && valid;
    valid = detail::acceptSample(in.v_d, last_vd_) && valid;
    valid = detail::acceptSample(in.a_d, last_ad_) && valid;
  } else {
    valid = false;
  }
  fillLinearTerms(in.speed_limit);

  Status status = Status::SolvedUnconstrained;
  du_.noalias() = -Tinv_ * r0_;  // unconstrained optimum: every residual zero, i.e. IC (spec §4)
  bool use_plan = true;
  if (m_ > 0 && !(params_.solver.skip_when_inactive && planIsFeasible(du_, 0.0))) {
    if (!params_.solver.warm_start) du_.setZero();
    // What is left of the time budget for a solve, from the start of this update [s].
    const double budget_s = params_.solver.time_budget_us * 1e-6;
    auto remaining = [&] {
      return budget_s - std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    auto failed = [](QpOutcome o) {
      return o == QpOutcome::OverBudget      ? Status::OverBudget
             : o == QpOutcome::MaxIterations ? Status::MaxIterations
                                             : Status::Infeasible;
    };
    const QpResult res = hard_->solve(g_, free_lb_, free_ub_, lbA_, ubA_, du_, remaining());
    out.info.iterations = res.iterations;
    QpOutcome outcome = res.outcome;
    if (outcome == QpOutcome::Solved && !(du_.allFinite() && planIsFeasible(du_, kFeasibleTolerance)))
      outcome = QpOutcome::Failed;
    status = Status::Solved;
    if (outcome != QpOutcome::Solved) {
      // The soft problem is always feasible: try it whenever the hard one gave nothing and time is left.
      if (soft_ && outcome != QpOutcome::OverBudget && remaining() > 0.0) {
        fillSoftBounds();
        soft_g_.head(n_) = g_;
        const QpResult sres = soft_->solve(soft_g_, soft_lb_, soft_ub_, soft_lbA_, soft_ubA_, soft_x_, remaining());
        out.info.iterations += sres.iterations;
        out.info.used_soft = true;
        if (sres.outcome == QpOutcome::Solved && soft_x_.allFinite()) {
          du_ = soft_x_.head(n_);
          status = Status::SolvedSoft;
        } else {
          use_plan = false;
          status = failed(sres.outcome);
        }
      } else {
        use_plan = false;
        status = outcome == QpOutcome::OverBudget || remaining() <= 0.0 ? Status::OverBudget : failed(outcome);
      }
    }
  } else {
    out.info.solver_skipped = true;
  }

  if (!use_plan) {
    // Fallback: the previous plan shifted by one step was feasible for this state (the command follows
    // the model exactly and the bounds do not depend on f_ext), completed by braking; without one, brake
    // within the acceleration limit.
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
  } else {
    applyPlan(du_, out);
  }

  // Forward Euler fixes p_1 by the current state, outside the QP: a p_1 beyond a bound means the hard set
  // was infeasible after all, and the command carries the least excess the model allows.
  if ((status == Status::Solved || status == Status::SolvedUnconstrained) && out.info.plan_excess > kFeasibleTolerance)
    status = Status::SolvedSoft;
  if (!valid && isSolved(status)) status = Status::InvalidInput;
  out.status = status;
  out.info.solve_time_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  return status;
}

}  // namespace mpic
