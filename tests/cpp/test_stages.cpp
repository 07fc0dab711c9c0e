// The controller's stages, each on its own: ISO/TS 15066 functions, the input guard, the wrench path, the limit
// composer, the Cartesian stage, the command governor, the fault supervisor, the joint tracker interface, and the
// status precedence. (The composed pipeline is tested in test_controller.cpp and test_safety.cpp.)
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <mpic/controller.hpp>

#include "ur5.hpp"

namespace {

using mpic::Vector6d;
using V3 = Eigen::Vector3d;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using mpic_test::ur5WithTool;
using mpic_test::workPose;

mpic::VectorJ vec(const Vector6d& v) {
  return mpic::VectorJ(v);
}

}  // namespace

// ---- ISO/TS 15066 --------------------------------------------------------------------------------------------

TEST(Iso15066, TheAnnexValuesOfTheHandAndTheTransientDoubling) {
  const mpic::BodyRegionLimits hand = mpic::isoBodyRegionLimits(mpic::BodyRegion::Hand);
  EXPECT_DOUBLE_EQ(hand.transient_force, 280.0);  // 2 × 140 N (Table A.2, A.3.3)
  EXPECT_DOUBLE_EQ(hand.stiffness, 75e3);         // 75 N/mm (Table A.3)
  EXPECT_DOUBLE_EQ(hand.mass, 0.6);
}

TEST(Iso15066, PflSpeedIsTheForceOverTheRootOfReducedMassTimesStiffness) {
  const mpic::BodyRegionLimits b{100.0, 1e4, 2.0};
  for (double m_R : {0.5, 3.0, 40.0}) {
    const double mu = 1.0 / (1.0 / 2.0 + 1.0 / m_R);
    EXPECT_NEAR(mpic::pflSpeedLimit(b, m_R), 100.0 / std::sqrt(mu * 1e4), 1e-12);
    // The transient energy at that speed is the spring's at the force limit: ½ μ v² = F² / (2 k).
    const double v = mpic::pflSpeedLimit(b, m_R);
    EXPECT_NEAR(0.5 * mu * v * v, 100.0 * 100.0 / (2.0 * 1e4), 1e-9);
  }
  mpic::PflParameters p;
  p.region = mpic::BodyRegion::Face;
  p.stiffness = 1234.0;
  EXPECT_DOUBLE_EQ(p.limits().stiffness, 1234.0);
  EXPECT_DOUBLE_EQ(p.limits().transient_force, 130.0);  // the region's
}

TEST(Iso15066, SsmSpeedLimitMakesTheSeparationEqualTheProtectiveDistance) {
  mpic::SsmParameters s;
  s.reaction_time = 0.1;
  s.intrusion = 0.05;
  s.uncertainty = 0.02;
  const double a = 3.0, v_h = 1.6;
  for (double S : {0.4, 0.8, 2.0}) {
    const double v_r = s.speedLimit(S, v_h, a);
    ASSERT_GT(v_r, 0.0);
    const double T_s = v_r / a, S_s = v_r * v_r / (2.0 * a);
    const double S_p = v_h * (s.reaction_time + T_s) + v_r * s.reaction_time + S_s + s.intrusion + s.uncertainty;
    EXPECT_NEAR(S_p, S, 1e-12);
  }
  EXPECT_EQ(s.speedLimit(0.2, v_h, a), 0.0);  // closer than v_h T_r + C + Z: stop
}

// ---- input guard ----------------------------------------------------------------------------------------------

class Guard : public ::testing::Test {
 protected:
  mpic::RobotModel model = ur5WithTool();
  mpic::SafetyParameters safety;
  mpic::WrenchParameters wrench;
  mpic::InputGuard guard{model, safety, wrench, 0.002};
  mpic::VectorJ q0 = vec(workPose());
  mpic::VectorJ qd0 = vec(Vector6d::Constant(0.1));
  void SetUp() override { guard.reset(0.0, q0, qd0, Eigen::Matrix3d::Identity()); }
};

