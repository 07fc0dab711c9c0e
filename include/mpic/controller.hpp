// The composed interaction controller: wrench → MPIC (or IC) → joint map → ADRC (or computed torque) → τ.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "mpic/adrc.hpp"
#include "mpic/impedance.hpp"
#include "mpic/joint_map.hpp"
#include "mpic/mpic.hpp"
#include "mpic/robot_model.hpp"

namespace mpic {

/// How the Cartesian command p_c, v_c is produced from the wrench and the reference.
#define MPIC_CARTESIAN_LAW(E)                                                                        \
  E(Mpic, "mpic", "model predictive impedance control: bounds hold on the command (Sec. 3)")         \
  E(Impedance, "impedance", "plain impedance control (Eq. 6), the paper's baseline; bounds ignored") \
  E(ClampedImpedance, "clamped_impedance", "IC whose output is clipped to the bounds, what one would do without an MPC")
MPIC_ENUM(CartesianLaw, MPIC_CARTESIAN_LAW)

#define MPIC_JOINT_TRACKER(E)                                 \
  E(Adrc, "adrc", "TD + ESO + model feed-forward (Sec. 2.3)") \
  E(ComputedTorque, "computed_torque", "Eq. 2-3, no observer")
MPIC_ENUM(JointTrackerType, MPIC_JOINT_TRACKER)

/// The wrist F/T sensor's input path: bias, tool gravity, frames, filter, plausibility. The sensor sits at
/// the flange (the URDF's tool frame); the TCP is the model's tool offset from it. joint_feedforward: the
/// compliance is the MPIC's, so the tracker should follow q_c stiffly instead of leaving the push to its observer.
struct WrenchParameters {
#define MPIC_WRENCH_FIELDS(F)                                                                                         \
  F(bool, sensor_frame, true, Range{}, "", "the wrench arrives in sensor axes (else base axes, at the TCP)")          \
  F(double, tool_mass, 0.0, Range::closedOpen(0, 100), "kg", "tool mass the controller believes")                     \
  F(Eigen::Vector3d, tool_com, Eigen::Vector3d::Zero(), Range::closed(-5, 5), "m",                                    \
    "tool centre of mass, sensor frame")                                                                              \
  F(Vector6d, bias, Vector6d::Zero(), Range::finite(), "N, N m", "sensor offset, subtracted first")                   \
  F(Eigen::Vector3d, gravity, (Eigen::Vector3d(0.0, 0.0, -9.81)), Range::finite(), "m/s²", "gravity, base frame")     \
  F(double, cutoff_frequency, 50.0, Range::atLeast(0), "Hz", "first-order low-pass on the wrench, 0 = off")           \
  F(double, force_limit, 500.0, Range::above(0), "N", "rated range: |f_i| beyond this is rejected")                   \
  F(double, moment_limit, 50.0, Range::above(0), "N m", "rated range: |m_i| beyond this is rejected")                 \
  F(double, force_slew_rate, 1e5, Range::above(0).orInf(), "N/s",                                                     \
    "|Δf_i| per second beyond this is rejected (200 N per 2 ms)")                                                     \
  F(double, moment_slew_rate, 2e4, Range::above(0).orInf(), "N m/s",                                                  \
    "|Δm_i| per second beyond this is rejected (40 N m per 2 ms)")                                                    \
  F(bool, joint_feedforward, true, Range{}, "", "feed the measured wrench forward to the joint tracker as Jᵀ w")      \
  F(double, feedforward_limit, 150.0, Range::above(0).orInf(), "N",                                                   \
    "the force fed forward is clamped to this norm, the moment to 0.1 m times it (a tool pinned between a bound and " \
    "a rigid surface would wind up)")
  MPIC_FIELDS(WrenchParameters, MPIC_WRENCH_FIELDS)
  static constexpr const char* kDoc = "F/T sensor input path: bias, tool gravity, frames, filter, plausibility.";
  void validate(const std::string& prefix = "") const;
};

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

/// Body regions of ISO/TS 15066:2016, Annex A (Tables A.2 and A.3), in the table's order.
#define MPIC_BODY_REGION(E)                                \
  E(SkullForehead, "skull_forehead", "skull and forehead") \
  E(Face, "face", "face")                                  \
  E(Neck, "neck", "neck")                                  \
  E(BackShoulders, "back_shoulders", "back and shoulders") \
  E(Chest, "chest", "chest")                               \
  E(Abdomen, "abdomen", "abdomen")                         \
  E(Pelvis, "pelvis", "pelvis")                            \
  E(UpperArm, "upper_arm", "upper arms and elbow joints")  \
  E(LowerArm, "lower_arm", "lower arms and wrist joints")  \
  E(Hand, "hand", "hands and fingers")                     \
  E(ThighKnee, "thigh_knee", "thighs and knees")           \
  E(LowerLeg, "lower_leg", "lower legs")
MPIC_ENUM(BodyRegion, MPIC_BODY_REGION)

/// One row of ISO/TS 15066:2016 Annex A: the permissible transient contact force (twice the quasi-static limit of
/// Table A.2), the effective spring constant and the effective mass of the body region (Table A.3).
struct BodyRegionLimits {
  double transient_force;  //!< F_T [N]
  double stiffness;        //!< k [N/m]
  double mass;             //!< m_H [kg]
};
/// The Annex's values for `region`.
BodyRegionLimits isoBodyRegionLimits(BodyRegion region);
/// v_max = F_T / √(μ k), μ = (1/m_H + 1/m_R)⁻¹ (ISO/TS 15066:2016, Annex A, Eq. A.6) [m/s].
double pflSpeedLimit(const BodyRegionLimits& body, double robot_mass);

/// Power and force limiting (ISO/TS 15066:2016, 5.5.5 and Annex A): the command's speed toward the body region is
/// limited to the relative speed at which a transient contact stays within the region's force limit, with the
/// arm's effective mass at the TCP along that direction, m_R(u) = 1 / (uᵀ J_v M(q)⁻¹ J_vᵀ u), from the model every
/// cycle (the payload the model carries included; the person taken at rest). direction = 0: every direction, the
/// worst one (the largest m_R: the smallest eigenvalue of J_v M⁻¹ J_vᵀ) as a limit on ‖v_c‖; else a velocity
/// half-space u·v_c <= v_max along the unit direction u. The table's values may be overridden one by one.
struct PflParameters {
#define MPIC_PFL_FIELDS(F)                                                                                        \
  F(bool, enabled, false, Range{}, "", "limit the command's speed toward the body region")                        \
  F(BodyRegion, region, BodyRegion::Hand, Range{}, "", "the body region contact is possible with (ISO/TS 15066)") \
  F(double, transient_force, 0.0, Range::atLeast(0), "N", "F_T; 0: the region's (2 × Table A.2)")                 \
  F(double, stiffness, 0.0, Range::atLeast(0), "N/m", "k; 0: the region's (Table A.3)")                           \
  F(double, body_mass, 0.0, Range::atLeast(0), "kg", "m_H; 0: the region's (Table A.3)")                          \
  F(Eigen::Vector3d, direction, Eigen::Vector3d::Zero(), Range::finite(), "",                                     \
    "approach direction toward the region, base frame (any length); 0: every direction")
  MPIC_FIELDS(PflParameters, MPIC_PFL_FIELDS)
  static constexpr const char* kDoc = "ISO/TS 15066 power and force limiting: the speed toward a body region.";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
  /// The region's limits with the overrides applied.
  BodyRegionLimits limits() const;
};

/// Speed and separation monitoring (ISO/TS 15066:2016, 5.5.4) against tracked points of people
/// (ControllerReference::human_points): the protective separation distance
/// S_p = v_h (T_r + T_s) + v_r T_r + S_s + C + Z (Eq. 1 of 5.5.4, with S_s = v_r² / (2 a) and T_s = v_r / a for a
/// stop at deceleration a) becomes the largest TCP speed v_r at which the measured separation S still satisfies
/// S >= S_p, and a keep-out plane tangent to a sphere around each point holds the command outside it (the plane
/// whose normal, among the facets of mpic.constraints.norm_facets, separates them best: so the QP's matrix stays
/// fixed, and the command keeps at worst keep_out / cos θ, θ the angle to the nearest facet normal).
struct SsmParameters {
#define MPIC_SSM_FIELDS(F)                                                                                          \
  F(int, points, 0, Range::closed(0, 32), "", "tracked points (columns of human_points); 0: off")                   \
  F(double, human_speed, 1.6, Range::atLeast(0), "m/s", "v_h where no velocity is given (ISO 13855 walking speed)") \
  F(double, reaction_time, 0.1, Range::atLeast(0), "s", "T_r: sensing, processing and reaction of the system")      \
  F(double, stop_deceleration, 0.0, Range::atLeast(0), "m/s²",                                                      \
    "a: the arm's deceleration in a stop; 0: mpic.constraints.acceleration_limit")                                  \
  F(double, intrusion, 0.0, Range::atLeast(0), "m", "C: how far a body part may reach past the tracked point")      \
  F(double, uncertainty, 0.02, Range::atLeast(0), "m", "Z_d + Z_r: position uncertainty of the person and the arm") \
  F(double, keep_out, 0.1, Range::atLeast(0), "m", "the command stays this far from each point")
  MPIC_FIELDS(SsmParameters, MPIC_SSM_FIELDS)
  static constexpr const char* kDoc = "ISO/TS 15066 speed and separation monitoring against tracked points.";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
  /// The largest robot speed v_r with S_p(v_r) <= separation, for a person approaching at human_speed [m/s];
  /// `deceleration` is a (> 0).
  double speedLimit(double separation, double human_speed, double deceleration) const;
};

struct ControllerParameters {
#define MPIC_CONTROLLER_FIELDS(F)                                                                               \
  F(double, period, kDefaultPeriod, Range::openClosed(0, 1), "s", "the control period: every stage runs on it") \
  F(MpicParameters, mpic, {}, Range{}, "", "impedance, horizon, bounds, solver")                                \
  F(CartesianLaw, cartesian_law, CartesianLaw::Mpic, Range{}, "", "MPIC, IC or clamped IC")                     \
  F(JointMapParameters, joint_map, {}, Range{}, "", "Cartesian → joint (Eq. 9)")                                \
  F(JointTrackerType, joint_tracker, JointTrackerType::Adrc, Range{}, "", "ADRC or computed torque")            \
  F(AdrcParameters, adrc, {}, Range{}, "", "Eq. 10-13")                                                         \
  F(ComputedTorqueParameters, computed_torque, {}, Range{}, "", "Eq. 2-3")                                      \
  F(WrenchParameters, wrench, {}, Range{}, "", "sensor input path")                                             \
  F(SafetyParameters, safety, {}, Range{}, "", "limits below the command, sensor model, faults")                \
  F(PflParameters, pfl, {}, Range{}, "", "ISO/TS 15066 power and force limiting")                               \
  F(SsmParameters, ssm, {}, Range{}, "", "ISO/TS 15066 speed and separation monitoring")                        \
  F(Eigen::VectorXd, torque_limit, {}, Range::above(0), "N m",                                                  \
    "one per joint, or one for every joint; empty: the URDF's effort limits")                                   \
  F(double, torque_limit_scale, 1.0, Range::openClosed(0, 1), "", "applied to the torque limits")
  MPIC_FIELDS(ControllerParameters, MPIC_CONTROLLER_FIELDS)
  static constexpr const char* kDoc = "Everything a Controller is configured from.";
  /// Throws MpicError naming the first invalid field.
  void validate(const std::string& prefix = "") const;
};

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

/// Why the controller latched a fault (ControllerOutput::fault_reason).
#define MPIC_FAULT_REASON(E)                                                                                \
  E(None, "none", "no fault")                                                                               \
  E(JointPosition, "joint_position",                                                                        \
    "q rejected for safety.fault_time in a row (non-finite, out of range, jump, frozen)")                   \
  E(JointVelocity, "joint_velocity", "q̇ rejected for safety.fault_time in a row")                           \
  E(Wrench, "wrench", "the wrench rejected for safety.fault_time in a row (non-finite, rated range, slew)") \
  E(Internal, "internal", "a stage produced a non-finite value")
MPIC_ENUM(FaultReason, MPIC_FAULT_REASON)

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
  double update_time_us = 0.0;    //!< wall time of the whole update [µs]
};

