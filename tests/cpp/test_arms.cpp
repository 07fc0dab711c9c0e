// Arms other than the UR5: reduced models (grippers locked), continuous joints, 7 joints and the null-space posture.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <mpic/controller.hpp>
#include <mpic/errors.hpp>
#include <mpic/joint_map.hpp>
#include <mpic/robot_model.hpp>
#include <string>

#include "chain_urdf.hpp"

namespace {

const std::string kRobots = MPIC_ROBOTS_DIR;
const std::string kPanda = kRobots + "/panda_description/urdf/panda.urdf";
const std::string kZ1 = kRobots + "/z1_description/urdf/z1.urdf";
const std::string kKinova = kRobots + "/kinova_description/robots/kinova.urdf";

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const mpic::MpicError& e) {
    return e.what();
  }
  return "";
}

mpic::VectorJ pandaPose() {
  mpic::VectorJ q(7);
  q << 0.0, 0.3, 0.0, -2.2, 0.0, 2.5, 0.785;
  return q;
}

TEST(Arms, GrippersAreLockedIntoAReducedModel) {
  mpic::RobotModel panda(kPanda, "panda_hand_tcp");
  EXPECT_EQ(panda.dof(), 7);
  EXPECT_EQ(panda.lockedJoints(), (std::vector<std::string>{"panda_finger_joint1", "panda_finger_joint2"}));
  EXPECT_EQ(panda.lockedPositions(), Eigen::Vector2d::Zero());
  EXPECT_EQ(panda.jointNames().back(), "panda_joint7");
  mpic::RobotModel z1(kZ1, "gripperStator");
  EXPECT_EQ(z1.dof(), 6);
  EXPECT_EQ(z1.lockedJoints(), std::vector<std::string>{"jointGripper"});
  // A tool frame on the jaw: its joint is on the chain but named as a gripper's, and locked too.
  EXPECT_EQ(mpic::RobotModel(kZ1, "gripperMover").dof(), 6);
  // Locked by name: a panda used as a 6-joint arm.
  mpic::RobotModel six(kPanda, "panda_hand_tcp", {"panda_joint7"});
  EXPECT_EQ(six.dof(), 6);
  EXPECT_NE(errorOf([] {
              mpic::RobotModel(kPanda, "panda_hand_tcp", {"elbow"});
            }).find("locked_joints = 'elbow': must be a joint of the URDF"),
            std::string::npos);
}

TEST(Arms, FewerThanSixJointsIsAClearError) {
  const std::string e = errorOf([] { mpic::RobotModel(kZ1, "link04"); });
  EXPECT_NE(e.find("has 4 joints that move tool_frame 'link04'"), std::string::npos) << e;
  EXPECT_NE(e.find("6 are needed to hold a pose"), std::string::npos) << e;
  const std::string e2 = errorOf([] { mpic::RobotModel(kPanda, "panda_hand_tcp", {"panda_joint1", "panda_joint2"}); });
  EXPECT_NE(e2.find("has 5 joints"), std::string::npos) << e2;
}

TEST(Arms, ContinuousJointsTakeOneAngleEach) {
  mpic::RobotModel kinova(kKinova, "j2s6s200_end_effector");
  EXPECT_EQ(kinova.dof(), 6);
  const std::vector<bool> cont = kinova.continuousJoints();
  EXPECT_EQ(std::count(cont.begin(), cont.end(), true), 3);
  mpic::VectorJ q(6);
  q << 0.2, 2.9, 1.3, -2.07, 1.4, 0.5;
  Eigen::Vector3d p, p2;
  Eigen::Matrix3d R, R2;
  kinova.forwardKinematics(q, p, R);
  for (int i = 0; i < 6; ++i) {
    if (!cont[static_cast<std::size_t>(i)]) continue;
    EXPECT_EQ(kinova.positionLower()[i], -INFINITY);
    EXPECT_EQ(kinova.positionUpper()[i], INFINITY);
    mpic::VectorJ turned = q;
    turned[i] += 2.0 * M_PI;  // a whole turn of a continuous joint is the same pose
    kinova.forwardKinematics(turned, p2, R2);
    EXPECT_LT((p2 - p).norm(), 1e-12);
    EXPECT_LT((R2 - R).norm(), 1e-12);
  }
  // The Jacobian is the derivative of FK in these angles (central differences).
  const mpic::Matrix6J J = kinova.jacobian(q);
  for (int i = 0; i < 6; ++i) {
    mpic::VectorJ a = q, b = q;
    a[i] += 1e-6;
    b[i] -= 1e-6;
    kinova.forwardKinematics(a, p, R);
    kinova.forwardKinematics(b, p2, R2);
    EXPECT_LT(((p - p2) / 2e-6 - J.col(i).head<3>()).norm(), 1e-6) << "joint " << i;
  }
}