TEST_F(Guard, ARejectedJointSampleIsPredictedFromTheVelocity) {
  const mpic::VectorJ tau = model.gravity(q0);
  const mpic::VectorJ q1 = q0 + 0.002 * qd0;
  EXPECT_EQ(guard.checkJoints(q1, qd0, false, tau), 0u);
  mpic::VectorJ bad = q1;
  bad[2] = kNaN;
  EXPECT_EQ(guard.checkJoints(bad, qd0, false, tau), unsigned(mpic::kInputPosition));
  EXPECT_LT((guard.q() - (q1 + 0.002 * qd0)).norm(), 1e-15);  // integrated from the accepted q̇
  EXPECT_EQ(guard.staleJointPositions(), 1);
  EXPECT_EQ(guard.liveCycles(), 0);
  // A jump larger than the velocity limit explains is rejected too; a plausible step is accepted again.
  mpic::VectorJ jump = guard.q();
  jump[0] += 0.1;
  EXPECT_EQ(guard.checkJoints(jump, qd0, false, tau), unsigned(mpic::kInputPosition));
  EXPECT_EQ(guard.checkJoints(guard.q() + 0.002 * qd0, qd0, false, tau), 0u);
  EXPECT_EQ(guard.staleJointPositions(), 0);
  EXPECT_EQ(guard.liveCycles(), 1);
}

TEST_F(Guard, AReadingOfTheWrongLengthIsRejectedNotIndexed) {
  const mpic::VectorJ tau = model.gravity(q0);
  const mpic::VectorJ short_q = q0.head(5);
  EXPECT_EQ(guard.checkJoints(short_q, qd0, false, tau), unsigned(mpic::kInputPosition));
  EXPECT_EQ(guard.q().size(), 6);
}

TEST_F(Guard, FrozenReadingsAreRejectedAndTheVelocityIsDeadReckoned) {
  const mpic::VectorJ tau = model.gravity(q0);  // gravity compensated: the dead reckoning keeps q̇
  const mpic::VectorJ q1 = q0 + 0.002 * qd0;
  EXPECT_EQ(guard.checkJoints(q1, qd0, false, tau), 0u);
  const unsigned flags = guard.checkJoints(q1, qd0, false, tau);  // bitwise the same, q̇ ≠ 0
  EXPECT_TRUE(flags & mpic::kInputFrozen);
  EXPECT_TRUE(flags & mpic::kInputPosition);
  EXPECT_TRUE(flags & mpic::kInputVelocity);
  EXPECT_EQ(guard.staleJointVelocities(), 1);
  // Dead reckoning with gravity compensated: the velocity changes by Ts M⁻¹(−C q̇) only, a small amount.
  EXPECT_LT((guard.qdForDamping() - qd0).norm(), 1e-3);
  EXPECT_GT((guard.qdForDamping() - qd0).norm(), 0.0);
  EXPECT_EQ(guard.qd(), qd0);  // the last accepted one is kept apart
}

TEST_F(Guard, TimeThatLeapsOrRunsBackIsRejectedAndAConsistentOneResynchronises) {
  EXPECT_EQ(guard.checkTime(0.002), 0u);
  EXPECT_EQ(guard.checkTime(0.001), unsigned(mpic::kInputTime));  // backwards
  EXPECT_EQ(guard.checkTime(kNaN), unsigned(mpic::kInputTime));
  EXPECT_EQ(guard.checkTime(50.0), unsigned(mpic::kInputTime));  // a leap
  EXPECT_EQ(guard.checkTime(50.002), 0u);                        // consistent with the last raw stamp: resync
}

TEST_F(Guard, AWrenchBeyondTheSlewRateOrStuckIsRejected) {
  Vector6d w = Vector6d::Zero();
  w[0] = 10.0;
  EXPECT_EQ(guard.checkWrench(w), 0u);
  EXPECT_EQ(guard.checkWrench(w), unsigned(mpic::kInputWrench));  // stuck: bitwise repeated, not zero
  Vector6d spike = w;
  spike[1] = 0.5 * wrench.force_slew_rate * 0.002 * 3.0;  // 1.5 times the allowance
  EXPECT_EQ(guard.checkWrench(spike), unsigned(mpic::kInputWrench));
  EXPECT_EQ(guard.staleWrench(), 2);
  EXPECT_EQ(guard.wrench(), w);  // the last accepted one
  Vector6d next = w;
  next[1] = 1.0;
  EXPECT_EQ(guard.checkWrench(next), 0u);
  EXPECT_TRUE(guard.wrenchTrusted());
}

