// Safety below the command: norm limits, starts outside the bounds, the sensor model, the fault latch.
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/controller.hpp>
#include <mpic/mpic.hpp>
#include <random>

namespace {

using mpic::Vector6d;
using V3 = Eigen::Vector3d;

Vector6d workConfig() {
  return (Vector6d() << 0.0, -1.2, 1.4, -1.77, -1.57, 0.0).finished();
}

mpic::RobotModel ur5() {
  mpic::RobotModel m(MPIC_UR5_URDF, "tool0");
  m.setToolOffset(V3(0.0, 0.0, 0.15));
  return m;
}

}  // namespace

TEST(NormPolytope, LiesInsideTheUnitBallAndTouchesIt) {
  for (int facets : {6, 14, 26}) {
    const mpic::NormPolytope poly(facets);
    ASSERT_EQ(static_cast<int>(poly.normals.size()), facets);
    // Random directions: the polytope's extent along u (max u·x over {n·x <= offset}) is <= 1, found by the
    // support of the vertices: check on many points pushed to the boundary along u.
    std::mt19937 rng(5);
    std::normal_distribution<double> N(0.0, 1.0);
    double widest = 0.0;
    for (int k = 0; k < 20000; ++k) {
      const V3 u = V3(N(rng), N(rng), N(rng)).normalized();
      double t = mpic::kInf;  // the boundary along u: min over facets of offset / (n·u)
      for (const auto& n : poly.normals)
        if (n.dot(u) > 0) t = std::min(t, poly.offset / n.dot(u));
      widest = std::max(widest, t);
    }
    EXPECT_LE(widest, 1.0 + 1e-12) << facets;
    EXPECT_GT(widest, 0.98) << facets;  // tight: the vertices lie on the sphere
  }
  EXPECT_NEAR(mpic::NormPolytope(6).offset, 1.0 / std::sqrt(3.0), 1e-12);
}

// A speed limit lowered in the input while the command runs at the configured one: the command slows within the
// acceleration limit (no soft mode, no fallback) and then keeps the lower limit; inf, NaN or a value above the
// configured limit leave the configured one.
TEST(NormLimits, ASpeedLimitLoweredInTheInputIsReachedWithinTheAccelerationLimit) {
  for (auto backend : {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog}) {
    mpic::MpicParameters p;
    p.solver.backend = backend;
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero());
    auto in = mpc.makeInput();
    auto out = mpc.makeOutput();
    const double Ts = mpc.period(), a_max = p.constraints.acceleration_limit, v_max = p.constraints.speed_limit;
    const V3 v_ref = 0.6 * V3(1.0, -0.5, 0.3).normalized();  // a reference faster than the limit
    double t = 0.0;
    auto step = [&] {
      t += Ts;
      for (int k = 0; k < mpc.horizon(); ++k) {
        in.p_d.col(k) = (t + k * Ts) * v_ref;
        in.v_d.col(k) = v_ref;
      }
      in.a_d.setZero();
      return mpc.update(in, out);
    };
    for (double above : {mpic::kInf, std::nan(""), 0.4}) {
      in.speed_limit = above;
      for (int k = 0; k < 200; ++k) step();
      EXPECT_NEAR(out.command.v.norm(), v_max, 0.05 * v_max) << above;  // the polytope: within 4 % of the ball
      EXPECT_LE(out.command.v.norm(), v_max + 1e-9) << above;
    }
    for (double lower : {0.1, 0.0, -1.0}) {  // below 0.1 mm/s (0 and below included): 0.1 mm/s, a standstill
      const double floor = std::max(lower, 1e-4);
      V3 v_prev = out.command.v;
      in.speed_limit = lower;
      // The braking plan scales v_0 at the polytope's inscribed acceleration (>= a_max / √3 for any facets).
      const int n_brake = static_cast<int>(std::ceil((v_prev.norm() - floor) / (a_max / std::sqrt(3.0) * Ts)));
      for (int k = 0; k < 200; ++k) {
        const mpic::Status st = step();
        ASSERT_TRUE(st == mpic::Status::Solved || st == mpic::Status::SolvedUnconstrained) << lower << " " << k;
        ASSERT_LE(((out.command.v - v_prev) / Ts).norm(), a_max + 1e-6) << k;
        ASSERT_LE(out.command.v.norm(), v_prev.norm() + 1e-9) << k;  // it only slows down
        if (k >= n_brake) ASSERT_LE(out.command.v.norm(), floor + 1e-9) << lower << " " << k;
        v_prev = out.command.v;
      }
    }
  }
}

