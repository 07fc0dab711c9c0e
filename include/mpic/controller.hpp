// The composed interaction controller, a pipeline of stages each cycle:
//   input guard → fault supervisor → wrench path → limit composer → tracking margin → contact estimator → energy tank
//   → Cartesian stage (MPIC or IC)
//   → command governor → joint map → joint tracker (ADRC or computed torque) → last guard → τ,
// and, once a fault has latched, the controlled stop (the Cartesian stage braking, the hold active or passive).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "mpic/adrc.hpp"
#include "mpic/cartesian_stage.hpp"
#include "mpic/command_governor.hpp"
#include "mpic/contact_estimator.hpp"
#include "mpic/controller_io.hpp"
#include "mpic/controller_parameters.hpp"
#include "mpic/energy_tank.hpp"
#include "mpic/fault_supervisor.hpp"
#include "mpic/impedance.hpp"
#include "mpic/input_guard.hpp"
#include "mpic/iso15066.hpp"
#include "mpic/joint_map.hpp"
#include "mpic/joint_tracker.hpp"
#include "mpic/limit_composer.hpp"
#include "mpic/momentum_observer.hpp"
#include "mpic/mpic.hpp"
#include "mpic/robot_model.hpp"
#include "mpic/safety_parameters.hpp"
#include "mpic/tracking_margin.hpp"
#include "mpic/wrench_path.hpp"

namespace mpic {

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
  /// As above, with the torque applied now (as sent: without the gravity a robot adds), so the first output
  /// equals it.
  void reset(double t, const VectorJ& q, const VectorJ& qd, const VectorJ& tau_applied);
  /// One control cycle. wrench: [f; m] from the F/T sensor, or the robot's estimate (wrench.source: see
  /// WrenchParameters) [N, N m]; ignored with the observer as the source.
  ControllerStatus update(double t, const VectorJ& q, const VectorJ& qd, const Vector6d& wrench,
                          const ControllerReference& reference, ControllerOutput& out);
  /// As above with the link-side joint torques measured now (Franka's tau_J) [N m], which the momentum observer
  /// takes (wrench.source observer, observer_measured_torque). A reading that is missing (empty), not finite or of
  /// the wrong size is rejected as a wrench sample would be, and the torque sent stands in. After a reset, while the
  /// observer takes its bias (at rest, at most wrench.observer.bias_deadline), the arm is held at the reset pose
  /// and no force is fed: a tare.
  ControllerStatus update(double t, const VectorJ& q, const VectorJ& qd, const Vector6d& wrench,
                          const VectorJ& tau_measured, const ControllerReference& reference, ControllerOutput& out);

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
  const ConstraintParameters& constraints() const { return limits_.constraints(); }
  /// Their values in the last update (step 1).
  const ConstraintParameters& currentConstraints() const { return limits_.current(); }
  /// Excess of the start over the bounds at the last reset (0: inside) [m or m/s].
  double resetExcess() const { return reset_excess_; }
  bool faulted() const { return supervisor_.faulted(); }
  FaultReason faultReason() const { return supervisor_.reason(); }
  const VectorJ& torqueLimit() const { return limit_; }
  double period() const { return params_.period; }
  int horizon() const { return params_.mpic.Np; }
  RobotModel& model() { return *model_; }
  /// The MPIC of the Cartesian stage (nullptr under the plain impedance laws), for inspection: its last condensed
  /// QP (hessian(), gradient(), ...) and its parameters as configured.
  const Mpic* cartesianMpic() const { return cartesian_ ? cartesian_->mpic() : nullptr; }

 private:
  void resetCommon(double t, const VectorJ& q, const VectorJ& qd);
  /// In operation: limits, the Cartesian stage, the governor, the joint map, the tracker. Returns InputFlag bits.
  unsigned operate(const ControllerReference& ref, const Matrix6J& J, ControllerOutput& out);
  /// Controlled stop after a fault: the command braked and held, the hold active or passive.
  void stop(const Matrix6J& J, ControllerOutput& out);
  /// This cycle's torque bounds on the joints' torque: ± the limits, within torque_rate_limit · period of the torque
  /// sent last; with robot_adds_gravity the torque sent (the joints' less g(q)) within ± the limits too, and the
  /// step taken from the torque sent last plus the gravity the robot adds now.
  void torqueBounds();
  /// The wrench of this cycle with the observer as the source, from the accepted joints and `tau_measured` (or
  /// the torque of the last cycle); its plausibility checked as a sensor's. Returns InputFlag bits.
  unsigned observeWrench(const VectorJ& tau_measured, const Matrix6J& J);
  /// The joint tracker toward out.joint with `feedforward` times the clamped Jᵀw and joint damping 2 `damping` M̂ q̇
  /// fed to it; false (out.tau untouched) if its torque is not finite.
  bool track(const Matrix6J& J, double feedforward, double damping, ControllerOutput& out);
  /// Jᵀw of this cycle's wrench into `tau` where it is trusted; false (tau untouched) where not.
  bool trustedWrenchTorque(const Matrix6J& J, const ControllerOutput& out, VectorJ& tau) const;
  /// The external joint torque in the active hold, for the tank's balance: the trusted wrench's, else as the
  /// tracker's observer sees it (zero for a tracker without one).
  const VectorJ& holdExternalTorque(const Matrix6J& J, const ControllerOutput& out);

  ControllerParameters params_;
  std::unique_ptr<RobotModel> model_;  // the stages below refer to it
  InputGuard guard_;
  FaultSupervisor supervisor_;
  WrenchPath wrench_;
  LimitComposer limits_;
  TrackingMargin margin_;
  ContactEstimator contact_;
  EnergyTank tank_;
  std::unique_ptr<CartesianStage> cartesian_;
  CommandGovernor governor_;
  std::unique_ptr<JointMap> joint_map_;
  std::unique_ptr<JointTracker> tracker_;
  MpicInput mpic_in_;
  JointTrackerInput tracker_in_;
  VectorJ limit_;
  VectorJ tau_lower_, tau_upper_;  // this cycle's torque bounds (torqueBounds)
  VectorJ last_tau_;               // the joints' torque of the last cycle (with the gravity the robot adds)
  VectorJ last_sent_;              // the torque sent last cycle (last_tau_ less the gravity the robot added)
  VectorJ gravity_;                // g(q) the robot adds this cycle (robot_adds_gravity; else zero)
  std::unique_ptr<RobotModel> observer_model_;  // wrench.source observer: the model, its rotor inertia as measured
  std::unique_ptr<MomentumObserver> observer_;
  VectorJ damping_tau_;     // the joint damping the last track() fed the tracker as an external torque
  VectorJ hold_tau_;        // holdExternalTorque's
  double rejection_ = 1.0;  // the share of its observed disturbance the tracker cancels (the tank's, in a hold)
  VectorJ push_tau_;        // Jᵀw of the last trusted wrench: with last_tau_ it drives the dead reckoning of q̇
  CartesianCommand last_command_;  // the command sent last cycle (the controlled stop starts from it)
  double reset_excess_ = 0.0;
  bool reset_ = false;
  Eigen::Vector3d p_meas_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_meas_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_reset_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_reset_ = Eigen::Matrix3d::Identity();
};

}  // namespace mpic
