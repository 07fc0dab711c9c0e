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

void checkLimit(const VectorJ& limit, int n) {
  if (limit.size() != n)
    fail("torque_limit", std::to_string(limit.size()) + " values",
         "must have one per joint (" + std::to_string(n) + ")");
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
  for (Eigen::Index i = 0; i < omega0.size(); ++i) {
    // Euler-discretised error dynamics have the triple eigenvalue 1 − period ω0.
    if (omega0[i] * period >= 2.0)
      fail(detail::join(prefix, "omega0") + "[" + std::to_string(i) + "]", omega0[i],
           "must be < 2 / period = " + detail::formatNumber(2.0 / period) +
               " rad/s (discrete observer unstable beyond)");
  }
  for (Eigen::Index i = 0; i < omega_c.size(); ++i) {
    if (omega_c[i] * period >= 1.0)
      fail(detail::join(prefix, "omega_c") + "[" + std::to_string(i) + "]", omega_c[i],
           "must be < 1 / period = " + detail::formatNumber(1.0 / period) + " rad/s");
  }
}

namespace detail {
VectorJ perJoint(const Eigen::VectorXd& value, int n, const std::string& field) {
  if (value.size() == 1) return VectorJ::Constant(n, value[0]);
  if (value.size() != n)
    fail(field, std::to_string(value.size()) + " values",
         "must have 1 (every joint) or " + std::to_string(n) + " (one per joint of the arm)");
  return value;
}

bool saturateBetween(const VectorJ& in, const VectorJ& lower, const VectorJ& upper, VectorJ& out) {
  bool clamped = false;
  out.resize(in.size());
  for (Eigen::Index i = 0; i < in.size(); ++i) {
    double v = in[i];
    if (std::isnan(v)) {
      v = 0.0;
      clamped = true;
    }
    if (v > upper[i]) {
      v = upper[i];
      clamped = true;
    } else if (v < lower[i]) {
      v = lower[i];
      clamped = true;
    }
    out[i] = v;
  }
  return clamped;
}

bool saturate(const VectorJ& in, const VectorJ& limit, VectorJ& out) {
  return saturateBetween(in, -limit, limit, out);
}
}  // namespace detail

// ---- tracking differentiator ---------------------------------------------------------------------------

TrackingDifferentiator::TrackingDifferentiator(const VectorJ& r0, double h0, double period, bool velocity_feedforward)
    : r0_(r0), h0_(h0), period_(period), ff_(velocity_feedforward) {
  reset(VectorJ::Zero(r0.size()), VectorJ::Zero(r0.size()));
}

void TrackingDifferentiator::reset(const VectorJ& R1, const VectorJ& R2) {
  R1_ = R1;
  R2_ = R2;
  acc_.setZero(R1.size());
  q_c_prev_ = R1;
  qd_c_prev_ = R2;
  have_prev_ = false;
}