// A push in a random direction: the commanded speed never exceeds the limit, the acceleration never exceeds its
// limit, and a wall ahead holds (the terminal braking rows keep the plan recursively feasible).
TEST(NormLimits, SpeedAndAccelerationHoldUnderPushesAndTheWallHolds) {
  for (auto backend : {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog}) {
    mpic::MpicParameters p;
    p.solver.backend = backend;
    p.constraints.position_upper = V3(0.03, mpic::kInf, mpic::kInf);
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero());
    auto in = mpc.makeInput();
    auto out = mpc.makeOutput();
    in.holdReference(V3::Zero(), V3::Zero(), V3::Zero());
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    double vmax = 0.0;
    V3 v_prev = V3::Zero();
    for (int k = 0; k < 4000; ++k) {
      if (k % 500 == 0) in.f_ext = 150.0 * V3(std::abs(U(rng)), U(rng), U(rng)).normalized();  // toward the wall
      mpc.update(in, out);
      ASSERT_TRUE(mpic::isSolved(out.status)) << k;
      vmax = std::max(vmax, out.command.v.norm());
      EXPECT_LE(out.command.v.norm(), p.constraints.speed_limit + 1e-9) << k;
      EXPECT_LE(((out.command.v - v_prev) / mpic::kDefaultPeriod).norm(), p.constraints.acceleration_limit + 1e-6) << k;
      EXPECT_LE(out.command.p.x(), 0.03 + 1e-9) << k;
      v_prev = out.command.v;
    }
    EXPECT_GT(vmax, 0.15);  // the limit really was reached
  }
}

TEST(NormLimits, StartOutsideReturnsWithinTheLimits) {
  mpic::MpicParameters p;
  p.constraints.position_upper = V3(0.0, mpic::kInf, mpic::kInf);
  mpic::Mpic mpc(p);
  EXPECT_NEAR(mpc.reset(V3(0.01, 0, 0)), 0.01, 1e-15);  // reported
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  in.holdReference(V3(0.01, 0, 0), V3::Zero(), V3::Zero());
  int k = 0;
  V3 v_prev = V3::Zero();
  for (; k < 200 && mpc.command().p.x() > 1e-9; ++k) {
    mpc.update(in, out);
    if (out.command.p.x() > 1e-9) EXPECT_EQ(out.status, mpic::Status::SolvedSoft);  // reported while outside
    EXPECT_LE(out.command.v.norm(), p.constraints.speed_limit + 1e-9);
    EXPECT_LE(((out.command.v - v_prev) / mpic::kDefaultPeriod).norm(), p.constraints.acceleration_limit + 1e-6);
    v_prev = out.command.v;
  }
  EXPECT_LT(k, 60);  // back inside (1 cm at <= 0.25 m/s, 10 m/s²) within 120 ms
  for (int j = 0; j < 200; ++j) {
    mpc.update(in, out);
    EXPECT_LE(out.command.p.x(), 1e-9);
  }
}

TEST(NormLimits, FallbackBrakesWithinTheAccelerationLimit) {
  mpic::MpicParameters p;
  p.solver.soft_constraints = false;
  p.constraints.position_upper = V3(0.0, mpic::kInf, mpic::kInf);
  mpic::Mpic mpc(p);
  mpc.reset(V3(0.01, 0, 0), V3(0.2, 0, 0));
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  in.holdReference(V3(0.01, 0, 0), V3::Zero(), V3::Zero());
  mpc.update(in, out);
  EXPECT_EQ(out.status, mpic::Status::Infeasible);
  EXPECT_LE((0.2 - out.command.v.x()) / mpic::kDefaultPeriod, p.constraints.acceleration_limit + 1e-9);
  EXPECT_LT(out.command.v.x(), 0.2);
}

class SafetyController : public ::testing::Test {
 protected:
  void SetUp() override {
    c.configure(ur5(), params);
    c.reset(0.0, workConfig(), Vector6d::Zero());
    ref = c.makeReference();
  }
  mpic::ControllerStatus step(const Vector6d& q, const Vector6d& w = Vector6d::Zero()) {
    t += c.period();
    return c.update(t, q, qd, w, ref, out);
  }
  mpic::ControllerParameters params;
  mpic::Controller c;
  mpic::ControllerReference ref{10};
  mpic::ControllerOutput out;
  Vector6d qd = Vector6d::Zero();
  double t = 0.0;
};

TEST_F(SafetyController, OneBadJointSampleIsReplacedByThePrediction) {
  for (double offset : {0.3, 2 * M_PI, 10.0, 1e3}) {
    Vector6d q = workConfig();
    q[1] += offset;
    EXPECT_EQ(step(q), mpic::ControllerStatus::InvalidInput);
    EXPECT_TRUE(out.rejected_inputs & mpic::kInputPosition);
    EXPECT_LT((out.tau - c.model().gravity(workConfig())).cwiseAbs().maxCoeff(), 1.0) << offset;
    EXPECT_EQ(step(workConfig()), mpic::ControllerStatus::Ok);
  }
}