TEST(Arms, NullSpaceMotionDoesNotMoveTheTcp) {
  mpic::RobotModel panda(kPanda, "panda_hand_tcp");
  mpic::JointMap map(panda, mpic::JointMapParameters{}, 0.002);
  const mpic::VectorJ q = pandaPose();
  map.reset(q);
  const mpic::Matrix6J J = panda.jacobian(q);
  mpic::VectorJ x0(7), x(7);
  x0 << 0.3, -0.2, 0.5, 0.1, -0.4, 0.2, 0.3;
  double w = 0.0;
  map.solve(J, mpic::Vector6d::Zero(), x0, x, w);
  EXPECT_GT(w, 1e-3);
  EXPECT_GT(x.norm(), 0.05);         // the posture moves the joints ...
  EXPECT_LT((J * x).norm(), 1e-12);  // ... and not the tool
  // With a task: J x = b exactly, whatever x0.
  const mpic::Vector6d b = (mpic::Vector6d() << 0.05, -0.02, 0.01, 0.1, 0.0, -0.1).finished();
  map.solve(J, b, x0, x, w);
  EXPECT_LT((J * x - b).norm(), 1e-12);
  // x = x_task + N x0 with N the W-orthogonal projector onto J's null space (dynamically consistent for W ∝ M):
  // the posture's part is orthogonal, in W, to the task's solution, and moves the tool not at all.
  mpic::VectorJ x_task(7);
  map.solve(J, b, x_task, w);
  const mpic::MatrixJ& W = map.metric();
  EXPECT_LT(std::abs((x - x_task).dot(W * x_task)), 1e-12);
  EXPECT_LT((J * (x - x_task)).norm(), 1e-12);
}

