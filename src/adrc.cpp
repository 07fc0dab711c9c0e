#include "mpic/adrc.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

namespace {

double sign(double x) {
  return static_cast<double>((x > 0.0) - (x < 0.0));
}

void checkLimit(const Vector6d& limit) {
  detail::requirePositive("torque_limit", limit, "[N m]");
}

}  // namespace

double fhan(double x1, double x2, double r, double h) {
  const double d = r * h;
  const double d0 = h * d;
  const double y = x1 + h * x2;
  const double a0 = std::sqrt(d * d + 8.0 * r * std::abs(y));
  const double a = std::abs(y) > d0 ? x2 + 0.5 * (a0 - d) * sign(y) : x2 + y / h;
  return std::abs(a) > d ? -r * sign(a) : -r * a / d;
}

void AdrcParameters::validatePeriod(double period, const std::string& prefix) const {
  for (int i = 0; i < 6; ++i) {
    // Euler-discretised error dynamics have the triple eigenvalue 1 − period ω0.
    if (omega0[i] * period >= 2.0)
      fail(detail::join(prefix, "omega0") + "[" + std::to_string(i) + "]", omega0[i],
           "must be < 2 / period = " + detail::formatNumber(2.0 / period) +
               " rad/s (discrete observer unstable beyond)");
    if (omega_c[i] * period >= 1.0)
      fail(detail::join(prefix, "omega_c") + "[" + std::to_string(i) + "]", omega_c[i],
           "must be < 1 / period = " + detail::formatNumber(1.0 / period) + " rad/s");
  }
}

namespace detail {
bool saturate(const Vector6d& in, const Vector6d& limit, Vector6d& out) {
  bool clamped = false;
  for (int i = 0; i < 6; ++i) {
    double v = in[i];
    if (std::isnan(v)) {
      v = 0.0;
      clamped = true;
    }
    if (v > limit[i]) {
      v = limit[i];
      clamped = true;
    } else if (v < -limit[i]) {
      v = -limit[i];
      clamped = true;
    }
    out[i] = v;
  }
  return clamped;
}
}  // namespace detail

// ---- tracking differentiator ---------------------------------------------------------------------------

TrackingDifferentiator::TrackingDifferentiator(const Vector6d& r0, double h0, double period, bool velocity_feedforward)
    : r0_(r0), h0_(h0), period_(period), ff_(velocity_feedforward) {
  reset(Vector6d::Zero(), Vector6d::Zero());
}

void TrackingDifferentiator::reset(const Vector6d& R1, const Vector6d& R2) {
  R1_ = R1;
  R2_ = R2;
  acc_.setZero();
  q_c_prev_ = R1;
  qd_c_prev_ = R2;
  have_prev_ = false;
}

const Vector6d& TrackingDifferentiator::update(const Vector6d& q_c, const Vector6d& qd_c) {
  // The state is advanced over the last period from what the TD saw then, so that (R1, R2) refer to the
  // present instant, the one the observer's x̂ refers to, when the control law compares them.
  if (have_prev_) {
    for (int i = 0; i < 6; ++i) {
      double u, a_ff = 0.0;
      if (ff_) {
        // Han's TD on the tracking error with q̇_c and its increments fed forward: the error obeys the very
        // double integrator fhan is built for, so a ramp is followed with no lag (spec §7).
        u = fhan(R1_[i] - q_c_prev_[i], R2_[i] - qd_c_prev_[i], r0_[i], h0_);
        a_ff = (qd_c[i] - qd_c_prev_[i]) / period_;
      } else {
        u = fhan(R1_[i] - q_c_prev_[i], R2_[i], r0_[i], h0_);  // Eq. 10 as in the paper
      }
      R1_[i] += period_ * R2_[i];
      R2_[i] += period_ * (u + a_ff);
      acc_[i] = u + a_ff;
    }
  }
  q_c_prev_ = q_c;
  qd_c_prev_ = qd_c;
  have_prev_ = true;
  return acc_;
}

// ---- extended state observer ---------------------------------------------------------------------------

ExtendedStateObserver::ExtendedStateObserver(const Vector6d& omega0, double period) : period_(period) {
  b1_ = 3.0 * omega0;
  b2_ = 3.0 * omega0.cwiseProduct(omega0);
  b3_ = omega0.cwiseProduct(omega0).cwiseProduct(omega0);
  reset(Vector6d::Zero(), Vector6d::Zero());
}

void ExtendedStateObserver::reset(const Vector6d& x1, const Vector6d& x2, const Vector6d& x3) {
  x1_ = x1;
  x2_ = x2;
  x3_ = x3;
}

void ExtendedStateObserver::update(const Vector6d& q, const Vector6d& model_acceleration) {
  const Vector6d eps = x1_ - q;  // Eq. 11
  const Vector6d x1 = x1_ + period_ * (x2_ - b1_.cwiseProduct(eps));
  const Vector6d x2 = x2_ + period_ * (x3_ + model_acceleration - b2_.cwiseProduct(eps));
  x3_ -= period_ * b3_.cwiseProduct(eps);
  x1_ = x1;
  x2_ = x2;
}

double ExtendedStateObserver::spectralRadius(int joint) const {
  Eigen::Matrix3d A;
  A << 1.0 - period_ * b1_[joint], period_, 0.0, -period_ * b2_[joint], 1.0, period_, -period_ * b3_[joint], 0.0, 1.0;
  return A.eigenvalues().cwiseAbs().maxCoeff();
}

