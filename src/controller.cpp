#include "mpic/controller.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

Controller::Controller() = default;
Controller::~Controller() = default;

Controller::Controller(const RobotModel& model, const ControllerParameters& params) {
  configure(model, params);
}

void Controller::configure(const RobotModel& model, const ControllerParameters& params) {
  params.validate();
  auto robot = std::make_unique<RobotModel>(model);
  const int n = robot->dof();
  VectorJ limit =
      params.torque_limit.size() != 0 ? detail::perJoint(params.torque_limit, n, "torque_limit") : robot->effortLimit();
  for (int i = 0; i < n; ++i)
    if (!(std::isfinite(limit[i]) && limit[i] > 0.0))
      fail("torque_limit[" + std::to_string(i) + "]", limit[i],
           "must be finite and > 0 [N m] (the URDF gives none for this joint: set torque_limit)");
  limit *= params.torque_limit_scale;
  const double period = params.period;
  const SafetyParameters& sp = params.safety;
  LimitComposer limits(params, *robot);
  auto cartesian = makeCartesianStage(params, limits.constraints());
  // The margin tightens the MPIC's rows; the plain laws have none to tighten.
  TrackingMarginParameters margin_params = params.margin;
  margin_params.enabled = params.margin.enabled && params.cartesian_law == CartesianLaw::Mpic;
  TrackingMargin margin(margin_params, limits.constraints(), params.mpic.Np, period);
  ContactParameters contact_params = params.contact;  // the force prediction is the MPIC's
  contact_params.enabled = params.contact.enabled && params.cartesian_law == CartesianLaw::Mpic;
  ContactEstimator contact(contact_params, period, params.wrench.cutoff_frequency);
  EnergyTankParameters tank_params = params.tank;  // the impedance laws have no ramp to stretch
  tank_params.enabled = params.tank.enabled && params.cartesian_law == CartesianLaw::Mpic;
  EnergyTank tank(tank_params, period, params.mpic.Np);
  InputGuard guard(*robot, params.safety, params.wrench, period);
  auto joint_map = std::make_unique<JointMap>(*robot, params.joint_map, period);
  {
    const VectorJ q_lo = robot->positionLower(), q_hi = robot->positionUpper();
    VectorJ lo = q_lo.array() + sp.joint_position_margin, hi = q_hi.array() - sp.joint_position_margin;
    for (int i = 0; i < n; ++i)
      if (lo[i] > hi[i]) lo[i] = hi[i] = 0.5 * (q_lo[i] + q_hi[i]);
    joint_map->setLimits(lo, hi, sp.joint_velocity_scale * guard.velocityLimit());
  }
  auto tracker = makeJointTracker(params.joint_tracker, *robot, params.adrc, params.computed_torque, period, limit);
  std::unique_ptr<MomentumObserver> observer;
  std::unique_ptr<RobotModel> observer_model;
  if (params.wrench.source == WrenchSource::Observer) {
    // A link-side torque sensor does not see the rotors' inertia: the observer's model leaves it out then.
    observer_model = std::make_unique<RobotModel>(*robot);
    if (params.wrench.observer_measured_torque) observer_model->setRotorInertia(Eigen::VectorXd::Zero(n));
    observer = std::make_unique<MomentumObserver>(*observer_model, params.wrench.observer, period);
  }
  // Nothing above threw: commit.
  params_ = params;
  limit_ = limit;
  tau_lower_ = -limit;
  tau_upper_ = limit;
  limits_ = std::move(limits);
  margin_ = std::move(margin);
  contact_ = contact;
  tank_ = tank;
  cartesian_ = std::move(cartesian);
  guard_ = guard;
  wrench_ = WrenchPath(params.wrench, period);
  governor_ = CommandGovernor(params.safety, period, limits_, *cartesian_);
  supervisor_ = FaultSupervisor(params.safety, params.wrench.joint_feedforward, period);
  joint_map_ = std::move(joint_map);
  tracker_ = std::move(tracker);
  observer_ = std::move(observer);
  observer_model_ = std::move(observer_model);
  gravity_.setZero(n);
  model_ = std::move(robot);
  mpic_in_ = MpicInput(params_.mpic.Np);
  mpic_in_.limits.assign(limits_.constraints(), params_.mpic.Np);
  if (margin_.enabled()) mpic_in_.margins.assign(limits_.constraints(), params_.mpic.Np);
  reset_ = false;
}

