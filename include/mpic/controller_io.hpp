// What goes into and comes out of Controller::update each cycle: the reference over the horizon with this cycle's
// limits and tracked people, the output with every stage's result, and the status that sums it up.
#pragma once

#include <Eigen/Core>

#include "mpic/contact_estimator.hpp"
#include "mpic/energy_tank.hpp"
#include "mpic/impedance.hpp"
#include "mpic/joint_map.hpp"
#include "mpic/joint_tracker.hpp"
#include "mpic/mpic.hpp"
#include "mpic/safety_parameters.hpp"
#include "mpic/tracking_margin.hpp"

namespace mpic {

/// Cartesian reference over the MPIC horizon (column k = step k) plus the orientation to hold.
struct ControllerReference {
  Eigen::Matrix3Xd p_d;                               //!< (3, Np) [m]
  Eigen::Matrix3Xd v_d;                               //!< (3, Np) [m/s]
  Eigen::Matrix3Xd a_d;                               //!< (3, Np) [m/s²]
  Eigen::Matrix3d R_d = Eigen::Matrix3d::Identity();  //!< tool orientation, base frame
  Eigen::Vector3d w_d = Eigen::Vector3d::Zero();      //!< angular velocity [rad/s]
  /// This cycle's values of mpic.constraints (empty fields: the configured ones; see ConstraintValues).
  ConstraintValues limits;
  /// This cycle's speed limit if below mpic.constraints.speed_limit (e.g. from a safety controller) [m/s].
  double speed_limit = kInf;
  /// Tracked points of people, base frame (3, ssm.points) [m]; a column of ±inf: nobody at that slot.
  Eigen::Matrix3Xd human_points;
  /// Their velocities (3, ssm.points) [m/s]; empty: ssm.human_speed toward the arm.
  Eigen::Matrix3Xd human_velocities;
  explicit ControllerReference(int Np = kDefaultHorizon);
  void holdReference(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a);
};

/// Which inputs were rejected this cycle (bits of ControllerOutput::rejected_inputs).
enum InputFlag : unsigned {
  kInputTime = 1u,
  kInputPosition = 2u,
  kInputVelocity = 4u,
  kInputWrench = 8u,
  kInputReference = 16u,
  kInputOrientation = 32u,
  kInputFrozen = 64u,   //!< joint readings bitwise identical to the previous ones while q̇ says the arm moves
  kInputLimits = 128u,  //!< a field of reference.limits or reference.speed_limit (previous values kept)
  kInputHumans = 256u,  //!< human_points or human_velocities (previous values kept)
};

#define MPIC_CONTROLLER_STATUS(E)                                                                                \
  E(Ok, "ok", "every stage nominal")                                                                             \
  E(TorqueSaturated, "torque_saturated", "the law asked for more than the limit on some joint; limit applied")   \
  E(NearSingularity, "near_singularity", "DLS damping is on (manipulability below threshold)")                   \
  E(Fallback, "fallback", "the MPIC did not solve; its fallback command was used")                               \
  E(InvalidInput, "invalid_input", "an input was rejected and replaced by a prediction (see rejected_inputs)")   \
  E(NotReset, "not_reset", "update before configure/reset: zero torque")                                         \
  E(Recovering, "recovering", "the command is outside its bounds (start outside) and returns within the limits") \
  E(JointLimited, "joint_limited",                                                                               \
    "the joint layer met a joint limit; the command was corrected to what the arm can follow")                   \
  E(Fault, "fault",                                                                                              \
    "latched (see fault_reason): braking to rest, then holding (safety.active_hold); leaves only by reset()")
MPIC_ENUM(ControllerStatus, MPIC_CONTROLLER_STATUS)

struct ControllerOutput {
  VectorJ tau;  //!< joint torque to apply, within the limits [N m]
  ControllerStatus status = ControllerStatus::NotReset;
  unsigned rejected_inputs = 0;                            //!< InputFlag bits
  FaultReason fault_reason = FaultReason::None;            //!< set while status is Fault
  int stale_cycles = 0;                                    //!< cycles since the oldest input was last accepted
  Eigen::Vector3d f_ext = Eigen::Vector3d::Zero();         //!< processed force, base frame, at the TCP [N]
  Eigen::Vector3d m_ext = Eigen::Vector3d::Zero();         //!< processed moment, base frame, about the TCP [N m]
  CartesianCommand cartesian;                              //!< p_c, v_c, a_c
  Status mpic_status = Status::NotReset;                   //!< status of the Cartesian stage
  SolverInfo mpic_info;                                    //!< its diagnostics (zeros for IC)
  JointCommand joint;                                      //!< q_c, q̇_c, R_c, diagnostics of the joint map
  JointTrackerOutput tracker;                              //!< TD, ESO, unsaturated torque
  Eigen::Vector3d tcp_position = Eigen::Vector3d::Zero();  //!< measured TCP, FK(q) [m]
  double speed_limit = kInf;      //!< the speed limit the command had this cycle (all sources, before feedback)
  double pfl_speed_limit = kInf;  //!< v_max of power and force limiting (inf: off) [m/s]
  double effective_mass = 0.0;    //!< m_R of the arm along the PFL direction (or the worst one) [kg]
  double separation = kInf;       //!< smallest TCP distance to a tracked point [m]
  double ssm_speed_limit = kInf;  //!< the speed limit of speed and separation monitoring (inf: off) [m/s]
  TrackingMarginInfo margin;      //!< how far inside its bounds the command keeps this cycle (margin: off: zeros)
  ContactInfo contact;            //!< the contact model the MPIC predicted the force with (contact: off: zeros)
  EnergyTankInfo tank;            //!< the energy tank's level and what it slowed (tank: off: zeros)
  /// The force the MPIC predicted at step Np of its plan (the environment model's; without one the force held) [N]
  Eigen::Vector3d predicted_force = Eigen::Vector3d::Zero();
  double update_time_us = 0.0;  //!< wall time of the whole update [µs]
};

/// The one status of a cycle, by precedence: a latched fault, a rejected input (rejected_inputs != 0), the
/// Cartesian stage's fallback, a command returning within its bounds, a joint limit met, the joint map near a
/// singularity (dls_damping > 0), a saturated torque; else ok.
ControllerStatus cycleStatus(bool faulted, unsigned rejected_inputs, Status cartesian, bool joint_limited,
                             double dls_damping, bool torque_saturated);

}  // namespace mpic
