// The parameters of what the arm may safely do below the MPIC's command, of the joint sensors' model and of the
// fault reaction, and the reasons a fault latches; shared by the input guard, the command governor and the fault
// supervisor.
#pragma once

#include <string>

#include "mpic/fields.hpp"

namespace mpic {

/// What the arm may safely do beyond the MPIC's own bounds (the speed and acceleration limits live in
/// mpic.constraints), the model of the joint sensors, and the fault reaction. A latched fault brakes the
/// command to rest and holds it. While the joint readings are trusted (a wrench fault; a joint fault once the
/// readings have been accepted again for fault_time) the joint tracker holds the arm there (active_hold: a
/// stiff standstill that resists a push, damped by hold_damping, with a share hold_feedforward < 1 of the
/// wrench feed-forward while the wrench is trusted, since all of it would wind up against a rigid surface; an
/// arm pushed away is tracked back with its error scaled to hold_return_error; the held command gives way to
/// the trusted force at hold_yield_stiffness, else the tracker's observer winds up against an obstacle the
/// command lies in, however shallow); one that saturates for
/// fault_time cannot hold and turns passive. Otherwise the hold
/// is passive: τ = Ĝ + M̂ (ωk² sat(q_c − q, e_max) − 2 ωd q̇), no spring while q is the fault. Damping stops the
/// arm; the spring only keeps it from drifting and, capped, never springs it back hard after a push.
struct SafetyParameters {
#define MPIC_SAFETY_FIELDS(F)                                                                                          \
  F(double, reach_margin, 0.05, Range::finite(), "m", "p_c stays this far inside the model's reach sphere; < 0: off")  \
  F(double, joint_position_margin, 0.05, Range::atLeast(0), "rad", "q_c stays this far inside the URDF limits")        \
  F(double, joint_velocity_scale, 1.0, Range::openClosed(0, 1), "", "|q̇_c| within this fraction of the URDF limits")   \
  F(double, joint_input_margin, 0.1, Range::atLeast(0), "rad",                                                         \
    "a measured q further beyond the URDF limits is rejected")                                                         \
  F(double, joint_jump_factor, 2.0, Range::atLeast(1), "",                                                             \
    "a measured |Δq| above factor · period · q̇_max (per cycle since the last accepted sample) is rejected")            \
  F(double, joint_resync_error, 0.05, Range::atLeast(0), "rad",                                                        \
    "after a joint fault, a reading this close to the prediction (q integrated from q̇) is believed again")             \
  F(double, joint_velocity_factor, 2.0, Range::atLeast(1), "", "a measured |q̇| above factor · q̇_max is rejected")      \
  F(double, fault_time, 0.02, Range::above(0), "s", "one input rejected this long without a break latches a fault")    \
  F(double, max_tracking_error, 0.01, Range::above(0).orInf(), "m",                                                    \
    "the command is pulled toward the TCP when it leads it by more")                                                   \
  F(double, speed_feedback, 4.0, Range::atLeast(0), "",                                                                \
    "the MPIC's speed limit is lowered by this times the measured TCP speed over the threshold; 0: off")               \
  F(double, speed_feedback_threshold, 0.97, Range::openClosed(0, 1), "",                                               \
    "the measured TCP speed the feedback starts at, a fraction of the speed limit")                                    \
  F(double, hold_damping, 40.0, Range::above(0), "rad/s", "fault hold ωd: joint damping 2 ωd M̂")                       \
  F(double, hold_stiffness, 5.0, Range::atLeast(0), "rad/s",                                                           \
    "fault hold ωk: joint stiffness ωk² M̂ toward the held q_c")                                                        \
  F(double, hold_error_limit, 0.1, Range::atLeast(0), "rad", "fault hold e_max: the spring's error cap per joint")     \
  F(bool, active_hold, true, Range{}, "",                                                                              \
    "the fault hold tracks the held command with the joint tracker while q is trusted; passive once it saturates for " \
    "fault_time")                                                                                                      \
  F(double, hold_feedforward, 0.5, Range::closedOpen(0, 1), "",                                                        \
    "fault hold: share of the Jᵀw feed-forward while the wrench is trusted (1 winds up on a rigid surface)")           \
  F(double, hold_return_error, 0.002, Range::above(0), "m",                                                            \
    "active hold: the tracker's error is scaled to at most this at the TCP, so a pushed arm comes back slowly")        \
  F(double, hold_restart_speed, 1.0, Range::openClosed(0, 1), "",                                                      \
    "after a joint fault the active hold restarts, at the arm's velocity, once the TCP is slower than this share of "  \
    "the speed limit")                                                                                                 \
  F(double, hold_restart_joint_speed, 0.5, Range::openClosed(0, 1), "",                                                \
    "... and every joint slower than this share of its URDF velocity limit")                                           \
  F(double, hold_yield_stiffness, 20000.0, Range::above(0).orInf(), "N/m",                                             \
    "active hold: the held command gives way to the trusted force at this stiffness, so the tracker does not wind up " \
    "against a rigid obstacle; inf: rigid")
  MPIC_FIELDS(SafetyParameters, MPIC_SAFETY_FIELDS)
  static constexpr const char* kDoc = "Limits below the command, the joint-sensor model, the fault reaction.";
  void validate(const std::string& prefix = "") const;
};

/// Why the controller latched a fault (ControllerOutput::fault_reason).
#define MPIC_FAULT_REASON(E)                                                                                \
  E(None, "none", "no fault")                                                                               \
  E(JointPosition, "joint_position",                                                                        \
    "q rejected for safety.fault_time in a row (non-finite, out of range, jump, frozen)")                   \
  E(JointVelocity, "joint_velocity", "q̇ rejected for safety.fault_time in a row")                           \
  E(Wrench, "wrench", "the wrench rejected for safety.fault_time in a row (non-finite, rated range, slew)") \
  E(Internal, "internal", "a stage produced a non-finite value")
MPIC_ENUM(FaultReason, MPIC_FAULT_REASON)

}  // namespace mpic