void Controller::setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& R, double ramp_time) {
  if (!configured()) fail("controller", "not configured", "call configure(model, parameters) first");
  cartesian_->setImpedance(impedance, R, ramp_time);
}

ControllerReference Controller::makeReference() const {
  ControllerReference ref(params_.mpic.Np);
  ref.human_points.setConstant(3, params_.ssm.points, kInf);
  ref.holdReference(p_reset_, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R_reset_;
  return ref;
}

void Controller::resetCommon(double t, const VectorJ& q, const VectorJ& qd) {
  if (!configured()) fail("controller", "not configured", "call configure(model, parameters) before reset");
  if (!std::isfinite(t)) fail("t", t, "must be finite [s]");
  const int n = model_->dof();
  if (q.size() != n)
    fail("q", std::to_string(q.size()) + " values", "must have one per joint (" + std::to_string(n) + ")");
  if (qd.size() != n)
    fail("qd", std::to_string(qd.size()) + " values", "must have one per joint (" + std::to_string(n) + ")");
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(q[i])) fail("q[" + std::to_string(i) + "]", q[i], "must be finite [rad]");
    if (!std::isfinite(qd[i])) fail("qd[" + std::to_string(i) + "]", qd[i], "must be finite [rad/s]");
  }
  Matrix6J J;
  model_->kinematics(q, p_meas_, R_meas_, J);
  const Eigen::Vector3d v0 = J.topRows<3>() * qd;
  reset_excess_ = limits_.constraints().excess(p_meas_, v0);
  last_command_ = CartesianCommand{p_meas_, v0, Eigen::Vector3d::Zero()};
  cartesian_->reset(p_meas_, v0);
  joint_map_->reset(q);
  mpic_in_.holdReference(p_meas_, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  p_reset_ = p_meas_;
  R_reset_ = R_meas_;
  guard_.reset(t, q, qd, R_meas_);
  push_tau_.setZero(n);
  governor_.releaseHold();
  margin_.reset();
  contact_.reset();
  tank_.reset();
  supervisor_.reset();
  wrench_.reset();
  if (observer_) observer_->reset(q, qd);
  gravity_ = params_.robot_adds_gravity ? model_->gravity(q) : VectorJ::Zero(n);
  reset_ = true;
}

void Controller::reset(double t, const VectorJ& q, const VectorJ& qd) {
  resetCommon(t, q, qd);
  tracker_->reset(q, qd);
  last_tau_ = model_->gravity(q);
  last_sent_ = last_tau_ - gravity_;
}

void Controller::reset(double t, const VectorJ& q, const VectorJ& qd, const VectorJ& tau_applied) {
  if (configured() && tau_applied.size() != model_->dof())
    fail("tau_applied", std::to_string(tau_applied.size()) + " values",
         "must have one per joint (" + std::to_string(model_->dof()) + ")");
  for (Eigen::Index i = 0; i < tau_applied.size(); ++i)
    if (!std::isfinite(tau_applied[i]))
      fail("tau_applied[" + std::to_string(i) + "]", tau_applied[i], "must be finite [N m]");
  resetCommon(t, q, qd);
  last_sent_ = tau_applied;
  last_tau_ = tau_applied + gravity_;
  tracker_->reset(q, qd, last_tau_);
}

void Controller::torqueBounds() {
  const double step = params_.torque_rate_limit * period();
  const bool gravity = params_.robot_adds_gravity;
  if (!std::isfinite(step) && !gravity) return;  // ± the limits, set at configuration
  tau_lower_ = -limit_;
  tau_upper_ = limit_;
  if (gravity) {
    // The torque sent within the limits too: the robot clips what it is sent there before it adds the gravity.
    tau_lower_ = tau_lower_.cwiseMax(gravity_ - limit_);
    tau_upper_ = tau_upper_.cwiseMin(gravity_ + limit_);
  }
  if (std::isfinite(step)) {
    // Within a step of the torque sent last, and within the limits (a torque given at reset beyond them is brought
    // inside at once: the limit wins). The robot that adds gravity adds this cycle's: the torque sent last cycle
    // plus it.
    const VectorJ centre = last_sent_ + gravity_;  // fixed capacity: no allocation
    tau_lower_ = tau_lower_.cwiseMax((centre.array() - step).matrix());
    tau_upper_ = tau_upper_.cwiseMin((centre.array() + step).matrix());
  }
  tau_lower_ = tau_lower_.cwiseMin(tau_upper_);
  tracker_in_.tau_lower = tau_lower_;
  tracker_in_.tau_upper = tau_upper_;
}