TEST_F(Guard, AReferenceOfTheWrongSizeOrNotARotationKeepsTheLastOne) {
  mpic::MpicInput in(10);
  mpic::ControllerReference ref(10);
  ref.p_d.setConstant(0.3);
  EXPECT_EQ(guard.checkReference(ref, in), 0u);
  EXPECT_EQ(in.p_d, ref.p_d);
  mpic::ControllerReference wrong(7);
  wrong.R_d = 2.0 * Eigen::Matrix3d::Identity();
  const unsigned flags = guard.checkReference(wrong, in);
  EXPECT_EQ(flags, unsigned(mpic::kInputReference | mpic::kInputOrientation));
  EXPECT_EQ(in.p_d, ref.p_d);
  EXPECT_EQ(guard.R_d(), Eigen::Matrix3d::Identity());
}

// ---- wrench path ----------------------------------------------------------------------------------------------

TEST(WrenchPathStage, TheToolsWeightIsRemovedAtAnyOrientationAndTheMomentCarriedToTheTcp) {
  const mpic::RobotModel model = ur5WithTool();
  mpic::WrenchParameters p;
  p.tool_mass = 1.5;
  p.tool_com = V3(0.0, 0.0, 0.05);
  p.cutoff_frequency = 0.0;
  mpic::WrenchPath path(p, 0.002);
  for (const V3& axis : {V3(1, 0, 0), V3(0, 1, 1).normalized(), V3(0.3, -0.2, 0.9).normalized()}) {
    const Eigen::Matrix3d R_tcp = Eigen::AngleAxisd(1.1, axis).toRotationMatrix();
    const Eigen::Matrix3d R_s = R_tcp * model.toolOffsetRotation().transpose();
    // What the sensor reads of the tool alone: its weight and the weight's moment, in sensor axes.
    const V3 weight = R_s.transpose() * (p.tool_mass * p.gravity);
    Vector6d raw;
    raw << weight, p.tool_com.cross(weight);
    path.process(raw, R_tcp, model);
    EXPECT_LT(path.force().norm(), 1e-12);
    EXPECT_LT(path.moment().norm(), 1e-12);
    // A push f at the TCP (base axes): the sensor at the flange reads f and the moment of f about the flange.
    const V3 f(5.0, -3.0, 2.0);
    const V3 F = R_s.transpose() * f;
    raw << weight + F, p.tool_com.cross(weight) + model.toolOffsetPosition().cross(F);
    path.process(raw, R_tcp, model);
    EXPECT_LT((path.force() - f).norm(), 1e-12);
    EXPECT_LT(path.moment().norm(), 1e-12);  // about the TCP: none
  }
}

TEST(WrenchPathStage, TheFilterPassesTheFirstSampleThenLagsAsAFirstOrderLowPass) {
  const mpic::RobotModel model = ur5WithTool();
  mpic::WrenchParameters p;
  p.sensor_frame = false;
  p.cutoff_frequency = 20.0;
  mpic::WrenchPath path(p, 0.002);
  Vector6d raw = Vector6d::Zero();
  raw[2] = 10.0;
  path.process(raw, Eigen::Matrix3d::Identity(), model);
  EXPECT_DOUBLE_EQ(path.force()[2], 10.0);
  raw[2] = 20.0;
  path.process(raw, Eigen::Matrix3d::Identity(), model);
  const double alpha = 1.0 - std::exp(-2.0 * M_PI * 20.0 * 0.002);
  EXPECT_NEAR(path.force()[2], 10.0 + alpha * 10.0, 1e-12);
  path.reset();
  path.process(raw, Eigen::Matrix3d::Identity(), model);
  EXPECT_DOUBLE_EQ(path.force()[2], 20.0);  // after a reset the first sample passes again
}

TEST(WrenchPathStage, TheFeedForwardIsJacobianTransposeOfTheClampedWrench) {
  mpic::RobotModel model = ur5WithTool();
  mpic::WrenchParameters p;
  p.feedforward_limit = 50.0;
  const mpic::WrenchPath path(p, 0.002);
  const mpic::Matrix6J J = model.jacobian(vec(workPose()));
  const V3 f(30.0, 0.0, 0.0), m(0.0, 1.0, 0.0);
  Vector6d w;
  w << f, m;
  EXPECT_LT((path.feedforwardTorque(J, f, m) - J.transpose() * w).norm(), 1e-12);  // within the limits: as is
  const V3 big(300.0, 400.0, 0.0), big_m(0.0, 0.0, 20.0);
  w << big * (50.0 / 500.0), big_m * (5.0 / 20.0);
  EXPECT_LT((path.feedforwardTorque(J, big, big_m) - J.transpose() * w).norm(), 1e-9);
}

