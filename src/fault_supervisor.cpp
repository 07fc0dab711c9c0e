#include "mpic/fault_supervisor.hpp"

#include <algorithm>
#include <cmath>

#include "mpic/adrc.hpp"

namespace mpic {

FaultSupervisor::FaultSupervisor(const SafetyParameters& safety, bool joint_feedforward, double period)
    : safety_(safety),
      joint_feedforward_(joint_feedforward),
      fault_cycles_(std::max(1, static_cast<int>(std::ceil(safety.fault_time / period - 1e-9)))) {}

void FaultSupervisor::reset() {
  fault_ = FaultReason::None;
  hold_saturated_ = 0;
  hold_passive_ = passive_only_ = false;
}

bool FaultSupervisor::latch(const InputGuard& guard, const Eigen::Matrix3d& R_c) {
  if (faulted()) return false;
  if (guard.staleJointPositions() >= fault_cycles_)
    fault_ = FaultReason::JointPosition;
  else if (guard.staleJointVelocities() >= fault_cycles_)
    fault_ = FaultReason::JointVelocity;
  else if (guard.staleWrench() >= fault_cycles_)
    fault_ = FaultReason::Wrench;
  if (!faulted()) return false;
  fault_R_ = R_c;
  return true;
}

void FaultSupervisor::raiseInternal(const Eigen::Matrix3d& R_c) {
  fault_ = FaultReason::Internal;
  fault_R_ = R_c;
}

bool FaultSupervisor::mayHoldActively(const InputGuard& guard) const {
  return safety_.active_hold && !passive_only_ && fault_ != FaultReason::Internal &&
         guard.liveCycles() >= fault_cycles_;
}

bool FaultSupervisor::slowEnoughToRestart(const Eigen::Vector3d& v_tcp, double speed_limit,
                                          const InputGuard& guard) const {
  return v_tcp.norm() <= safety_.hold_restart_speed * speed_limit &&
         (guard.qd().array().abs() <= safety_.hold_restart_joint_speed * guard.velocityLimit().array()).all();
}

void FaultSupervisor::noteSaturation(bool saturated) {
  hold_saturated_ = saturated ? hold_saturated_ + 1 : 0;
  if (hold_saturated_ >= fault_cycles_) passive_only_ = true;
}

double FaultSupervisor::holdFeedforward(const InputGuard& guard) const {
  return joint_feedforward_ && wrenchTrusted(guard) ? safety_.hold_feedforward : 0.0;
}

void FaultSupervisor::passiveHold(RobotModel& model, const InputGuard& guard, const WrenchPath& wrench,
                                  const Matrix6J& J, const VectorJ& lower, const VectorJ& upper,
                                  ControllerOutput& out) const {
  // Gravity compensation and joint damping on a live q̇ (while its readings are rejected, on q̇ dead-reckoned from
  // the model, so a push on a blind arm is still damped), and a weak spring with a capped error toward the braked,
  // then held, joint command while the joint readings are trusted (a wrong q must not pull the arm anywhere).
  // Damping cannot add energy: under a push the arm yields and stops, and it comes back slowly when the push ends.
  const SafetyParameters& sp = safety_;
  const bool joints_bad = fault_ == FaultReason::JointPosition || fault_ == FaultReason::JointVelocity;
  const VectorJ& q = guard.q();
  const VectorJ& qd = guard.qdForDamping();
  VectorJ eta = -2.0 * sp.hold_damping * qd;
  if (!joints_bad) {
    const VectorJ e = (out.joint.q - q).cwiseMax(-sp.hold_error_limit).cwiseMin(sp.hold_error_limit);
    eta += sp.hold_stiffness * sp.hold_stiffness * e;
  }
  if (!eta.allFinite()) eta.setZero(qd.size());
  out.tracker.tau_unsaturated = model.massMatrix(q) * eta + model.gravity(q);
  // While the wrench is trusted, a share hold_feedforward of it is cancelled (clamped as in operation): a push
  // that goes on when the joint readings fail is still resisted, and one that ends lets go at once.
  const double share = fault_ == FaultReason::Internal ? 0.0 : holdFeedforward(guard);
  if (share > 0.0) {
    const VectorJ tau_ff = share * wrench.feedforwardTorque(J, out.f_ext, out.m_ext);
    if (tau_ff.allFinite()) out.tracker.tau_unsaturated -= tau_ff;
  }
  out.tracker.saturated = detail::saturateBetween(out.tracker.tau_unsaturated, lower, upper, out.tracker.tau);
  out.tau = out.tracker.tau;
}

}  // namespace mpic