// ---- ADRC ----------------------------------------------------------------------------------------------

Adrc::Adrc(RobotModel& model, const AdrcParameters& params, double period, const Vector6d& torque_limit)
    : model_(model),
      params_(params),
      period_(period),
      limit_(torque_limit),
      td_(params.r0, params.h0, period, params.td_velocity_feedforward),
      eso_(params.omega0, period) {
  validatePeriod(period);
  params_.validate();
  params_.validatePeriod(period);
  checkLimit(limit_);
  kp_ = params_.omega_c.cwiseProduct(params_.omega_c);
  kd_ = 2.0 * params_.omega_c;
  M_.setIdentity();
  n_.setZero();
  eta_.setZero();
  tau_.setZero();
}

void Adrc::reset(const Vector6d& q, const Vector6d& qd) {
  td_.reset(q, qd);
  eso_.reset(q, qd);
}

void Adrc::reset(const Vector6d& q, const Vector6d& qd, const Vector6d& tau_applied) {
  reset(q, qd);
  if (!params_.observer_bumpless_start) return;
  // x̂3 such that the first law output, M̂ (−x̂3) + Ĉ q̇ + Ĝ, equals the torque applied now.
  const Matrix6d& M = model_.massMatrix(q);
  const Vector6d& n = model_.nonlinearEffects(q, qd);
  eso_.reset(q, qd, M.llt().solve(n - tau_applied));
}

void Adrc::update(const JointTrackerInput& in, JointTrackerOutput& out) {
  td_.update(in.q_c, in.qd_c);
  const Vector6d& x1 = eso_.position();
  const Vector6d& x2 = eso_.velocity();
  const Vector6d& x3 = eso_.disturbance();
  // Eq. 12: η = kp e1 + kd e2 − x̂3,  τ = M̂(q) η + Ĉ q̇ + Ĝ (velocity terms at the observer's x̂2).
  eta_ = kp_.cwiseProduct(td_.position() - x1) + kd_.cwiseProduct(td_.velocity() - x2) - x3;
  if (params_.acceleration_feedforward) eta_ += td_.acceleration();
  M_ = model_.massMatrix(in.q);
  n_ = model_.nonlinearEffects(in.q, x2);
  n_ -= in.tau_ext;  // a measured external torque is model, not disturbance: cancel it and tell the observer
  out.tau_unsaturated = M_ * eta_ + n_;
  out.saturated = detail::saturate(out.tau_unsaturated, limit_, out.tau);
  // The observer sees the torque actually applied (after saturation), or it winds up.
  const Eigen::LLT<Matrix6d> llt(M_);
  tau_ = out.tau - n_;
  eso_.update(in.q, llt.solve(tau_));
  // An observer state that turned non-finite (an input no check caught) is re-initialised from the
  // measurement, so one bad cycle never poisons the ones after it.
  if (!(eso_.position().allFinite() && eso_.velocity().allFinite() && eso_.disturbance().allFinite()))
    eso_.reset(in.q, in.qd);
  if (!(td_.position().allFinite() && td_.velocity().allFinite())) td_.reset(in.q_c, in.qd_c);
  out.td_position = td_.position();
  out.td_velocity = td_.velocity();
  out.td_acceleration = td_.acceleration();
  out.eso_position = eso_.position();
  out.eso_velocity = eso_.velocity();
  out.eso_disturbance = eso_.disturbance();
  out.eso_disturbance_torque = M_ * eso_.disturbance();
}

// ---- computed torque -----------------------------------------------------------------------------------

ComputedTorque::ComputedTorque(RobotModel& model, const ComputedTorqueParameters& params, double period,
                               const Vector6d& torque_limit)
    : model_(model), params_(params), period_(period), limit_(torque_limit) {
  validatePeriod(period);
  params_.validate();
  checkLimit(limit_);
  kp_ = params_.omega_c.cwiseProduct(params_.omega_c);
  kd_ = 2.0 * params_.omega_c;
  qd_c_prev_.setZero();
}

void ComputedTorque::reset(const Vector6d& /*q*/, const Vector6d& /*qd*/) {
  have_prev_ = false;
  qd_c_prev_.setZero();
}

void ComputedTorque::update(const JointTrackerInput& in, JointTrackerOutput& out) {
  const Vector6d qdd_ref = have_prev_ ? Vector6d((in.qd_c - qd_c_prev_) / period_) : Vector6d::Zero();
  qd_c_prev_ = in.qd_c;
  have_prev_ = true;
  const Vector6d a = qdd_ref + kp_.cwiseProduct(in.q_c - in.q) + kd_.cwiseProduct(in.qd_c - in.qd);  // Eq. 3
  const Matrix6d& M = model_.massMatrix(in.q);
  out.tau_unsaturated = M * a;
  out.tau_unsaturated += model_.nonlinearEffects(in.q, in.qd) - in.tau_ext;
  out.saturated = detail::saturate(out.tau_unsaturated, limit_, out.tau);
  out.td_position = in.q_c;
  out.td_velocity = in.qd_c;
  out.td_acceleration = qdd_ref;
  out.eso_position.setZero();
  out.eso_velocity.setZero();
  out.eso_disturbance.setZero();
  out.eso_disturbance_torque.setZero();
}

}  // namespace mpic
