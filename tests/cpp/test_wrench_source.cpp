// The controller on a robot like a Franka: the wrench from the momentum observer instead of a wrist sensor, the
// gravity left to the robot, libfranka's torque-rate limit, a 1 kHz cycle. The plant is the controller's own rigid-
// body model integrated finely, pushed at the TCP, so the true force is known.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <mpic/controller.hpp>

#include "ur5.hpp"

namespace {

using mpic::Vector6d;
using mpic::VectorJ;
using mpic_test::ur5WithTool;
using mpic_test::workPose;
using V3 = Eigen::Vector3d;

struct RunResult {
  double worst_step = 0.0;    // largest |Δτ| sent between cycles [N m]
  double worst_excess = 0.0;  // the torque on the joints beyond the limits [N m]
  double force_error = 0.0;   // |f̂ − f| once the push has settled [N]
  double x_offset = 0.0;      // the TCP's displacement along the push at the end [m]
  unsigned rejected = 0;      // InputFlag bits seen
  mpic::ControllerStatus status = mpic::ControllerStatus::Ok;
  mpic::FaultReason reason = mpic::FaultReason::None;
};

enum class Torque { Measured, Sent, Broken };

/// 2 s at 1 kHz holding the start pose; a 20 N push along +x from 0.5 s, a step. The robot adds g(q)
/// to what it is sent, as a Franka does; its joints are geared (rotor inertia, in the model too). `torque`: what the
/// observer is given (the link-side torque, the torque sent, or a link-side torque with a NaN from 1 s on).
RunResult frankaRun(mpic::WrenchSource source, Torque torque) {
  mpic::RobotModel model = ur5WithTool(), plant = ur5WithTool();
  // Geared joints, in the plant and the model: the rotors' inertia is on the motor side of a link-side sensor.
  const Eigen::VectorXd rotor = (Eigen::VectorXd(6) << 0.2, 0.2, 0.1, 0.05, 0.05, 0.05).finished();
  plant.setRotorInertia(rotor);
  model.setRotorInertia(rotor);
  mpic::ControllerParameters params;
  params.period = 0.001;
  params.wrench.source = source;
  params.wrench.cutoff_frequency = 0.0;
  params.robot_adds_gravity = true;
  params.torque_rate_limit = 1000.0;
  params.wrench.observer_measured_torque = torque != Torque::Sent;
  mpic::Controller c(model, params);
  VectorJ q = workPose(), qd = VectorJ::Zero(6);
  V3 p0;
  Eigen::Matrix3d R0;
  plant.forwardKinematics(q, p0, R0);
  c.reset(0.0, q, qd);
  auto ref = c.makeReference();
  auto out = c.makeOutput();
  VectorJ last = VectorJ::Zero(6), applied = plant.gravity(q);  // a Franka starts from τ_d = 0
  VectorJ link = applied;                                       // what the link-side sensors read over the last period
  const VectorJ none;
  RunResult r;
  double settled = 0.0;
  for (int k = 1; k <= 2000; ++k) {
    const double t = k * c.period();
    const V3 push(t >= 0.5 ? 20.0 : 0.0, 0.0, 0.0);
    // What a wrist sensor would read (source sensor, the reference run): the push in sensor axes at the flange.
    V3 p;
    Eigen::Matrix3d R;
    plant.forwardKinematics(q, p, R);
    Vector6d w;
    w << R.transpose() * push, V3(0, 0, 0.15).cross(R.transpose() * push);
    VectorJ measured = link;
    if (torque == Torque::Broken && t >= 1.0) measured[2] = std::numeric_limits<double>::quiet_NaN();
    c.update(t, q, qd, w, torque == Torque::Sent ? none : measured, ref, out);
    r.rejected |= out.rejected_inputs;
    r.worst_step = std::max(r.worst_step, (out.tau - last).cwiseAbs().maxCoeff());
    last = out.tau;
    applied = out.tau + plant.gravity(q);  // the robot's gravity, its own model's
    // Both the joints' torque and the torque sent within the limits (a Franka clips what it is sent).
    r.worst_excess = std::max({r.worst_excess, (applied.cwiseAbs() - c.torqueLimit()).maxCoeff(),
                               (out.tau.cwiseAbs() - c.torqueLimit()).maxCoeff()});
    if (t > 1.2) settled = std::max(settled, (out.f_ext - push).norm());
    VectorJ qdd_mean = VectorJ::Zero(6);
    for (int s = 0; s < 10; ++s) {
      Vector6d f;
      f << push, V3::Zero();
      const VectorJ qdd = plant.forwardDynamics(q, qd, applied + plant.jacobian(q).transpose() * f);
      qd += 1e-4 * qdd;
      q += 1e-4 * qd;
      qdd_mean += 0.1 * qdd;
    }
    link = applied - VectorJ(rotor.cwiseProduct(qdd_mean));
  }
  V3 p;
  Eigen::Matrix3d R;
  plant.forwardKinematics(q, p, R);
  r.force_error = settled;
  r.x_offset = p.x() - p0.x();
  r.status = out.status;
  r.reason = out.fault_reason;
  return r;
}

}  // namespace