bool Controller::track(const Matrix6J& J, double feedforward, double damping, ControllerOutput& out) {
  tracker_in_.q = guard_.q();
  tracker_in_.qd = guard_.qd();
  tracker_in_.q_c = out.joint.q;
  tracker_in_.qd_c = out.joint.qd;
  tracker_in_.rejection = rejection_;
  if (feedforward > 0.0)
    tracker_in_.tau_ext = feedforward * wrench_.feedforwardTorque(J, out.f_ext, out.m_ext);
  else
    tracker_in_.tau_ext.setZero(model_->dof());
  if (damping > 0.0) {
    damping_tau_.noalias() = (2.0 * damping) * (model_->massMatrix(guard_.q()) * guard_.qd());
    tracker_in_.tau_ext += damping_tau_;
  } else {
    damping_tau_.setZero(model_->dof());
  }
  tracker_->update(tracker_in_, out.tracker);
  if (!out.tracker.tau.allFinite()) return false;
  out.tau = out.tracker.tau;
  return true;
}

unsigned Controller::operate(const ControllerReference& ref, const Matrix6J& J, ControllerOutput& out) {
  const unsigned flags =
      limits_.compose(ref, ArmState{J, guard_.q(), guard_.qd(), p_meas_, last_command_}, mpic_in_, out);
  // The rows tightened by what the arm's tracking of the last command missed.
  const Eigen::Vector3d v_tcp = J.topRows<3>() * guard_.qd();
  margin_.update(TrackingSample{p_meas_, v_tcp, last_command_, out.f_ext}, limits_.constraints().speed_limit, mpic_in_);
  // The contact's spring and damper for the force over the horizon.
  contact_.update(p_meas_, v_tcp, out.f_ext, mpic_in_.environment);
  out.contact = contact_.info();
  // The energy tank: the ramp's step and the reference's motion paid for, or slowed.
  if (tank_.enabled()) {
    Eigen::Vector3d dM, dK;
    cartesian_->rampStep(dM, dK);
    tank_.govern(last_command_, cartesian_->impedance(), dM, dK, mpic_in_);
    cartesian_->setRampPace(tank_.info().ramp_pace);
  }
  // The Cartesian law, then the command pulled back where it leads the arm too far.
  mpic_in_.f_ext = out.f_ext;
  out.mpic_status = cartesian_->update(mpic_in_, limits_.current(), out.cartesian, out.mpic_info);
  if (out.mpic_info.margin_dropped) margin_.dropped();
  out.margin = margin_.info();
  out.predicted_force = cartesian_->predictedForce(out.f_ext);
  governor_.pullLead(out.cartesian, p_meas_);
  // Joint map (Eq. 9) within the joint limits; what it cannot reach is fed back to the Cartesian command.
  out.joint = joint_map_->update(out.cartesian.p, out.cartesian.v, guard_.R_d(), guard_.w_d(), out.m_ext);
  if (out.joint.info.limited || out.joint.info.position_error > 1e-4)
    governor_.pull(out.cartesian, out.joint.p_reach, out.joint.v_reach);
  // The tank's balance on the command sent, the reference given restored.
  if (tank_.enabled()) tank_.account(out.cartesian, cartesian_->impedance(), p_meas_, out.f_ext, mpic_in_);
  // Joint tracking (Eq. 10-13 or Eq. 2-3); the feed-forward uses only the validated, filtered wrench.
  if (!(track(J, params_.wrench.joint_feedforward ? 1.0 : 0.0, 0.0, out) && out.cartesian.p.allFinite() &&
        out.joint.q.allFinite()))
    supervisor_.raiseInternal(joint_map_->command().R_c);
  return flags;
}

bool Controller::trustedWrenchTorque(const Matrix6J& J, const ControllerOutput& out, VectorJ& tau) const {
  if (!supervisor_.wrenchTrusted(guard_)) return false;
  Vector6d w;
  w << out.f_ext, out.m_ext;
  tau.noalias() = J.transpose() * w;
  return true;
}

const VectorJ& Controller::holdExternalTorque(const Matrix6J& J, const ControllerOutput& out) {
  // Measured: Jᵀw of the trusted wrench. Else as the tracker's observer sees it: its disturbance (the push, with the
  // model's error) and the external torque it was told of, less the hold's damping fed to it as one.
  if (trustedWrenchTorque(J, out, hold_tau_)) return hold_tau_;
  if (out.tracker.eso_disturbance_torque.size() == model_->dof())
    hold_tau_ = out.tracker.eso_disturbance_torque + tracker_in_.tau_ext - damping_tau_;
  else
    hold_tau_.setZero(model_->dof());
  return hold_tau_;
}