// ---- limit composer -------------------------------------------------------------------------------------------

TEST(LimitComposerStage, TheRowsAreTheUsersThenTheReachSphereThenOneKeepOutPerFacetAndPerson) {
  mpic::RobotModel model = ur5WithTool();
  mpic::ControllerParameters params;
  params.mpic.constraints.halfspaces.push_back({V3(0, 0, -1), -0.1});
  params.ssm.points = 2;
  const mpic::LimitComposer limits(params, model);
  const int facets = params.mpic.constraints.norm_facets;
  ASSERT_EQ(static_cast<int>(limits.constraints().halfspaces.size()), 1 + facets + 2 * facets);
  EXPECT_EQ(limits.constraints().halfspaces[0].n, V3(0, 0, -1));
  params.safety.reach_margin = -1.0;  // off
  params.ssm.points = 0;
  EXPECT_EQ(mpic::LimitComposer(params, model).constraints().halfspaces.size(), 1u);
  params.safety.reach_margin = 10.0;  // beyond the arm's reach
  EXPECT_THROW(mpic::LimitComposer(params, model), mpic::MpicError);
}

TEST(LimitComposerStage, EmptyFieldsTakeTheConfiguredValuesAndTheArmsSpeedLowersTheLimit) {
  mpic::RobotModel model = ur5WithTool();
  mpic::ControllerParameters params;
  params.mpic.constraints.position_upper = V3(0.5, mpic::kInf, 0.4);
  mpic::LimitComposer limits(params, model);
  mpic::MpicInput in(params.mpic.Np);
  in.limits.assign(limits.constraints(), params.mpic.Np);
  mpic::ControllerReference ref(params.mpic.Np);
  mpic::ControllerOutput out;
  const mpic::VectorJ q = vec(workPose());
  V3 p;
  Eigen::Matrix3d R;
  mpic::Matrix6J J;
  model.kinematics(q, p, R, J);
  const mpic::CartesianCommand command{p, V3::Zero(), V3::Zero()};
  // At rest: the configured limit, no speed row lowered.
  const mpic::VectorJ rest = mpic::VectorJ::Zero(6);
  EXPECT_EQ(limits.compose(ref, mpic::ArmState{J, q, rest, p, command}, in, out), 0u);
  EXPECT_EQ(in.limits.position_upper.col(0), V3(0.5, mpic::kInf, 0.4));
  EXPECT_EQ(in.speed_limit, mpic::kInf);  // the configured one: no value for the cycle
  EXPECT_EQ(limits.current().position_upper, V3(0.5, mpic::kInf, 0.4));
  // The arm 10 % over the limit: lowered by speed_feedback times the excess over the threshold.
  const double v_max = params.mpic.constraints.speed_limit;
  const Eigen::Matrix<double, 3, 6> Jv = J.topRows<3>();
  const mpic::VectorJ qd = Jv.completeOrthogonalDecomposition().solve(V3(1.1 * v_max, 0, 0));
  ASSERT_NEAR((Jv * qd).norm(), 1.1 * v_max, 1e-9);
  EXPECT_EQ(limits.compose(ref, mpic::ArmState{J, q, qd, p, command}, in, out), 0u);
  const double over = 1.1 * v_max - params.safety.speed_feedback_threshold * v_max;
  EXPECT_NEAR(in.speed_limit, v_max - params.safety.speed_feedback * over, 1e-9);
  EXPECT_EQ(out.speed_limit, v_max);  // the limit of every source, before the feedback
  // A speed limit that is NaN is rejected; the configured one stays.
  ref.speed_limit = kNaN;
  EXPECT_EQ(limits.compose(ref, mpic::ArmState{J, q, rest, p, command}, in, out), unsigned(mpic::kInputLimits));
}