const VectorJ& TrackingDifferentiator::update(const VectorJ& q_c, const VectorJ& qd_c) {
  // The state is advanced over the last period from what the TD saw then, so that (R1, R2) refer to the
  // present instant, the one the observer's x̂ refers to, when the control law compares them.
  if (have_prev_) {
    for (Eigen::Index i = 0; i < R1_.size(); ++i) {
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

ExtendedStateObserver::ExtendedStateObserver(const VectorJ& omega0, double period) : period_(period) {
  b1_ = 3.0 * omega0;
  b2_ = 3.0 * omega0.cwiseProduct(omega0);
  b3_ = omega0.cwiseProduct(omega0).cwiseProduct(omega0);
  reset(VectorJ::Zero(omega0.size()), VectorJ::Zero(omega0.size()), VectorJ::Zero(omega0.size()));
}

void ExtendedStateObserver::reset(const VectorJ& x1, const VectorJ& x2, const VectorJ& x3) {
  x1_ = x1;
  x2_ = x2;
  x3_ = x3;
}

void ExtendedStateObserver::update(const VectorJ& q, const VectorJ& model_acceleration) {
  const VectorJ eps = x1_ - q;  // Eq. 11
  const VectorJ x1 = x1_ + period_ * (x2_ - b1_.cwiseProduct(eps));
  const VectorJ x2 = x2_ + period_ * (x3_ + model_acceleration - b2_.cwiseProduct(eps));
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

Adrc::Adrc(RobotModel& model, const AdrcParameters& params, double period, const VectorJ& torque_limit)
    : model_(model),
      params_(params),
      period_(period),
      limit_(torque_limit),
      td_(detail::perJoint(params.r0, model.dof(), "adrc.r0"), params.h0, period, params.td_velocity_feedforward),
      eso_(detail::perJoint(params.omega0, model.dof(), "adrc.omega0"), period) {
  validatePeriod(period);
  params_.validate();
  params_.validatePeriod(period);
  checkLimit(limit_, model.dof());
  const VectorJ omega_c = detail::perJoint(params_.omega_c, model.dof(), "adrc.omega_c");
  kp_ = omega_c.cwiseProduct(omega_c);
  kd_ = 2.0 * omega_c;
  const int n = model.dof();
  M_.setIdentity(n, n);
  n_.setZero(n);
  eta_.setZero(n);
  tau_.setZero(n);
}

void Adrc::reset(const VectorJ& q, const VectorJ& qd) {
  td_.reset(q, qd);
  eso_.reset(q, qd, VectorJ::Zero(q.size()));
}

void Adrc::reset(const VectorJ& q, const VectorJ& qd, const VectorJ& tau_applied) {
  reset(q, qd);
  if (!params_.observer_bumpless_start) return;
  // x̂3 such that the first law output, M̂ (−x̂3) + Ĉ q̇ + Ĝ, equals the torque applied now.
  const MatrixJ& M = model_.massMatrix(q);
  const VectorJ& n = model_.nonlinearEffects(q, qd);
  eso_.reset(q, qd, M.llt().solve(n - tau_applied));
}

namespace {
/// `in` with every field n long: q and q_c must be (else the torque is zero and reported saturated), an empty q̇,
/// q̇_c or τ_ext counts as zero.
bool complete(const JointTrackerInput& in, int n, JointTrackerInput& full) {
  if (in.q.size() != n || in.q_c.size() != n) return false;
  full.q = in.q;
  full.q_c = in.q_c;
  full.qd = in.qd.size() == n ? in.qd : VectorJ::Zero(n);
  full.qd_c = in.qd_c.size() == n ? in.qd_c : VectorJ::Zero(n);
  full.tau_ext = in.tau_ext.size() == n ? in.tau_ext : VectorJ::Zero(n);
  full.rejection = std::isfinite(in.rejection) ? std::min(std::max(in.rejection, 0.0), 1.0) : 1.0;
  const bool bounded = in.tau_lower.size() == n && in.tau_upper.size() == n;
  full.tau_lower = bounded ? in.tau_lower : VectorJ();
  full.tau_upper = bounded ? in.tau_upper : VectorJ();
  return true;
}

/// out.tau from out.tau_unsaturated within this cycle's bounds (or ± the limits); true when clamped.
bool applyBounds(const JointTrackerInput& in, const VectorJ& limit, JointTrackerOutput& out) {
  if (in.tau_lower.size() != 0)
    return detail::saturateBetween(out.tau_unsaturated, in.tau_lower, in.tau_upper, out.tau);
  return detail::saturate(out.tau_unsaturated, limit, out.tau);
}

void zeroTorque(int n, JointTrackerOutput& out) {
  out.tau.setZero(n);
  out.tau_unsaturated.setZero(n);
  out.saturated = true;
}
}  // namespace

void Adrc::update(const JointTrackerInput& in_raw, JointTrackerOutput& out) {
  JointTrackerInput in;
  if (!complete(in_raw, model_.dof(), in)) return zeroTorque(model_.dof(), out);
  td_.update(in.q_c, in.qd_c);
  const VectorJ& x1 = eso_.position();
  const VectorJ& x2 = eso_.velocity();
  const VectorJ& x3 = eso_.disturbance();
  // Eq. 12: η = kp e1 + kd e2 − x̂3,  τ = M̂(q) η + Ĉ q̇ + Ĝ (velocity terms at the observer's x̂2).
  eta_ = kp_.cwiseProduct(td_.position() - x1) + kd_.cwiseProduct(td_.velocity() - x2) - in.rejection * x3;
  if (params_.acceleration_feedforward) eta_ += td_.acceleration();
  M_ = model_.massMatrix(in.q);
  n_ = model_.nonlinearEffects(in.q, x2);
  n_ -= in.tau_ext;  // a measured external torque is model, not disturbance: cancel it and tell the observer
  out.tau_unsaturated = M_ * eta_ + n_;
  out.saturated = applyBounds(in, limit_, out);
  // The observer sees the torque actually applied (after saturation), or it winds up.
  const Eigen::LLT<MatrixJ> llt(M_);
  tau_ = out.tau - n_;
  eso_.update(in.q, llt.solve(tau_));
  // An observer state that turned non-finite (an input no check caught) is re-initialised from the
  // measurement, so one bad cycle never poisons the ones after it.
  if (!(eso_.position().allFinite() && eso_.velocity().allFinite() && eso_.disturbance().allFinite()))
    eso_.reset(in.q, in.qd, VectorJ::Zero(in.q.size()));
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
                               const VectorJ& torque_limit)
    : model_(model), params_(params), period_(period), limit_(torque_limit) {
  validatePeriod(period);
  params_.validate();
  checkLimit(limit_, model.dof());
  const VectorJ omega_c = detail::perJoint(params_.omega_c, model.dof(), "computed_torque.omega_c");
  kp_ = omega_c.cwiseProduct(omega_c);
  kd_ = 2.0 * omega_c;
  qd_c_prev_.setZero(model.dof());
}

void ComputedTorque::reset(const VectorJ& /*q*/, const VectorJ& /*qd*/) {
  have_prev_ = false;
  qd_c_prev_.setZero(model_.dof());
}

void ComputedTorque::update(const JointTrackerInput& in_raw, JointTrackerOutput& out) {
  JointTrackerInput in;
  if (!complete(in_raw, model_.dof(), in)) return zeroTorque(model_.dof(), out);
  const VectorJ qdd_ref = have_prev_ ? VectorJ((in.qd_c - qd_c_prev_) / period_) : VectorJ::Zero(in.qd_c.size());
  qd_c_prev_ = in.qd_c;
  have_prev_ = true;
  const VectorJ a = qdd_ref + kp_.cwiseProduct(in.q_c - in.q) + kd_.cwiseProduct(in.qd_c - in.qd);  // Eq. 3
  const MatrixJ& M = model_.massMatrix(in.q);
  out.tau_unsaturated = M * a;
  out.tau_unsaturated += model_.nonlinearEffects(in.q, in.qd) - in.tau_ext;
  out.saturated = applyBounds(in, limit_, out);
  out.td_position = in.q_c;
  out.td_velocity = in.qd_c;
  out.td_acceleration = qdd_ref;
  out.eso_position.setZero(in.q.size());
  out.eso_velocity.setZero(in.q.size());
  out.eso_disturbance.setZero(in.q.size());
  out.eso_disturbance_torque.setZero(in.q.size());
}

std::unique_ptr<JointTracker> makeJointTracker(JointTrackerType type, RobotModel& model, const AdrcParameters& adrc,
                                               const ComputedTorqueParameters& computed_torque, double period,
                                               const VectorJ& torque_limit) {
  if (type == JointTrackerType::Adrc) return std::make_unique<Adrc>(model, adrc, period, torque_limit);
  return std::make_unique<ComputedTorque>(model, computed_torque, period, torque_limit);
}

}  // namespace mpic