TEST_F(SafetyController, ARejectionLongerThanTheFaultTimeLatchesAFaultThatHolds) {
  Vector6d w = Vector6d::Zero();
  int k = 0;
  for (; k < 100 && !c.faulted(); ++k) {
    w[0] = std::nan("");
    step(workConfig(), w);
  }
  EXPECT_EQ(k, 10);  // 20 ms at Ts = 2 ms
  EXPECT_EQ(out.status, mpic::ControllerStatus::Fault);
  EXPECT_EQ(out.fault_reason, mpic::FaultReason::Wrench);
  // Latched: good samples do not clear it; the torque holds the arm against gravity, never 0 N m.
  for (int j = 0; j < 200; ++j) EXPECT_EQ(step(workConfig()), mpic::ControllerStatus::Fault);
  EXPECT_LT((out.tau - c.model().gravity(workConfig())).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_GT(out.tau.norm(), 1.0);
  c.reset(t, workConfig(), Vector6d::Zero());  // resuming is explicit
  EXPECT_EQ(step(workConfig()), mpic::ControllerStatus::Ok);
}

TEST_F(SafetyController, FrozenJointReadingsLatchAFault) {
  Vector6d q = workConfig();
  qd.setConstant(0.05);
  for (int k = 0; k < 5; ++k) {
    q += c.period() * qd;
    step(q);
  }
  EXPECT_NE(out.status, mpic::ControllerStatus::Fault);
  for (int k = 0; k < 11; ++k) step(q);  // the same reading, to the bit, while q̇ says the arm moves
  EXPECT_EQ(out.status, mpic::ControllerStatus::Fault);
  EXPECT_EQ(out.fault_reason, mpic::FaultReason::JointPosition);
  EXPECT_TRUE(out.rejected_inputs & mpic::kInputFrozen);
}

TEST_F(SafetyController, WrenchSpikeIsRejectedAndNotFedForward) {
  // A twin controller that never sees the spike gives the same torque: the spike reaches nothing.
  mpic::Controller twin(ur5(), params);
  twin.reset(0.0, workConfig(), Vector6d::Zero());
  mpic::ControllerOutput twin_out;
  Vector6d w = Vector6d::Zero();
  w[0] = 1.0;
  step(workConfig(), w);
  twin.update(t, workConfig(), qd, w, ref, twin_out);
  Vector6d spike = w;
  spike[0] = 451.0;  // under the rated range, but a step no sensor makes in one cycle
  EXPECT_EQ(step(workConfig(), spike), mpic::ControllerStatus::InvalidInput);
  EXPECT_TRUE(out.rejected_inputs & mpic::kInputWrench);
  twin.update(t, workConfig(), qd, w, ref, twin_out);
  EXPECT_LT((out.tau - twin_out.tau).cwiseAbs().maxCoeff(), 1e-9);
}

TEST_F(SafetyController, ReachSphereBoundsTheCommandUnderAPushThatDragsIt) {
  // A 60 N lift with K_z = 50 N/m would move p_c 1.2 m: the command stops inside the reach sphere, q_c stays
  // within the joint limits, and the command never exceeds the speed limit.
  Vector6d q = workConfig();
  double vmax = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const Eigen::Matrix3d R = out.joint.R_c;
    Vector6d w = Vector6d::Zero();
    w.head<3>() = (k == 0 ? Eigen::Matrix3d::Identity() : R).transpose() * V3(0, 0, 60.0);
    step(q, w);
    q = out.joint.q;  // a perfect arm: follows q_c
    vmax = std::max(vmax, out.cartesian.v.norm());
    ASSERT_LE(c.constraints().positionExcess(out.cartesian.p), 1e-9) << k;
    ASSERT_TRUE(((q - c.model().positionLower()).array() >= 0).all() &&
                ((c.model().positionUpper() - q).array() >= 0).all());
  }
  EXPECT_LE(vmax, params.mpic.constraints.speed_limit + 1e-9);
  EXPECT_LT(out.joint.info.position_error, 1e-3);  // the command is where the joints are: nothing wound up
}

// The clamped law keeps its own (unclamped) IC state; a controlled stop must start from what it sent.
TEST(SafetyClampedImpedance, ControlledStopStartsFromTheCommandSent) {
  mpic::ControllerParameters p;
  p.cartesian_law = mpic::CartesianLaw::ClampedImpedance;
  mpic::Controller c(ur5(), p);
  c.reset(0.0, workConfig(), Vector6d::Zero());
  auto ref = c.makeReference();
  mpic::ControllerOutput out;
  Vector6d q = workConfig();
  double t = 0.0;
  for (int k = 1; k < 200; ++k) {
    Vector6d w = Vector6d::Zero();
    w[2] = k < 20 ? 4.0 * k : 80.0 + 1e-3 * k;  // a lift the IC would follow faster than the speed limit
    if (k >= 150) w[2] = std::nan("");          // then the sensor dies: fault after 20 ms
    t += c.period();
    c.update(t, q, Vector6d::Zero(), w, ref, out);
    q = out.joint.q;
    ASSERT_LE(out.cartesian.v.norm(), p.mpic.constraints.speed_limit + 1e-12) << k;
  }
  EXPECT_EQ(out.status, mpic::ControllerStatus::Fault);
}
