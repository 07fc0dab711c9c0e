#include "mpic/input_guard.hpp"

#include <cmath>
#include <limits>

namespace mpic {

InputGuard::InputGuard(RobotModel& model, const SafetyParameters& safety, const WrenchParameters& wrench, double period)
    : model_(&model), safety_(safety), wrench_(wrench), period_(period) {
  q_lower_ = model.positionLower();
  q_upper_ = model.positionUpper();
  qd_max_ = model.velocityLimit();
  for (Eigen::Index i = 0; i < qd_max_.size(); ++i)
    if (!(std::isfinite(qd_max_[i]) && qd_max_[i] > 0.0)) qd_max_[i] = kInf;
}

void InputGuard::reset(double t, const VectorJ& q, const VectorJ& qd, const Eigen::Matrix3d& R_tcp) {
  last_q_ = q;
  last_qd_ = qd;
  pred_qd_ = qd;
  raw_q_ = q;
  raw_qd_ = qd;
  raw_wrench_.setConstant(std::numeric_limits<double>::quiet_NaN());
  last_wrench_.setZero();
  stale_q_ = stale_qd_ = stale_w_ = 0;
  live_cycles_ = 0;
  last_R_d_ = R_tcp;
  last_w_d_.setZero();
  last_t_ = t;
  raw_t_ = t;
}

unsigned InputGuard::check(double t, const VectorJ& q_in, const VectorJ& qd_in, const Vector6d& wrench,
                           const ControllerReference& ref, bool faulted, const VectorJ& tau_driving, MpicInput& in) {
  unsigned flags = checkTime(t);
  flags |= checkJoints(q_in, qd_in, faulted, tau_driving);
  flags |= checkWrench(wrench);
  flags |= checkReference(ref, in);
  return flags;
}

unsigned InputGuard::checkTime(double t) {
  // One bad stamp cannot poison the ones after it; the period used is the configured one regardless.
  const double leap = std::max(1.0, 100.0 * period_);
  const bool steady = std::isfinite(t) && t >= last_t_ && t - last_t_ <= leap;
  const bool resync = std::isfinite(t) && std::isfinite(raw_t_) && t >= raw_t_ && t - raw_t_ <= leap;
  raw_t_ = t;
  if (!(steady || resync)) return kInputTime;
  last_t_ = t;
  return 0;
}

unsigned InputGuard::checkJoints(const VectorJ& q_in, const VectorJ& qd_in, bool faulted, const VectorJ& tau_driving) {
  const SafetyParameters& sp = safety_;
  const double Ts = period_;
  // A reading of the wrong length is as unusable as a NaN: rejected, never indexed.
  const int n = static_cast<int>(last_q_.size());
  const VectorJ nan = VectorJ::Constant(n, std::numeric_limits<double>::quiet_NaN());
  const VectorJ& q = q_in.size() == n ? q_in : nan;
  const VectorJ& qd = qd_in.size() == n ? qd_in : nan;
  unsigned flags = 0;
  bool q_ok = q.allFinite();
  // The velocity the prediction moves with: none while the readings are accepted (the sample is compared with
  // the last one), else the live q̇ if it is trusted, else the model's dead reckoning.
  VectorJ qd_pred = VectorJ::Zero(n);
  if (stale_q_ > 0) qd_pred = qd.allFinite() && stale_qd_ == 0 ? last_qd_ : pred_qd_;
  for (int i = 0; i < n && q_ok; ++i) {
    q_ok = q[i] >= q_lower_[i] - sp.joint_input_margin && q[i] <= q_upper_[i] + sp.joint_input_margin;
    // A step from the prediction (the last accepted q, or, while samples are rejected, q integrated from the
    // trusted q̇ or the model's) that the velocity limit cannot explain. The allowance does not grow while
    // samples are rejected: an offset that lasts is a fault, not a new position. Once faulted, a reading within
    // joint_resync_error of the prediction is taken again (the prediction drifts while it is blind); one that
    // stays offset further is never believed (the hold stays passive, gravity at the prediction).
    const double allowance = faulted && stale_q_ > 0
                                 ? std::max(sp.joint_resync_error, sp.joint_jump_factor * Ts * qd_max_[i])
                                 : sp.joint_jump_factor * Ts * qd_max_[i];
    q_ok = q_ok && std::abs(q[i] - (last_q_[i] + Ts * qd_pred[i])) <= allowance;
  }
  bool qd_ok = qd.allFinite();
  // Once faulted, an over-speed arm is what the hold's damping must act on: a finite live q̇ is taken as it is.
  for (int i = 0; i < n && qd_ok; ++i) qd_ok = faulted || std::abs(qd[i]) <= sp.joint_velocity_factor * qd_max_[i];
  // A frozen sensor repeats itself to the bit, velocity included (an all-zero q̇ is an idealised caller at rest).
  if (q == raw_q_ && qd == raw_qd_ && qd.cwiseAbs().maxCoeff() > 0.0) {
    flags |= kInputFrozen;
    q_ok = qd_ok = false;  // a frozen q̇ is as stale as q: it must not drive the damping of a hold
  }
  raw_q_ = q;
  raw_qd_ = qd;
  if (qd_ok) {
    last_qd_ = qd;
    pred_qd_ = qd;
    stale_qd_ = 0;
  } else {
    flags |= kInputVelocity;
    ++stale_qd_;
    // Dead reckoning for the hold's damping: the model driven by the torque applied last cycle and the push of
    // the last trusted wrench (none when it is not). Bounded by the velocity check's own limit.
    pred_qd_ += Ts * model_->forwardDynamics(last_q_, pred_qd_, tau_driving);
    pred_qd_ = pred_qd_.cwiseMax(-sp.joint_velocity_factor * qd_max_).cwiseMin(sp.joint_velocity_factor * qd_max_);
    if (!pred_qd_.allFinite()) pred_qd_.setZero();
  }
  if (q_ok) {
    last_q_ = q;
    stale_q_ = 0;
  } else {
    flags |= kInputPosition;
    ++stale_q_;
    // The prediction stands in for the rejected sample: integrated from this cycle's q̇ if it was accepted,
    // else from the model's.
    last_q_ += Ts * (qd_ok ? last_qd_ : pred_qd_);
  }
  live_cycles_ = stale_q_ == 0 && stale_qd_ == 0 ? std::min(live_cycles_ + 1, 1 << 30) : 0;
  return flags;
}

unsigned InputGuard::checkWrench(const Vector6d& wrench) {
  const WrenchParameters& w = wrench_;
  // The slew allowance does not grow while samples are rejected: a glitch that lasts is a fault, not a new level.
  const double Ts = period_;
  // A stuck sensor repeats itself to the bit (an all-zero wrench is a missing sensor, not a stuck one). An estimate
  // (observer, robot) may repeat itself while the arm rests and is not a sensor that can stick.
  const bool stuck = w.source == WrenchSource::Sensor && wrench == raw_wrench_ && !wrench.isZero(0.0);
  bool ok = wrench.allFinite() && !stuck;
  for (int i = 0; i < 3 && ok; ++i)
    ok = std::abs(wrench[i]) <= w.force_limit && std::abs(wrench[3 + i]) <= w.moment_limit &&
         std::abs(wrench[i] - last_wrench_[i]) <= w.force_slew_rate * Ts &&
         std::abs(wrench[3 + i] - last_wrench_[3 + i]) <= w.moment_slew_rate * Ts;
  raw_wrench_ = wrench;
  if (ok) {
    last_wrench_ = wrench;
    stale_w_ = 0;
    return 0;
  }
  ++stale_w_;
  return kInputWrench;
}

namespace {

bool isRotation(const Eigen::Matrix3d& R) {
  return R.allFinite() && (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
         R.determinant() > 0.0;
}

template <typename In, typename Last>
bool acceptReference(const In& in, Last& last) {
  if (in.rows() != last.rows() || in.cols() != last.cols()) return false;
  return detail::acceptSample(in, last);
}

}  // namespace

unsigned InputGuard::checkReference(const ControllerReference& ref, MpicInput& in) {
  unsigned flags = 0;
  bool ref_ok = acceptReference(ref.p_d, in.p_d);
  ref_ok = acceptReference(ref.v_d, in.v_d) && ref_ok;
  ref_ok = acceptReference(ref.a_d, in.a_d) && ref_ok;
  if (!ref_ok) flags |= kInputReference;
  if (isRotation(ref.R_d) && ref.w_d.allFinite() && ref.w_d.cwiseAbs().maxCoeff() < 1e3) {
    last_R_d_ = ref.R_d;
    last_w_d_ = ref.w_d;
  } else {
    flags |= kInputOrientation;
  }
  return flags;
}

}  // namespace mpic