TEST(LimitComposerStage, SsmSetsTheNearestPersonsSpeedLimitAndOneKeepOutRow) {
  mpic::RobotModel model = ur5WithTool();
  mpic::ControllerParameters params;
  params.ssm.points = 1;
  mpic::LimitComposer limits(params, model);
  mpic::MpicInput in(params.mpic.Np);
  in.limits.assign(limits.constraints(), params.mpic.Np);
  mpic::ControllerReference ref(params.mpic.Np);
  const mpic::VectorJ q = vec(workPose()), rest = mpic::VectorJ::Zero(6);
  V3 p;
  Eigen::Matrix3d R;
  mpic::Matrix6J J;
  model.kinematics(q, p, R, J);
  const mpic::CartesianCommand command{p, V3::Zero(), V3::Zero()};
  ref.human_points = p + V3(0.8, 0.0, 0.0);
  mpic::ControllerOutput out;
  EXPECT_EQ(limits.compose(ref, mpic::ArmState{J, q, rest, p, command}, in, out), 0u);
  EXPECT_NEAR(out.separation, 0.8, 1e-12);
  const double a = params.mpic.constraints.acceleration_limit;
  EXPECT_DOUBLE_EQ(out.ssm_speed_limit, params.ssm.speedLimit(0.8, params.ssm.human_speed, a));
  const int facets = params.mpic.constraints.norm_facets, base = facets;  // after the reach sphere's rows
  int finite = 0;
  for (int i = 0; i < facets; ++i) finite += std::isfinite(in.limits.halfspace_offsets(base + i, 0)) ? 1 : 0;
  EXPECT_EQ(finite, 1);                      // one facet's plane keeps the command out, the others are free
  ref.human_points.setConstant(mpic::kInf);  // nobody there
  limits.compose(ref, mpic::ArmState{J, q, rest, p, command}, in, out);
  EXPECT_EQ(out.ssm_speed_limit, mpic::kInf);
  EXPECT_TRUE(in.limits.halfspace_offsets.middleRows(base, facets).array().isInf().all());
}

// ---- Cartesian stage ------------------------------------------------------------------------------------------

TEST(CartesianStageChoice, TheLawIsChosenAtConfigurationAndTheClampedOneStaysInTheBox) {
  mpic::ControllerParameters params;
  params.mpic.constraints.position_upper = V3(mpic::kInf, mpic::kInf, 0.3);
  const mpic::ConstraintParameters& c = params.mpic.constraints;
  EXPECT_NE(mpic::makeCartesianStage(params, c)->mpic(), nullptr);
  params.cartesian_law = mpic::CartesianLaw::Impedance;
  auto plain = mpic::makeCartesianStage(params, c);
  params.cartesian_law = mpic::CartesianLaw::ClampedImpedance;
  auto clamped = mpic::makeCartesianStage(params, c);
  EXPECT_EQ(clamped->mpic(), nullptr);
  mpic::MpicInput in(params.mpic.Np);
  in.holdReference(V3(0.4, 0.0, 0.5), V3::Zero(), V3::Zero());  // the reference above the bound
  mpic::CartesianCommand a, b;
  mpic::SolverInfo info;
  plain->reset(V3(0.4, 0.0, 0.29), V3::Zero());
  clamped->reset(V3(0.4, 0.0, 0.29), V3::Zero());
  for (int k = 0; k < 500; ++k) {
    plain->update(in, c, a, info);
    clamped->update(in, c, b, info);
    ASSERT_LE(b.p.z(), 0.3);
  }
  EXPECT_GT(a.p.z(), 0.45);  // plain IC ignores the bound
  EXPECT_DOUBLE_EQ(b.p.z(), 0.3);
}

TEST(CartesianStageChoice, ClampToBoundsProjectsOntoHalfSpacesAndRemovesTheVelocityIntoThem) {
  mpic::ConstraintParameters b;
  b.halfspaces.push_back({V3(2.0, 0.0, 0.0), 1.0});  // x <= 0.5
  b.speed_limit = 0.25;
  mpic::CartesianCommand c{V3(0.7, 0.1, 0.0), V3(0.2, 0.1, 0.0), V3::Zero()};
  mpic::clampToBounds(c, b);
  EXPECT_NEAR(c.p.x(), 0.5, 1e-15);
  EXPECT_EQ(c.v.x(), 0.0);
  EXPECT_EQ(c.v.y(), 0.1);
  c.v = V3(0.0, 1.0, 0.0);
  mpic::clampToBounds(c, b);
  EXPECT_NEAR(c.v.norm(), 0.25, 1e-15);
}

// ---- command governor -----------------------------------------------------------------------------------------

