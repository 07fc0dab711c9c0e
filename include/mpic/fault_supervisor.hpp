// The fault supervisor: when an input has been rejected for safety.fault_time in a row (or a stage failed) it
// latches a fault until reset; then it decides how the arm is held — actively by the joint tracker while the joint
// readings are trusted, passively (gravity, damping, a capped spring) otherwise — and gives the passive torque.
#pragma once

#include <Eigen/Core>

#include "mpic/controller_io.hpp"
#include "mpic/input_guard.hpp"
#include "mpic/robot_model.hpp"
#include "mpic/safety_parameters.hpp"
#include "mpic/wrench_path.hpp"

namespace mpic {

class FaultSupervisor {
 public:
  FaultSupervisor() = default;
  FaultSupervisor(const SafetyParameters& safety, bool joint_feedforward, double period);
  /// No fault, the hold neither passive nor saturated.
  void reset();

  /// Latches a fault for the first input the guard has rejected for fault_time in a row (q, then q̇, then the
  /// wrench), holding the orientation R_c. True when it latched this cycle.
  bool latch(const InputGuard& guard, const Eigen::Matrix3d& R_c);
  /// A stage produced a non-finite value: latched as Internal (whatever was latched before is overridden).
  void raiseInternal(const Eigen::Matrix3d& R_c);
  bool faulted() const { return fault_ != FaultReason::None; }
  FaultReason reason() const { return fault_; }
  /// The orientation the hold keeps.
  const Eigen::Matrix3d& heldOrientation() const { return fault_R_; }
  void holdOrientation(const Eigen::Matrix3d& R) { fault_R_ = R; }
  /// The number of cycles fault_time spans.
  int faultCycles() const { return fault_cycles_; }

  /// Whether the hold may be active this cycle: active_hold configured, never saturated for fault_time, no
  /// internal fault, and the joint readings accepted for fault_time in a row.
  bool mayHoldActively(const InputGuard& guard) const;
  /// Whether the last hold was passive (an active one then restarts from the arm).
  bool holdWasPassive() const { return hold_passive_; }
  /// Whether the arm is slow enough for an active hold to restart after a passive one: the TCP speed v_tcp within
  /// hold_restart_speed of `speed_limit`, every joint within hold_restart_joint_speed of its limit.
  bool slowEnoughToRestart(const Eigen::Vector3d& v_tcp, double speed_limit, const InputGuard& guard) const;
  /// This cycle's hold was active (or not).
  void held(bool active) { hold_passive_ = !active; }
  /// An active hold saturated this cycle (or not); one that saturates for fault_time turns passive for good.
  void noteSaturation(bool saturated);
  /// The wrench may be used: accepted this cycle, and not what the latched fault is about.
  bool wrenchTrusted(const InputGuard& guard) const { return fault_ != FaultReason::Wrench && guard.wrenchTrusted(); }
  /// The share of the wrench feed-forward a hold uses: hold_feedforward while the wrench is trusted, else 0.
  double holdFeedforward(const InputGuard& guard) const;

  /// Category-2-like stop, passive: τ = Ĝ + M̂ (ωk² sat(q_c − q, e_max) − 2 ωd q̇) − share · Jᵀw, no spring while q
  /// is the fault, into out.tracker and out.tau within [lower, upper] (the torque limits, or this cycle's rate
  /// bounds within them).
  void passiveHold(RobotModel& model, const InputGuard& guard, const WrenchPath& wrench, const Matrix6J& J,
                   const VectorJ& lower, const VectorJ& upper, ControllerOutput& out) const;

 private:
  SafetyParameters safety_;
  bool joint_feedforward_ = true;
  int fault_cycles_ = 10;
  FaultReason fault_ = FaultReason::None;
  Eigen::Matrix3d fault_R_ = Eigen::Matrix3d::Identity();
  bool hold_passive_ = false;  // the fault hold ran passive: an active hold restarts from the measured state
  int hold_saturated_ = 0;     // cycles in a row the active hold saturated
  bool passive_only_ = false;  // the active hold could not hold: passive until reset
};

}  // namespace mpic
