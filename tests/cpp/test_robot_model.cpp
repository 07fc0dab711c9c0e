#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <fstream>
#include <mpic/errors.hpp>
#include <mpic/robot_model.hpp>
#include <random>

namespace {

mpic::Vector6d randomQ(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  mpic::Vector6d q;
  for (int i = 0; i < 6; ++i) q[i] = u(rng);
  return q;
}

TEST(RobotModel, JacobianMatchesFiniteDifferencesOfKinematics) {
  mpic::RobotModel robot(MPIC_UR5_URDF, "tool0");
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const mpic::Vector6d q = randomQ(rng);
    const mpic::Matrix6d J = robot.jacobian(q);
    Eigen::Vector3d p0, p1;
    Eigen::Matrix3d R0, R1;
    robot.forwardKinematics(q, p0, R0);
    const double h = 1e-7;
    for (int j = 0; j < 6; ++j) {
      mpic::Vector6d qh = q;
      qh[j] += h;
      robot.forwardKinematics(qh, p1, R1);
      const Eigen::Vector3d dp = (p1 - p0) / h;
      const Eigen::Matrix3d dR = (R1 - R0) / h * R0.transpose();  // skew(ω)
      const Eigen::Vector3d w(dR(2, 1), dR(0, 2), dR(1, 0));
      EXPECT_LT((dp - J.block<3, 1>(0, j)).norm(), 1e-6);
      EXPECT_LT((w - J.block<3, 1>(3, j)).norm(), 1e-6);
    }
  }
}

TEST(RobotModel, DynamicsAreConsistent) {
  mpic::RobotModel robot(MPIC_UR5_URDF, "tool0");
  std::mt19937 rng(2);
  const mpic::Vector6d q = randomQ(rng), v = randomQ(rng), tau = 10.0 * randomQ(rng);
  const mpic::Matrix6d M = robot.massMatrix(q);
  EXPECT_LT((M - M.transpose()).norm(), 1e-12);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<mpic::Matrix6d>(M).eigenvalues().minCoeff(), 0.0);
  const mpic::Vector6d nle = robot.nonlinearEffects(q, v);
  const mpic::Vector6d qdd = robot.forwardDynamics(q, v, tau);
  EXPECT_LT((M * qdd + nle - tau).norm(), 1e-9);
  EXPECT_LT((robot.nonlinearEffects(q, mpic::Vector6d::Zero()) - robot.gravity(q)).norm(), 1e-12);
}

TEST(RobotModel, PayloadAddsGravityLoad) {
  mpic::RobotModel robot(MPIC_UR5_URDF, "tool0");
  mpic::RobotModel heavy(robot);
  heavy.addToolPayload(1.0, Eigen::Vector3d(0, 0, 0.1));
  mpic::Vector6d q;
  q << 0.0, -1.0, 1.0, 0.0, 0.0, 0.0;
  EXPECT_GT((heavy.gravity(q) - robot.gravity(q)).norm(), 1.0);
}

TEST(RobotModel, RotorInertiaAddsToTheDiagonalAndTheDynamicsStayConsistent) {
  mpic::RobotModel robot(MPIC_UR5_URDF, "tool0");
  mpic::RobotModel geared(robot);
  const mpic::Vector6d rotor = (mpic::Vector6d() << 0.2, 0.2, 0.1, 0.05, 0.05, 0.05).finished();
  geared.setRotorInertia(rotor);
  EXPECT_EQ(geared.rotorInertia(), Eigen::VectorXd(rotor));
  std::mt19937 rng(3);
  const mpic::Vector6d q = randomQ(rng), v = randomQ(rng), tau = 10.0 * randomQ(rng);
  const mpic::Matrix6d M = geared.massMatrix(q);
  EXPECT_LT((M - robot.massMatrix(q) - mpic::Matrix6d(rotor.asDiagonal())).norm(), 1e-12);
  // The forward dynamics carry it too (M q̈ + h = τ with the geared M); gravity and C q̇ do not change.
  EXPECT_LT((M * geared.forwardDynamics(q, v, tau) + geared.nonlinearEffects(q, v) - tau).norm(), 1e-9);
  EXPECT_LT((geared.nonlinearEffects(q, v) - robot.nonlinearEffects(q, v)).norm(), 1e-12);
  EXPECT_THROW(geared.setRotorInertia(Eigen::VectorXd::Constant(5, 0.1)), mpic::MpicError);
  EXPECT_THROW(geared.setRotorInertia(Eigen::VectorXd::Constant(6, -0.1)), mpic::MpicError);
}

TEST(RobotModel, MissingFrameIsAClearError) {
  try {
    mpic::RobotModel robot(MPIC_UR5_URDF, "no_such_frame");
    FAIL();
  } catch (const mpic::MpicError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("tool_frame = 'no_such_frame'"), std::string::npos) << what;
    EXPECT_NE(what.find("tool0"), std::string::npos) << what;  // lists the valid choices
  }
}

TEST(RobotModel, MissingFileIsAClearError) {
  EXPECT_THROW(mpic::RobotModel("/nonexistent.urdf", "tool0"), mpic::MpicError);
}

TEST(RobotModel, WrongDofCountIsAClearError) {
  const std::string path = ::testing::TempDir() + "/two_link.urdf";
  std::ofstream(path) << R"(<robot name="two"><link name="a"><inertial><mass value="1"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
    <link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
    <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>)";
  try {
    mpic::RobotModel robot(path, "b");
    FAIL();
  } catch (const mpic::MpicError& e) {
    EXPECT_NE(std::string(e.what()).find("has 1 joints that move tool_frame 'b'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("6 are needed to hold a pose"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

}  // namespace