class Governor : public ::testing::Test {
 protected:
  mpic::RobotModel model = ur5WithTool();
  mpic::ControllerParameters params = [] {
    mpic::ControllerParameters p;
    p.mpic.constraints.position_upper = V3(mpic::kInf, mpic::kInf, 0.3);
    p.safety.reach_margin = -1.0;
    return p;
  }();
  mpic::LimitComposer limits{params, model};
  std::unique_ptr<mpic::CartesianStage> law = mpic::makeCartesianStage(params, limits.constraints());
  mpic::CommandGovernor governor{params.safety, params.period, limits, *law};
};

TEST_F(Governor, APullStopsWhereTheExcessWouldGrowAndTheLeadIsCapped) {
  EXPECT_DOUBLE_EQ(governor.reachableFraction(V3(0, 0, 0.1), V3(0, 0, 0.2)), 1.0);
  EXPECT_NEAR(governor.reachableFraction(V3(0, 0, 0.1), V3(0, 0, 0.5)), 0.5, 1e-9);
  // From outside (0.4): a pull may not go further out, but it may come in.
  EXPECT_NEAR(governor.reachableFraction(V3(0, 0, 0.4), V3(0, 0, 0.6)), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(governor.reachableFraction(V3(0, 0, 0.4), V3(0, 0, 0.2)), 1.0);
  mpic::CartesianCommand c{V3(0.05, 0.0, 0.2), V3::Zero(), V3::Zero()};
  governor.pullLead(c, V3(0.0, 0.0, 0.2));
  EXPECT_NEAR((c.p - V3(0.0, 0.0, 0.2)).norm(), params.safety.max_tracking_error, 1e-12);
  mpic::CartesianCommand inside{V3(0.005, 0.0, 0.2), V3::Zero(), V3::Zero()};
  governor.pullLead(inside, V3(0.0, 0.0, 0.2));
  EXPECT_EQ(inside.p, V3(0.005, 0.0, 0.2));  // within the lead allowed: untouched
}

TEST_F(Governor, TheActiveHoldGivesWayToATrustedForceSmoothlyAndNotPastABound) {
  const V3 f(0.0, 0.0, 100.0);  // up, toward the bound at z = 0.3
  double last_rate = 0.0;
  mpic::CartesianCommand c{};
  for (int k = 0; k < 2000; ++k) {
    c = mpic::CartesianCommand{V3(0.0, 0.0, 0.2995), V3::Zero(), V3::Zero()};
    governor.yieldHold(c, f, true);
    ASSERT_LE(c.p.z(), 0.3 + 1e-9);
    ASSERT_LE(std::abs(c.v.z() - last_rate), params.mpic.constraints.acceleration_limit * params.period + 1e-12);
    last_rate = c.v.z();
  }
  EXPECT_GT(c.p.z(), 0.2999);  // it went as far as the bound
  // Untrusted: it returns toward no offset.
  governor.releaseHold();
  c = mpic::CartesianCommand{V3(0.0, 0.0, 0.2), V3::Zero(), V3::Zero()};
  governor.yieldHold(c, f, false);
  EXPECT_EQ(c.p, V3(0.0, 0.0, 0.2));
}

// ---- fault supervisor -----------------------------------------------------------------------------------------

TEST(FaultSupervisorStage, LatchesAfterTheFaultTimeJointsFirstAndHoldsPassivelyOnGravity) {
  mpic::RobotModel model = ur5WithTool();
  mpic::SafetyParameters safety;
  mpic::WrenchParameters wrench;
  mpic::InputGuard guard(model, safety, wrench, 0.002);
  const mpic::VectorJ q = vec(workPose()), rest = mpic::VectorJ::Zero(6);
  guard.reset(0.0, q, rest, Eigen::Matrix3d::Identity());
  mpic::FaultSupervisor sup(safety, true, 0.002);
  ASSERT_EQ(sup.faultCycles(), 10);  // 20 ms at 2 ms
  const mpic::VectorJ tau = model.gravity(q);
  Vector6d bad_w = Vector6d::Constant(kNaN);
  for (int k = 0; k < 10; ++k) {
    EXPECT_FALSE(sup.latch(guard, Eigen::Matrix3d::Identity()));
    guard.checkJoints(mpic::VectorJ::Constant(6, kNaN), rest, false, tau);
    guard.checkWrench(bad_w);
  }
  EXPECT_TRUE(sup.latch(guard, Eigen::Matrix3d::Identity()));
  EXPECT_EQ(sup.reason(), mpic::FaultReason::JointPosition);    // q before the wrench
  EXPECT_FALSE(sup.latch(guard, Eigen::Matrix3d::Identity()));  // once
  EXPECT_FALSE(sup.mayHoldActively(guard));                     // the joint readings are not trusted
  // The passive hold of an arm at rest with q the fault: gravity alone (no spring, no feed-forward: wrench bad).
  mpic::ControllerOutput out;
  out.joint.q = q + mpic::VectorJ::Constant(6, 0.05);
  const mpic::Matrix6J J = model.jacobian(q);
  const mpic::WrenchPath path(wrench, 0.002);
  sup.passiveHold(model, guard, path, J, -model.effortLimit(), model.effortLimit(), out);
  EXPECT_LT((out.tau - model.gravity(guard.q())).norm(), 1e-9);
  sup.reset();
  EXPECT_FALSE(sup.faulted());
}

TEST(FaultSupervisorStage, AnActiveHoldThatSaturatesForTheFaultTimeTurnsPassiveForGood) {
  mpic::RobotModel model = ur5WithTool();
  mpic::SafetyParameters safety;
  mpic::InputGuard guard(model, safety, mpic::WrenchParameters{}, 0.002);
  const mpic::VectorJ q = vec(workPose()), rest = mpic::VectorJ::Zero(6);
  guard.reset(0.0, q, rest, Eigen::Matrix3d::Identity());
  for (int k = 0; k < 10; ++k) guard.checkJoints(q, rest, false, model.gravity(q));
  mpic::FaultSupervisor sup(safety, true, 0.002);
  for (int k = 0; k < 10; ++k) guard.checkWrench(Vector6d::Constant(kNaN));
  ASSERT_TRUE(sup.latch(guard, Eigen::Matrix3d::Identity()));
  EXPECT_EQ(sup.reason(), mpic::FaultReason::Wrench);
  EXPECT_TRUE(sup.mayHoldActively(guard));
  EXPECT_EQ(sup.holdFeedforward(guard), 0.0);  // a wrench fault: none of it
  for (int k = 0; k < 9; ++k) sup.noteSaturation(true);
  sup.noteSaturation(false);  // a break resets the count
  for (int k = 0; k < 9; ++k) sup.noteSaturation(true);
  EXPECT_TRUE(sup.mayHoldActively(guard));
  sup.noteSaturation(true);
  EXPECT_FALSE(sup.mayHoldActively(guard));
}

// ---- joint tracker interface ----------------------------------------------------------------------------------

TEST(JointTrackerInterface, OnlyATrackerWithAnObserverRestartsIt) {
  mpic::RobotModel model = ur5WithTool();
  const mpic::VectorJ q = vec(workPose()), rest = mpic::VectorJ::Zero(6), limit = model.effortLimit();
  const mpic::VectorJ tau = model.gravity(q) + mpic::VectorJ::Constant(6, 3.0);
  for (auto type : {mpic::JointTrackerType::Adrc, mpic::JointTrackerType::ComputedTorque}) {
    auto a = mpic::makeJointTracker(type, model, {}, {}, 0.002, limit);
    auto b = mpic::makeJointTracker(type, model, {}, {}, 0.002, limit);
    a->reset(q, rest);
    b->reset(q, rest);
    b->restartObserver(q, rest, tau);
    mpic::JointTrackerInput in;
    in.q = q;
    in.q_c = q;
    mpic::JointTrackerOutput oa, ob;
    a->update(in, oa);
    b->update(in, ob);
    if (type == mpic::JointTrackerType::Adrc)
      EXPECT_LT((ob.tau - tau).norm(), 1e-6);  // restarted bumplessly at the applied torque
    else
      EXPECT_EQ(oa.tau, ob.tau);  // nothing to restart
  }
}

// ---- status ---------------------------------------------------------------------------------------------------

TEST(CycleStatus, FaultThenInputThenSolverThenJointsThenSaturation) {
  using mpic::ControllerStatus;
  using mpic::Status;
  EXPECT_EQ(mpic::cycleStatus(true, 1, Status::Infeasible, true, 1, true), ControllerStatus::Fault);
  EXPECT_EQ(mpic::cycleStatus(false, 1, Status::Infeasible, true, 1, true), ControllerStatus::InvalidInput);
  for (Status s : {Status::Infeasible, Status::MaxIterations, Status::OverBudget})
    EXPECT_EQ(mpic::cycleStatus(false, 0, s, true, 1, true), ControllerStatus::Fallback);
  EXPECT_EQ(mpic::cycleStatus(false, 0, Status::SolvedSoft, true, 1, true), ControllerStatus::Recovering);
  EXPECT_EQ(mpic::cycleStatus(false, 0, Status::Solved, true, 1, true), ControllerStatus::JointLimited);
  EXPECT_EQ(mpic::cycleStatus(false, 0, Status::Solved, false, 1, true), ControllerStatus::NearSingularity);
  EXPECT_EQ(mpic::cycleStatus(false, 0, Status::Solved, false, 0, true), ControllerStatus::TorqueSaturated);
  EXPECT_EQ(mpic::cycleStatus(false, 0, Status::Solved, false, 0, false), ControllerStatus::Ok);
}

// ---- torque rate limit ----------------------------------------------------------------------------------------

namespace {

/// The controller on a rigid-body plant of the same arm (1 kHz), from a start whose applied torque is 10 N m off
/// on the shoulder, with a 30 N push from 0.5 s: the largest |Δτ| between cycles and the TCP's final distance from
/// where it was held; `told`: the largest difference between the torque sent and the one the tracker's observer was
/// told it applied.
std::pair<double, double> rateRun(double rate_limit, bool* rate_bound, double* told) {
  mpic::RobotModel model = ur5WithTool(), plant = ur5WithTool();
  mpic::ControllerParameters params;
  params.torque_rate_limit = rate_limit;
  mpic::Controller c(model, params);
  mpic::VectorJ q = workPose(), qd = mpic::VectorJ::Zero(6);
  V3 p0;
  Eigen::Matrix3d R0;
  plant.forwardKinematics(q, p0, R0);
  mpic::VectorJ applied = plant.gravity(q);
  applied[1] += 10.0;
  c.reset(0.0, q, qd, applied);
  auto ref = c.makeReference();
  auto out = c.makeOutput();
  mpic::VectorJ last = applied;
  double worst = 0.0;
  *rate_bound = false;
  *told = 0.0;
  for (int k = 1; k <= 1500; ++k) {
    const double t = k * c.period();
    const V3 push(t > 0.5 ? 30.0 : 0.0, 0.0, 0.0);
    V3 p;
    Eigen::Matrix3d R;
    plant.forwardKinematics(q, p, R);
    Vector6d w;
    w << R.transpose() * push, V3(0, 0, 0.15).cross(R.transpose() * push);  // what the wrist sensor reads
    c.update(t, q, qd, w, ref, out);
    worst = std::max(worst, (out.tau - last).cwiseAbs().maxCoeff());
    *told = std::max(*told, (out.tau - out.tracker.tau).cwiseAbs().maxCoeff());
    *rate_bound = *rate_bound || ((out.tau - last).cwiseAbs().array() >= rate_limit * c.period() - 1e-12).any();
    last = out.tau;
    for (int s = 0; s < 2; ++s) {
      Vector6d f;
      f << push, V3::Zero();
      qd += 0.001 * plant.forwardDynamics(q, qd, out.tau + plant.jacobian(q).transpose() * f);
      q += 0.001 * qd;
    }
  }
  V3 p;
  Eigen::Matrix3d R;
  plant.forwardKinematics(q, p, R);
  return {worst, (p - p0).norm()};
}

}  // namespace

TEST(TorqueRateLimit, HoldsInEveryCycleAndTheObserverDoesNotWindUp) {
  bool bound = false, free_bound = false;
  double told = 1.0, free_told = 1.0;
  const auto [limited, limited_offset] = rateRun(1000.0, &bound, &told);  // libfranka's 1000 N m/s: 2 N m per 2 ms
  const auto [free, free_offset] = rateRun(mpic::kInf, &free_bound, &free_told);
  EXPECT_EQ(told, 0.0);  // the observer saw the limited torque, every cycle
  EXPECT_EQ(free_told, 0.0);
  EXPECT_LE(limited, 2.0 + 1e-9);
  EXPECT_TRUE(bound);    // the limit bound (the 10 N m start, the push)
  EXPECT_GT(free, 2.0);  // without it the same run steps by more
  // The tracker was told the limited torque: the arm ends where the unlimited controller puts it, within 0.5 mm
  // (under the 30 N push the MPIC's compliance sets the offset, f / K).
  EXPECT_LT(std::abs(limited_offset - free_offset), 5e-4) << limited_offset << " " << free_offset;
}