TEST(Arms, PostureConvergesInTheNullSpaceWithTheTcpHeld) {
  mpic::RobotModel panda(kPanda, "panda_hand_tcp");
  const mpic::VectorJ q0 = pandaPose();
  // A rest posture the null space can reach: q0 moved 0.4 rad along it.
  mpic::JointMapParameters params;
  {
    mpic::JointMap probe(panda, params, 0.002);
    probe.reset(q0);
    mpic::VectorJ x0 = mpic::VectorJ::Zero(7), n(7);
    x0[2] = 1.0;
    double w = 0.0;
    probe.solve(panda.jacobian(q0), mpic::Vector6d::Zero(), x0, n, w);
    params.posture.rest = q0 + 0.4 * n / n.norm();
  }
  params.orientation.compliant = false;
  mpic::JointMap map(panda, params, 0.002);
  map.reset(q0);
  Eigen::Vector3d p0, p;
  Eigen::Matrix3d R0, R;
  panda.forwardKinematics(q0, p0, R0);
  const double start = (q0 - params.posture.rest).norm();
  double worst = 0.0, err = start;
  for (int k = 0; k < 2500; ++k) {
    const auto& cmd = map.update(p0, Eigen::Vector3d::Zero(), R0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    panda.forwardKinematics(cmd.q, p, R);
    worst = std::max(worst, (p - p0).norm());
    err = cmd.info.posture_error;
  }
  EXPECT_LT(err, 0.05 * start) << "posture error " << start << " -> " << err;
  EXPECT_LT(worst, 5e-5);  // the TCP held to 0.05 mm while the elbow moved 0.4 rad
}

TEST(Arms, PostureAvoidsJointLimitsInTheNullSpace) {
  mpic::RobotModel panda(kPanda, "panda_hand_tcp");
  mpic::JointMapParameters params;
  params.posture.stiffness = Eigen::VectorXd::Zero(1);  // the limits' push alone
  mpic::JointMap map(panda, params, 0.002);
  map.setLimits(panda.positionLower(), panda.positionUpper(), panda.velocityLimit());
  mpic::VectorJ q = pandaPose();
  q[2] = panda.positionUpper()[2] - 0.05;  // the upper-arm roll 0.05 rad from its limit, inside the 0.15 rad margin
  map.reset(q);
  const mpic::VectorJ v = map.postureVelocity(q);
  EXPECT_NEAR(v[2], -2.0 * 0.10, 1e-12);  // limit_gain (2 /s) times the depth into the margin, away from it
  // Held at the pose, the joint leaves the margin through the null space (the elbow swivels) while the TCP stays.
  Eigen::Vector3d p0, p;
  Eigen::Matrix3d R0, R;
  panda.forwardKinematics(q, p0, R0);
  double worst = 0.0;
  mpic::VectorJ q_end;
  for (int k = 0; k < 2500; ++k) {
    q_end = map.update(p0, Eigen::Vector3d::Zero(), R0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).q;
    panda.forwardKinematics(q_end, p, R);
    worst = std::max(worst, (p - p0).norm());
  }
  EXPECT_GT(panda.positionUpper()[2] - q_end[2], 0.14) << q_end.transpose();
  EXPECT_LT(worst, 5e-5);
}

TEST(Arms, ControllerDrivesSevenJoints) {
  mpic::RobotModel panda(kPanda, "panda_hand_tcp");
  panda.setToolOffset(Eigen::Vector3d(0, 0, 0.1));
  mpic::ControllerParameters p;
  p.adrc.omega0 = Eigen::VectorXd::Constant(7, 90.0);
  mpic::Controller c(panda, p);
  EXPECT_EQ(c.torqueLimit().size(), 7);
  const mpic::VectorJ q = pandaPose(), qd = mpic::VectorJ::Zero(7);
  c.reset(0.0, q, qd);
  auto ref = c.makeReference();
  auto out = c.makeOutput();
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  panda.forwardKinematics(q, p0, R0);
  ref.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R0;
  EXPECT_EQ(c.update(0.002, q, qd, mpic::Vector6d::Zero(), ref, out), mpic::ControllerStatus::Ok);
  EXPECT_EQ(out.tau.size(), 7);
  EXPECT_LT((out.tau - panda.gravity(q)).norm(), 1e-6);  // at rest on the reference: gravity only
  // A reading of the wrong length is rejected like a NaN, never indexed.
  EXPECT_EQ(c.update(0.004, mpic::Vector6d::Zero(), qd, mpic::Vector6d::Zero(), ref, out),
            mpic::ControllerStatus::InvalidInput);
  EXPECT_TRUE(out.rejected_inputs & mpic::kInputPosition);
  EXPECT_TRUE(out.tau.allFinite());
  EXPECT_NE(errorOf([&] { c.reset(0.0, mpic::Vector6d::Zero(), mpic::Vector6d::Zero()); }).find("q = 6 values"),
            std::string::npos);
  // Per-joint parameters: one value or seven.
  p.adrc.omega0 = Eigen::VectorXd::Constant(6, 90.0);
  EXPECT_NE(errorOf([&] { c.configure(panda, p); }).find("adrc.omega0 = 6 values: must have 1 (every joint) or 7"),
            std::string::npos);
}

TEST(Arms, EightJointsAreTheMostAndNineAClearError) {
  const std::string path8 = mpic_test::chainUrdf(::testing::TempDir() + "/chain8.urdf", 8);
  mpic::RobotModel chain(path8, "tool");
  ASSERT_EQ(chain.dof(), 8);
  mpic::VectorJ q(8);
  q << 0.1, 0.6, -0.2, 0.9, 0.3, 0.7, -0.4, 0.5;
  mpic::Controller c(chain, mpic::ControllerParameters{});
  c.reset(0.0, q, mpic::VectorJ::Zero(8));
  auto ref = c.makeReference();
  auto out = c.makeOutput();
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  chain.forwardKinematics(q, p0, R0);
  ref.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R0;
  mpic::Vector6d w = mpic::Vector6d::Zero();
  w[0] = 5.0;
  for (int k = 1; k <= 200; ++k) c.update(0.002 * k, q, mpic::VectorJ::Zero(8), w, ref, out);
  EXPECT_EQ(out.tau.size(), 8);
  EXPECT_TRUE(out.tau.allFinite());
  const std::string path9 = mpic_test::chainUrdf(::testing::TempDir() + "/chain9.urdf", 9);
  const std::string e = errorOf([&] { mpic::RobotModel(path9, "tool"); });
  EXPECT_NE(e.find("has 9 joints that move tool_frame 'tool': at most 8 are supported"), std::string::npos) << e;
}

}  // namespace