void Controller::stop(const Matrix6J& J, ControllerOutput& out) {
  // Brake the command within the acceleration limit (force and reference ignored) and hold it: with the joint
  // tracker while the joint readings are trusted, else passively.
  bool active = supervisor_.mayHoldActively(guard_);
  if (active && supervisor_.holdWasPassive()) {
    // From the passive hold once the arm is within the speed limit (and every joint within a share of its own):
    // the hold restarts from the arm, at its velocity, and the Cartesian stage brakes it.
    const Eigen::Vector3d v_tcp = J.topRows<3>() * guard_.qd();
    if (supervisor_.slowEnoughToRestart(v_tcp, limits_.constraints().speed_limit, guard_)) {
      last_command_ = governor_.anchor(last_command_, p_meas_, v_tcp);
      joint_map_->reset(guard_.q());
      supervisor_.holdOrientation(R_meas_);
      tracker_->reset(guard_.q(), guard_.qd(), last_tau_);
    } else {
      active = false;
    }
  }
  out.mpic_status =
      cartesian_->brake(last_command_, limits_.constraints().acceleration_limit, out.cartesian, out.mpic_info);
  supervisor_.held(active);
  if (active) {
    governor_.pullLead(out.cartesian, p_meas_);
    governor_.yieldHold(out.cartesian, out.f_ext, supervisor_.wrenchTrusted(guard_));
  } else {
    governor_.releaseHold();
  }
  out.joint = joint_map_->update(out.cartesian.p, out.cartesian.v, supervisor_.heldOrientation(),
                                 Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  if (active) {
    // An arm pushed away from the held command (further than the command may follow: past a bound, or by more
    // than max_tracking_error) is tracked back with its error scaled to hold_return_error at the TCP, so it
    // comes back slowly, never sprung back; the observer still cancels the push.
    const double lead = (out.cartesian.p - p_meas_).norm(), e_max = params_.safety.hold_return_error;
    if (lead > e_max) {
      out.joint.q = guard_.q() + (e_max / lead) * (out.joint.q - guard_.q());
      out.joint.qd.setZero();
    }
    // The tank pays for the observer's rejection of the push; not past a position bound (the stronger guarantee).
    if (tank_.enabled()) rejection_ = tank_.holdRejection(limits_.current().positionExcess(p_meas_) > 0.0);
  }
  // Part of the wrench feed-forward while the wrench is trusted: it resists a push, and lets go when the push
  // does, at once for that part (the observer alone lags both). The whole of it would, against a rigid surface,
  // cancel the reaction to the arm's own push, which then grows until the torque saturates (the held command does
  // not yield to the force); below one that loop converges.
  const bool tracked = active && track(J, supervisor_.holdFeedforward(guard_), params_.safety.hold_damping, out);
  rejection_ = 1.0;
  if (tracked) {
    // An active hold that saturates for safety.fault_time cannot hold: passive from the next cycle on.
    supervisor_.noteSaturation(out.tracker.saturated);
    if (tank_.enabled()) tank_.accountHold(guard_.q(), holdExternalTorque(J, out));
    return;
  }
  tank_.leaveHold();  // passive (or the tracker failed): the hold's balance starts again when it is active
  if (active) supervisor_.raiseInternal(supervisor_.heldOrientation());  // the tracker failed: passive from now on
  supervisor_.passiveHold(*model_, guard_, wrench_, J, tau_lower_, tau_upper_, out);
}

unsigned Controller::observeWrench(const VectorJ& tau_measured, const Matrix6J& J) {
  // The torque on the links over the last period: the one measured now (observer_measured_torque), else the one the
  // controller sent. A measurement missing or not sane is a rejected wrench sample, the torque sent standing in.
  // While the observer takes its bias (at rest, at most bias_deadline after a reset) it is a sensor being tared:
  // no force is fed (and the arm is held: update), so that the model's error at the start pose does not move the
  // arm and spoil the tare.
  const bool measured = params_.wrench.observer_measured_torque;
  const bool sane = !measured || (tau_measured.size() == model_->dof() && tau_measured.allFinite());
  observer_->update(guard_.q(), guard_.qd(), measured && sane ? tau_measured : last_tau_);
  if (!sane) return guard_.checkWrench(Vector6d::Constant(std::numeric_limits<double>::quiet_NaN()));
  return guard_.checkWrench(observer_->biasing() ? Vector6d::Zero() : observer_->wrench(J));
}

ControllerStatus Controller::update(double t, const VectorJ& q, const VectorJ& qd, const Vector6d& wrench,
                                    const ControllerReference& ref, ControllerOutput& out) {
  static const VectorJ none;
  return update(t, q, qd, wrench, none, ref, out);
}

ControllerStatus Controller::update(double t, const VectorJ& q, const VectorJ& qd, const Vector6d& wrench,
                                    const VectorJ& tau_measured, const ControllerReference& ref,
                                    ControllerOutput& out) {
  const auto start = std::chrono::steady_clock::now();
  out.rejected_inputs = 0;
  if (!reset_) {
    out.tau.setZero(configured() ? model_->dof() : 0);
    out.status = ControllerStatus::NotReset;
    out.mpic_status = Status::NotReset;
    return out.status;
  }
  // Every input checked; a rejected one is replaced by a prediction. With the observer the wrench is estimated
  // from the joints as accepted, then checked as a sensor's would be.
  Matrix6J J;
  unsigned flags = 0;
  if (observer_) {
    flags = guard_.checkTime(t) | guard_.checkJoints(q, qd, supervisor_.faulted(), last_tau_ + push_tau_);
    model_->kinematics(guard_.q(), p_meas_, R_meas_, J);
    flags |= observeWrench(tau_measured, J) | guard_.checkReference(ref, mpic_in_);
    // While the observer takes its bias the arm is held where it was reset, as for a sensor's tare: no force is
    // fed, so a reference pressing into a surface would otherwise be pushed into it ever harder, and the bias would
    // take that force in.
    if (observer_->biasing()) mpic_in_.holdReference(p_reset_, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  } else {
    flags = guard_.check(t, q, qd, wrench, ref, supervisor_.faulted(), last_tau_ + push_tau_, mpic_in_);
  }
  // An input rejected for safety.fault_time in a row latches a fault; it stays until reset(). The hold feeds
  // forward less of the wrench (none after a wrench fault): the observer takes over the rest, bumplessly (a push
  // that goes on is then rejected from the first cycle, not once the observer has learnt it).
  if (supervisor_.latch(guard_, joint_map_->command().R_c) && !supervisor_.holdWasPassive())
    tracker_->restartObserver(guard_.q(), guard_.qd(), last_tau_);

  // The measured TCP (for frames and logs), then the wrench path.
  if (!observer_) model_->kinematics(guard_.q(), p_meas_, R_meas_, J);
  if (params_.robot_adds_gravity) gravity_ = model_->gravity(guard_.q());
  out.tcp_position = p_meas_;
  wrench_.process(guard_.wrench(), R_meas_, *model_);
  out.f_ext = wrench_.force();
  out.m_ext = wrench_.moment();

  torqueBounds();
  const bool stopping = supervisor_.faulted();  // latched before this cycle's stages ran
  if (!stopping) flags |= operate(ref, J, out);
  if (stopping)
    stop(J, out);
  else if (supervisor_.faulted())
    supervisor_.passiveHold(*model_, guard_, wrench_, J, tau_lower_, tau_upper_, out);  // a stage failed
  out.tank = tank_.info();                                                              // (held through a stop)

  // Last guard: whatever happened upstream, a finite torque within the limits leaves.
  bool saturated = out.tracker.saturated;
  if (!out.tau.allFinite())
    saturated = detail::saturateBetween(model_->gravity(guard_.q()), tau_lower_, tau_upper_, out.tau) || saturated;
  if (!out.tau.allFinite()) out.tau.setZero(model_->dof());
  last_tau_ = out.tau;
  if (params_.robot_adds_gravity) out.tau -= gravity_;  // within the rate limit of the torque sent last
  last_sent_ = out.tau;
  last_command_ = out.cartesian;
  if (!trustedWrenchTorque(J, out, push_tau_) || !push_tau_.allFinite()) push_tau_.setZero(model_->dof());

  out.rejected_inputs = flags;
  out.fault_reason = supervisor_.reason();
  out.stale_cycles = guard_.staleCycles();
  out.status = cycleStatus(supervisor_.faulted(), flags, out.mpic_status, !stopping && out.joint.info.limited,
                           out.joint.info.damping, saturated);
  out.update_time_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  return out.status;
}

}  // namespace mpic