/// Lifecycle: configure(model, parameters) → reset(measured state) → update(...) every parameters.period.
/// update allocates nothing, never throws, and always returns a finite torque within the limits.
class Controller {
 public:
  Controller();
  Controller(const RobotModel& model, const ControllerParameters& params);  // = configure
  ~Controller();
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;

  /// Copies the model, validates, allocates. Throws MpicError. Leaves the controller not reset.
  void configure(const RobotModel& model, const ControllerParameters& params);
  bool configured() const { return model_ != nullptr; }
  /// Bumpless start from the measured joint state: the command starts at FK(q), the trackers at (q, q̇).
  /// Clears a latched fault. A start outside the bounds is accepted and reported (resetExcess(), status
  /// recovering until the command is inside).
  void reset(double t, const VectorJ& q, const VectorJ& qd);
  /// As above, with the torque applied now, so the first output equals it.
  void reset(double t, const VectorJ& q, const VectorJ& qd, const VectorJ& tau_applied);
  /// One control cycle. wrench: [f; m] from the F/T sensor (see WrenchParameters) [N, N m].
  ControllerStatus update(double t, const VectorJ& q, const VectorJ& qd, const Vector6d& wrench,
                          const ControllerReference& reference, ControllerOutput& out);

  /// New impedance gains (and residual weight R), reached over `ramp_time` [s] without a jump in the command
  /// (Mpic::setImpedance; the plain impedance laws take them at once). Throws MpicError for a bad value.
  void setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& R, double ramp_time = 0.0);
  void setImpedance(const ImpedanceParameters& impedance, double ramp_time = 0.0) {
    setImpedance(impedance, params_.mpic.R, ramp_time);
  }
  /// A reference of the right size that holds the pose at the last reset (before a reset: zero, identity), so
  /// that a forgotten field never asks the arm to move somewhere else.
  ControllerReference makeReference() const;
  ControllerOutput makeOutput() const { return ControllerOutput{}; }
  const ControllerParameters& parameters() const { return params_; }
  /// The constraints the MPIC enforces: mpic.constraints, then the reach sphere of the model, the PFL half-space
  /// and the SSM keep-out half-spaces, as configured.
  const ConstraintParameters& constraints() const { return constraints_; }
  /// Their values in the last update (step 1).
  const ConstraintParameters& currentConstraints() const { return current_; }
  /// Excess of the start over the bounds at the last reset (0: inside) [m or m/s].
  double resetExcess() const { return reset_excess_; }
  bool faulted() const { return fault_ != FaultReason::None; }
  FaultReason faultReason() const { return fault_; }
  const VectorJ& torqueLimit() const { return limit_; }
  double period() const { return params_.period; }
  int horizon() const { return params_.mpic.Np; }
  RobotModel& model() { return *model_; }
  /// The MPIC of the Cartesian stage (nullptr under the plain impedance laws), for inspection: its last condensed
  /// QP (hessian(), gradient(), ...) and its parameters as configured.
  const Mpic* cartesianMpic() const { return mpic_.get(); }

 private:
  void processWrench(const Vector6d& raw, ControllerOutput& out);
  /// This cycle's constraint values for the MPIC: the user's, the PFL and SSM rows; the speed limit of all sources.
  unsigned prepareLimits(const ControllerReference& ref, const Matrix6J& J, ControllerOutput& out);
  void clampToBounds(CartesianCommand& c) const;
  void resetCommon(double t, const VectorJ& q, const VectorJ& qd);
  unsigned validateJoints(const VectorJ& q, const VectorJ& qd);
  unsigned validateWrench(const Vector6d& wrench);
  /// Moves the Cartesian command `current` (and the law's state) toward (p, v) as far as its position excess
  /// does not grow.
  void pullCommand(CartesianCommand& current, const Eigen::Vector3d& p, const Eigen::Vector3d& v);
  /// How far along the segment from `from` to `to` the position excess does not grow, in [0, 1].
  double reachableFraction(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const;
  /// The active hold's command gives way to the trusted force at safety.hold_yield_stiffness, as fast as the
  /// speed limit allows and as far as the bounds do (the law's state is left as it is).
  void yieldHold(CartesianCommand& c, const Eigen::Vector3d& f_ext);
  /// Fault hold without the tracker: gravity, damping on a live q̇, a PD on q_c while q is trusted.
  void holdTorque(const Matrix6J& J, ControllerOutput& out);
  /// Jᵀw of the filtered wrench, its force clamped to wrench.feedforward_limit, its moment to 0.1 m times that.
  VectorJ feedforwardTorque(const Matrix6J& J, const ControllerOutput& out) const;
  /// A command that leads the TCP by more than safety.max_tracking_error is pulled toward it.
  void pullLead(CartesianCommand& command);
  /// The joint tracker toward out.joint; false (out.tau untouched) if its torque is not finite.
  bool track(const Matrix6J& J, double feedforward, double damping, ControllerOutput& out);
  /// Restarts the controlled stop from the measured state (the trackers, the joint map, the command, as far
  /// as the bounds allow).
  void anchorHold(const Matrix6J& J);

  ControllerParameters params_;
  std::unique_ptr<RobotModel> model_;
  std::unique_ptr<Mpic> mpic_;
  std::unique_ptr<ImpedanceController> ic_;
  std::unique_ptr<JointMap> joint_map_;
  std::unique_ptr<Adrc> adrc_;
  std::unique_ptr<ComputedTorque> ct_;
  MpicInput mpic_in_;
  MpicOutput mpic_out_;
  JointTrackerInput tracker_in_;
  VectorJ limit_;
  VectorJ last_q_, last_qd_, last_tau_;
  Vector6d last_wrench_;
  VectorJ raw_q_, raw_qd_;
  Vector6d raw_wrench_;  // the previous readings as received (frozen-sensor check)
  // q̇ dead-reckoned from the model while its readings are rejected, and the joint torque of the last trusted
  // wrench that drives it.
  VectorJ pred_qd_, push_tau_;
  Eigen::Vector3d hold_offset_ = Eigen::Vector3d::Zero();  // how far the active hold has given way to the force
  Eigen::Vector3d hold_rate_ = Eigen::Vector3d::Zero();    // and how fast it does
  VectorJ q_lower_, q_upper_, qd_max_;                     // URDF limits
  ConstraintParameters constraints_, current_;
  int user_halfspaces_ = 0, user_velocity_halfspaces_ = 0;  // the user's rows come first
  double polytope_offset_ = 1.0;                            // of the norm-limit polytopes
  std::vector<Eigen::Vector3d> polytope_normals_;           // their facets: the keep-out planes' normals
  std::vector<int> keep_out_facet_;                         // per tracked point, the facet in use
  Eigen::Matrix3Xd humans_, human_v_;                       // the last accepted human points and velocities
  CartesianCommand last_command_;  // the command sent last cycle (the controlled stop starts from it)
  int stale_q_ = 0, stale_qd_ = 0, stale_w_ = 0, fault_cycles_ = 10;
  int live_cycles_ = 0;        // cycles in a row with q and q̇ accepted
  bool hold_passive_ = false;  // the fault hold ran passive: an active hold restarts from the measured state
  int hold_saturated_ = 0;     // cycles in a row the active hold saturated
  bool passive_only_ = false;  // the active hold could not hold: passive until reset
  FaultReason fault_ = FaultReason::None;
  Eigen::Matrix3d fault_R_ = Eigen::Matrix3d::Identity();
  double reset_excess_ = 0.0;
  Eigen::Matrix3d last_R_d_;
  Eigen::Vector3d last_w_d_;
  Eigen::Vector3d filt_f_, filt_m_;
  bool filter_started_ = false;
  double last_t_ = 0.0;
  double raw_t_ = 0.0;  // the last stamp as received
  bool reset_ = false;
  Eigen::Vector3d p_meas_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_meas_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_reset_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_reset_ = Eigen::Matrix3d::Identity();
};

}  // namespace mpic