TEST(WrenchSource, TheObserverGivesThePushAndTheArmYieldsAsWithTheWristSensor) {
  const RunResult sensor = frankaRun(mpic::WrenchSource::Sensor, Torque::Measured);
  const RunResult measured = frankaRun(mpic::WrenchSource::Observer, Torque::Measured);
  const RunResult sent = frankaRun(mpic::WrenchSource::Observer, Torque::Sent);
  for (const RunResult* r : {&sensor, &measured, &sent}) {
    // libfranka's 1 N m per 1 ms, on the torque sent (gravity excluded); the step of the push makes it bind.
    EXPECT_LE(r->worst_step, 1.0 + 1e-9);
    EXPECT_GE(r->worst_step, 1.0 - 1e-9);
    EXPECT_LE(r->worst_excess, 1e-9);  // the limits on the joints' torque (gravity included)
    EXPECT_EQ(r->rejected, 0u);
    EXPECT_EQ(r->status, mpic::ControllerStatus::Ok);
  }
  // The estimate settles on the push (the plant is the model: only the Euler step and the observer's lag remain).
  EXPECT_LT(measured.force_error, 0.5);
  EXPECT_LT(sent.force_error, 0.5);
  // The sign and the frame: a push along +x moves the TCP along +x, by the impedance's f / K, as with the sensor.
  EXPECT_GT(sensor.x_offset, 0.02);
  EXPECT_NEAR(measured.x_offset, sensor.x_offset, 0.05 * sensor.x_offset);
  EXPECT_NEAR(sent.x_offset, sensor.x_offset, 0.05 * sensor.x_offset);
}

TEST(WrenchSource, ABrokenJointTorqueReadingIsAWrenchFault) {
  const RunResult r = frankaRun(mpic::WrenchSource::Observer, Torque::Broken);
  EXPECT_NE(r.rejected & mpic::kInputWrench, 0u);
  EXPECT_EQ(r.status, mpic::ControllerStatus::Fault);
  EXPECT_EQ(r.reason, mpic::FaultReason::Wrench);
  EXPECT_LE(r.worst_step, 1.0 + 1e-9);  // the stop keeps the rate limit too
  EXPECT_LE(r.worst_excess, 1e-9);
}

TEST(WrenchSource, TheObserverNeedsNoToolWeightAndTheWristSensorsIsLeftAlone) {
  // With the observer the tool's weight is in the model's payload: a tool_mass configured for a sensor is not taken
  // off a second time (the estimate at rest stays near zero).
  mpic::RobotModel model = ur5WithTool();
  mpic::ControllerParameters params;
  params.wrench.source = mpic::WrenchSource::Observer;
  params.wrench.observer_measured_torque = false;
  params.wrench.tool_mass = 2.0;
  mpic::Controller c(model, params);
  const VectorJ q = workPose(), rest = VectorJ::Zero(6);
  c.reset(0.0, q, rest);
  auto ref = c.makeReference();
  auto out = c.makeOutput();
  for (int k = 1; k <= 200; ++k) c.update(k * c.period(), q, rest, Vector6d::Zero(), ref, out);
  EXPECT_LT(out.f_ext.norm(), 1e-6);
}

TEST(WrenchSource, WhileTheObserverTakesItsBiasNoForceIsFedThenTheModelsErrorAtTheStartIsGone) {
  // The controller's model believes a lighter tool than the arm carries: at rest that reads as a force until the
  // bias is taken. The controller feeds none meanwhile (the arm holds still), then the estimate starts from zero.
  mpic::RobotModel model = ur5WithTool(), heavier = ur5WithTool();
  heavier.addToolPayload(0.3, Eigen::Vector3d(0.0, 0.0, 0.05));
  mpic::ControllerParameters params;
  params.wrench.source = mpic::WrenchSource::Observer;
  mpic::Controller c(model, params);
  const VectorJ q = workPose(), rest = VectorJ::Zero(6);
  c.reset(0.0, q, rest);
  auto ref = c.makeReference();
  auto out = c.makeOutput();
  int fed = 0, k = 0;
  for (k = 1; k <= 400; ++k) {  // 0.8 s; the arm held still: the torque measured holds the heavier tool
    c.update(k * c.period(), q, rest, Vector6d::Zero(), heavier.gravity(q), ref, out);
    if (fed == 0 && out.f_ext.norm() > 0.0) fed = k;
  }
  // Fed from the end of the settle (17 cycles) and the window (100) on, not before.
  EXPECT_GE(fed, 117);
  EXPECT_LE(fed, 120);
  EXPECT_LT(out.f_ext.norm(), 0.05);  // the 2.9 N the tool's error reads as, taken off
}

TEST(WrenchSource, ARobotsOwnEstimateIsTakenInBaseAxesAtTheTcpLessOnlyTheBias) {
  // A Franka's O_F_ext_hat_K (negated by the interface): external only, base axes, at the TCP. No tool weight or
  // frame turn is applied to it, as they would be to a wrist sensor's reading; a configured bias still is.
  mpic::RobotModel model = ur5WithTool();
  mpic::ControllerParameters params;
  params.wrench.source = mpic::WrenchSource::Reported;
  params.wrench.tool_mass = 2.0;
  params.wrench.cutoff_frequency = 0.0;
  params.wrench.bias << 1.0, 0.0, 0.0, 0.0, 0.0, 0.0;
  mpic::Controller c(model, params);
  const VectorJ q = workPose(), rest = VectorJ::Zero(6);
  c.reset(0.0, q, rest);
  auto ref = c.makeReference();
  auto out = c.makeOutput();
  Vector6d reported;
  reported << 6.0, -3.0, 2.0, 0.1, 0.2, -0.3;
  c.update(c.period(), q, rest, reported, ref, out);
  EXPECT_LT((out.f_ext - V3(5.0, -3.0, 2.0)).norm(), 1e-12);
  EXPECT_LT((out.m_ext - V3(0.1, 0.2, -0.3)).norm(), 1e-12);
  // The same reading repeated is an estimate that rests, not a stuck sensor: never rejected for it.
  for (int k = 2; k < 200; ++k) c.update(k * c.period(), q, rest, reported, ref, out);
  EXPECT_EQ(out.rejected_inputs & mpic::kInputWrench, 0u);
  EXPECT_NE(out.status, mpic::ControllerStatus::Fault);
}
