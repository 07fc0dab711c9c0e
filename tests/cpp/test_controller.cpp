// The composed Controller: lifecycle, wrench path, hostile inputs, closed loop on a separate plant.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <mpic/controller.hpp>
#include <mpic/errors.hpp>
#include <random>

namespace {

using mpic::Vector6d;

Vector6d workConfig() {
  return (Vector6d() << 0.3, -1.2, 1.6, -1.9, -1.57, 0.0).finished();
}

mpic::RobotModel ur5() {
  mpic::RobotModel m(MPIC_UR5_URDF, "tool0");
  m.setToolOffset(Eigen::Vector3d(0.0, 0.0, 0.15));
  return m;
}

TEST(Controller, UpdateBeforeResetGivesZeroTorque) {
  mpic::Controller c;
  mpic::ControllerOutput out;
  mpic::ControllerReference ref;
  EXPECT_EQ(c.update(0.0, Vector6d::Zero(), Vector6d::Zero(), Vector6d::Zero(), ref, out),
            mpic::ControllerStatus::NotReset);
  EXPECT_EQ(out.tau.size(), 0);  // no arm configured: no torque at all
  EXPECT_THROW(c.reset(0.0, Vector6d::Zero(), Vector6d::Zero()), mpic::MpicError);
  c.configure(ur5(), mpic::ControllerParameters{});
  EXPECT_EQ(c.update(0.0, workConfig(), Vector6d::Zero(), Vector6d::Zero(), c.makeReference(), out),
            mpic::ControllerStatus::NotReset);
}

TEST(Controller, ResetIsBumpless) {
  const mpic::RobotModel model = ur5();
  mpic::RobotModel probe = model;
  mpic::Controller c(model, mpic::ControllerParameters{});
  auto ref = c.makeReference();
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  probe.forwardKinematics(workConfig(), p, R);
  ref.holdReference(p, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R;
  auto out = c.makeOutput();
  c.reset(0.0, workConfig(), Vector6d::Zero());
  c.update(0.002, workConfig(), Vector6d::Zero(), Vector6d::Zero(), ref, out);
  EXPECT_LT((out.tau - probe.gravity(workConfig())).norm(), 1e-6);
  const Vector6d applied = probe.gravity(workConfig()) + Vector6d::Constant(2.0);
  c.reset(0.0, workConfig(), Vector6d::Zero(), applied);
  c.update(0.002, workConfig(), Vector6d::Zero(), Vector6d::Zero(), ref, out);
  EXPECT_LT((out.tau - applied).norm(), 1e-6);
  EXPECT_EQ(out.status, mpic::ControllerStatus::Ok);
}

TEST(Controller, WrenchPathRemovesToolWeightAndExpressesForceInBaseAtTcp) {
  mpic::RobotModel model = ur5();
  mpic::ControllerParameters p;
  p.wrench.tool_mass = 0.8;
  p.wrench.tool_com = Eigen::Vector3d(0.0, 0.01, 0.07);
  p.wrench.cutoff_frequency = 0.0;
  p.wrench.bias << 0.5, -0.3, 1.0, 0.02, 0.01, -0.03;
  mpic::Controller c(model, p);
  const Vector6d q = workConfig();
  Eigen::Vector3d p_tcp;
  Eigen::Matrix3d R_tcp;
  model.forwardKinematics(q, p_tcp, R_tcp);
  const Eigen::Matrix3d R_s = R_tcp;  // tool offset is a pure translation
  // What the sensor reads: bias + tool weight + an external force applied at the TCP, in sensor axes.
  const Eigen::Vector3d f_base(3.0, -4.0, 5.0);
  const Eigen::Vector3d weight_s = R_s.transpose() * (0.8 * Eigen::Vector3d(0, 0, -9.81));
  const Eigen::Vector3d f_s = R_s.transpose() * f_base;
  const Eigen::Vector3d r_tcp(0.0, 0.0, 0.15);
  Vector6d raw;
  raw.head<3>() = p.wrench.bias.head<3>() + weight_s + f_s;
  raw.tail<3>() = p.wrench.bias.tail<3>() + p.wrench.tool_com.cross(weight_s) + r_tcp.cross(f_s);
  auto ref = c.makeReference();
  ref.holdReference(p_tcp, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R_tcp;
  auto out = c.makeOutput();
  c.reset(0.0, q, Vector6d::Zero());
  c.update(0.002, q, Vector6d::Zero(), raw, ref, out);
  EXPECT_LT((out.f_ext - f_base).norm(), 1e-9);
  EXPECT_LT(out.m_ext.norm(), 1e-9);
}

// Random and hostile inputs: the torque is finite and within the limits every cycle, and the status says why.
TEST(Controller, HostileInputsGiveFiniteLimitedTorqueAndAStatus) {
  for (auto law : {mpic::CartesianLaw::Mpic, mpic::CartesianLaw::Impedance, mpic::CartesianLaw::ClampedImpedance}) {
    for (auto tracker : {mpic::JointTrackerType::Adrc, mpic::JointTrackerType::ComputedTorque}) {
      mpic::ControllerParameters p;
      p.cartesian_law = law;
      p.joint_tracker = tracker;
      p.mpic.constraints.position_upper.x() = 0.3;
      p.mpic.constraints.velocity_upper = Eigen::Vector3d::Constant(0.05);
      mpic::Controller c(ur5(), p);
      auto ref = c.makeReference();
      auto out = c.makeOutput();
      c.reset(0.0, workConfig(), Vector6d::Zero());
      std::mt19937 rng(11);
      std::uniform_real_distribution<double> U(-1.0, 1.0);
      const double bad[] = {std::nan(""), INFINITY, -INFINITY, 1e300, -1e12, 1e7};
      int invalid = 0;
      for (int k = 1; k < 3000; ++k) {
        Vector6d q = workConfig(), qd, w;
        for (int i = 0; i < 6; ++i) {  // noisy, but what the sensors could report: the corrupt samples are below
          q[i] += 0.004 * U(rng);
          qd[i] = 2.0 * U(rng);
          w[i] = (i < 3 ? 80.0 : 15.0) * U(rng);
        }
        ref.holdReference(Eigen::Vector3d(U(rng), U(rng), U(rng)), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
        ref.R_d = Eigen::Matrix3d::Identity();
        double t = k * 0.002;
        const int which = k % 7;
        const double v = bad[k % 6];
        if (k % 3 == 0) {
          if (which == 0) q[k % 6] = v;
          if (which == 1) qd[k % 6] = v;
          if (which == 2) w[k % 6] = v;
          if (which == 3) ref.p_d(k % 3, k % 10) = v;
          if (which == 4) ref.R_d(0, 0) = v;
          if (which == 5) t = v;
          if (which == 6) ref.v_d(0, 0) = v;
        }
        const auto status = c.update(t, q, qd, w, ref, out);
        ASSERT_TRUE(out.tau.allFinite()) << "cycle " << k;
        ASSERT_TRUE(((out.tau.cwiseAbs() - c.torqueLimit()).array() <= 1e-12).all()) << "cycle " << k;
        if (k % 3 == 0) {
          ASSERT_EQ(status, mpic::ControllerStatus::InvalidInput) << "cycle " << k << " which " << which;
          ASSERT_NE(out.rejected_inputs, 0u);
          ++invalid;
        }
      }
      EXPECT_GT(invalid, 900);
    }
  }
}

TEST(Controller, ClockLeapIsFlaggedOnceThenFollowed) {
  mpic::Controller c(ur5(), mpic::ControllerParameters{});
  c.reset(0.0, workConfig(), Vector6d::Zero());
  auto ref = c.makeReference();  // holds the pose at reset
  auto out = c.makeOutput();
  EXPECT_EQ(c.update(0.002, workConfig(), Vector6d::Zero(), Vector6d::Zero(), ref, out), mpic::ControllerStatus::Ok);
  // The caller's clock jumps to wall time: one flagged cycle, then followed.
  EXPECT_EQ(c.update(1.7e9, workConfig(), Vector6d::Zero(), Vector6d::Zero(), ref, out),
            mpic::ControllerStatus::InvalidInput);
  EXPECT_EQ(out.rejected_inputs, static_cast<unsigned>(mpic::kInputTime));
  for (int k = 1; k < 5; ++k)
    EXPECT_EQ(c.update(1.7e9 + k * 0.002, workConfig(), Vector6d::Zero(), Vector6d::Zero(), ref, out),
              mpic::ControllerStatus::Ok);
  // A single garbage stamp does not drag the clock along.
  EXPECT_EQ(c.update(1e300, workConfig(), Vector6d::Zero(), Vector6d::Zero(), ref, out),
            mpic::ControllerStatus::InvalidInput);
  EXPECT_EQ(c.update(1.7e9 + 0.012, workConfig(), Vector6d::Zero(), Vector6d::Zero(), ref, out),
            mpic::ControllerStatus::Ok);
}

TEST(Controller, MadeReferenceHoldsThePoseAtReset) {
  mpic::RobotModel model = ur5();
  mpic::Controller c(model, mpic::ControllerParameters{});
  c.reset(0.0, workConfig(), Vector6d::Zero());
  const auto ref = c.makeReference();
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  model.forwardKinematics(workConfig(), p, R);
  EXPECT_LT((ref.p_d.colwise() - p).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((ref.R_d - R).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(ref.v_d.cwiseAbs().maxCoeff(), 0.0);
}

TEST(Controller, WrongReferenceShapeIsRejectedNotFatal) {
  mpic::Controller c(ur5(), mpic::ControllerParameters{});
  mpic::ControllerReference ref(3);  // horizon 3 against Np = 10
  auto out = c.makeOutput();
  c.reset(0.0, workConfig(), Vector6d::Zero());
  EXPECT_EQ(c.update(0.002, workConfig(), Vector6d::Zero(), Vector6d::Zero(), ref, out),
            mpic::ControllerStatus::InvalidInput);
  EXPECT_TRUE(out.rejected_inputs & mpic::kInputReference);
  EXPECT_TRUE(out.tau.allFinite());
}

// Closed loop on a Pinocchio plant with friction and a heavier tool: pushed toward a bound 1 cm ahead,
// the MPIC command holds it and the TCP follows within a millimetre; IC goes through.
TEST(Controller, ClosedLoopPushHeldAtBoundWithMpicNotWithIc) {
  const mpic::RobotModel model = ur5();
  mpic::RobotModel truth = model;
  truth.addToolPayload(1.0, Eigen::Vector3d(0.0, 0.0, 0.08));
  mpic::RobotModel probe = model;
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  probe.forwardKinematics(workConfig(), p0, R0);
  double excess[2] = {0.0, 0.0}, tcp_excess[2] = {0.0, 0.0};
  for (int run = 0; run < 2; ++run) {
    mpic::ControllerParameters p;
    p.cartesian_law = run == 0 ? mpic::CartesianLaw::Mpic : mpic::CartesianLaw::Impedance;
    p.mpic.constraints.position_upper.x() = p0.x() + 0.01;
    mpic::Controller c(model, p);
    auto ref = c.makeReference();
    ref.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    ref.R_d = R0;
    auto out = c.makeOutput();
    Vector6d q = workConfig(), qd = Vector6d::Zero();
    c.reset(0.0, q, qd);
    const double bound = p0.x() + 0.01;
    for (int k = 1; k * 0.002 <= 4.0; ++k) {
      const double t = k * 0.002;
      const Eigen::Vector3d f_push(20.0 * std::min(1.0, std::max(0.0, (t - 0.5) / 0.5)), 0.0,
                                   0.0);  // a hand: 0.5 s ramp
      // The sensor reads the push in its own axes (flange = TCP axes here), with its moment about the flange.
      Eigen::Vector3d pt;
      Eigen::Matrix3d Rt;
      truth.forwardKinematics(q, pt, Rt);
      Vector6d ws;
      ws.head<3>() = Rt.transpose() * f_push;
      ws.tail<3>() = Eigen::Vector3d(0, 0, 0.15).cross(Rt.transpose() * f_push);
      c.update(t, q, qd, ws, ref, out);
      excess[run] = std::max(excess[run], out.cartesian.p.x() - bound);
      tcp_excess[run] = std::max(tcp_excess[run], pt.x() - bound);
      // Plant: 1 kHz, with the push acting on the arm through the TCP Jacobian, and friction.
      for (int s = 0; s < 2; ++s) {
        const Vector6d tau_ext =
            truth.jacobian(q).transpose() * (Vector6d() << f_push, Eigen::Vector3d::Zero()).finished();
        Vector6d friction = 1.0 * qd;
        for (int i = 0; i < 6; ++i) friction[i] += 0.8 * std::tanh(qd[i] / 0.005);
        qd += 0.001 * truth.forwardDynamics(q, qd, out.tau + tau_ext - friction);
        q += 0.001 * qd;
      }
    }
  }
  std::cout << "[push at bound] MPIC command excess " << excess[0] << " m, TCP excess " << tcp_excess[0]
            << " m; IC command excess " << excess[1] << " m\n";
  EXPECT_LE(excess[0], 1e-9);
  EXPECT_LT(tcp_excess[0], 1e-3);
  EXPECT_GT(excess[1], 0.02);  // IC: 20 N / 500 N/m = 4 cm, through the 1 cm bound
}

TEST(Controller, InvalidParameters) {
  const mpic::RobotModel model = ur5();
  auto expectError = [&](const mpic::ControllerParameters& p, const std::string& field) {
    try {
      mpic::Controller c(model, p);
      FAIL() << "no error for " << field;
    } catch (const mpic::MpicError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  mpic::ControllerParameters p;
  p.torque_limit = Eigen::VectorXd::Constant(5, 10.0);
  expectError(p, "torque_limit");
  p = {};
  p.torque_limit = Eigen::VectorXd::Constant(6, 10.0);
  p.torque_limit[2] = -1.0;
  expectError(p, "torque_limit[2]");
  p = {};
  p.torque_limit_scale = 0.0;
  expectError(p, "torque_limit_scale");
  p = {};
  p.adrc.h0 = 0.0;
  expectError(p, "adrc.h0");
  p = {};
  p.adrc.r0 = Eigen::VectorXd::Constant(6, 20.0);  // one value per joint
  p.adrc.r0[4] = std::nan("");
  expectError(p, "adrc.r0[4]");
  p = {};
  p.adrc.omega_c = Eigen::VectorXd::Constant(6, 30.0);
  p.adrc.omega_c[1] = 600.0;
  expectError(p, "adrc.omega_c[1]");
  p = {};
  p.computed_torque.omega_c[0] = -1.0;  // the one value for every joint
  expectError(p, "computed_torque.omega_c[0]");
  p = {};
  p.wrench.tool_mass = -0.1;
  expectError(p, "wrench.tool_mass");
  p = {};
  p.wrench.cutoff_frequency = -5.0;
  expectError(p, "wrench.cutoff_frequency");
  p = {};
  p.wrench.bias[5] = INFINITY;
  expectError(p, "wrench.bias[5]");
  p = {};
  p.wrench.force_limit = 0.0;
  expectError(p, "wrench.force_limit");
  p = {};
  p.joint_map.damping_max = 2.0;
  expectError(p, "joint_map.damping_max");
  p = {};
  p.period = -1.0;
  expectError(p, "period = -1");
  p = {};
  p.period = 0.02;  // ω0 = 90 rad/s: period ω0 = 1.8 < 2, but ωc = 30: period ωc = 0.6 < 1; hold damping 40: 0.8 >= 0.5
  expectError(p, "safety.hold_damping");
  p = {};
  p.adrc.omega0.setConstant(200.0);
  p.period = 0.011;  // period ω0 = 2.2: the discrete observer diverges
  expectError(p, "adrc.omega0[0] = 200: must be < 2 / period");
}

}  // namespace
