// Cartesian → joint map (Eq. 9) closed on FK, with damped least squares near singularities.
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/errors.hpp>
#include <mpic/joint_map.hpp>
#include <random>

namespace {

using mpic::Matrix6d;
using mpic::Vector6d;

Vector6d workConfig() {
  return (Vector6d() << 0.3, -1.2, 1.6, -1.9, -1.57, 0.0).finished();
}

TEST(JointMap, JacobianMatchesFiniteDifferencesOfFk) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  model.setToolOffset(Eigen::Vector3d(0.01, -0.02, 0.15));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-3.0, 3.0);
  for (int trial = 0; trial < 20; ++trial) {
    Vector6d q;
    for (int i = 0; i < 6; ++i) q[i] = U(rng);
    const Matrix6d J = model.jacobian(q);
    Eigen::Vector3d p0, p1, p2;
    Eigen::Matrix3d R0, R1, R2;
    model.forwardKinematics(q, p0, R0);
    const double h = 1e-6;
    for (int j = 0; j < 6; ++j) {
      Vector6d qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      model.forwardKinematics(qp, p1, R1);
      model.forwardKinematics(qm, p2, R2);
      const Eigen::Vector3d dp = (p1 - p2) / (2 * h);
      const Eigen::Vector3d dw = mpic::rotationLog(R1 * R2.transpose()) / (2 * h);  // base-frame angular
      EXPECT_LT((dp - J.col(j).head<3>()).norm(), 1e-7) << "trial " << trial << " joint " << j;
      EXPECT_LT((dw - J.col(j).tail<3>()).norm(), 1e-7) << "trial " << trial << " joint " << j;
    }
  }
}

TEST(JointMap, VelocityReproducesTheCommandedTwist) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  mpic::JointMap map(model, mpic::JointMapParameters{}, 0.002);
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0.0, 1.0);
  map.reset(workConfig());
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  model.forwardKinematics(workConfig(), p, R);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d v(0.05 * N(rng), 0.05 * N(rng), 0.05 * N(rng));
    const auto& c =
        map.update(p, v, R, Eigen::Vector3d(0.1 * N(rng), 0.1 * N(rng), 0.1 * N(rng)), Eigen::Vector3d::Zero());
    ASSERT_EQ(c.info.damping, 0.0);
    const Vector6d twist = model.jacobian(c.q) * c.qd;
    EXPECT_LT((twist - c.twist).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((twist.head<3>() - v).cwiseAbs().maxCoeff(), 1e-9);
    p += 0.002 * v;
  }
}

// 60 s of a Lissajous reference with orientation held: FK(q_c) never drifts from p_c.
TEST(JointMap, FkOfJointCommandStaysOnTheCartesianCommandFor60s) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  model.setToolOffset(Eigen::Vector3d(0.0, 0.0, 0.12));
  const double Ts = 0.002;
  mpic::JointMap map(model, mpic::JointMapParameters{}, Ts);
  map.reset(workConfig());
  Eigen::Vector3d c, p;
  Eigen::Matrix3d R0, R;
  model.forwardKinematics(workConfig(), c, R0);
  double worst = 0.0, worst_rot = 0.0;
  for (int k = 1; k * Ts <= 60.0; ++k) {
    const double t = k * Ts;
    const Eigen::Vector3d pc =
        c + Eigen::Vector3d(0.1 * std::sin(0.5 * t), 0.08 * std::sin(0.7 * t), 0.05 * std::sin(0.3 * t));
    const Eigen::Vector3d vc(0.05 * std::cos(0.5 * t), 0.056 * std::cos(0.7 * t), 0.015 * std::cos(0.3 * t));
    const auto& cmd = map.update(pc, vc, R0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    model.forwardKinematics(cmd.q, p, R);
    worst = std::max(worst, (p - pc).norm());
    worst_rot = std::max(worst_rot, mpic::rotationLog(R * R0.transpose()).norm());
    ASSERT_NEAR(cmd.info.position_error, (p - pc).norm(), 1e-12);
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(worst_rot, 1e-6);
  // Without the correction (the paper's open-loop Eq. 9) the same run drifts.
  mpic::JointMapParameters open;
  open.correction_iterations = 0;
  mpic::JointMap open_map(model, open, Ts);
  open_map.reset(workConfig());
  double drift = 0.0;
  for (int k = 1; k * Ts <= 60.0; ++k) {
    const double t = k * Ts;
    const Eigen::Vector3d pc =
        c + Eigen::Vector3d(0.1 * std::sin(0.5 * t), 0.08 * std::sin(0.7 * t), 0.05 * std::sin(0.3 * t));
    const Eigen::Vector3d vc(0.05 * std::cos(0.5 * t), 0.056 * std::cos(0.7 * t), 0.015 * std::cos(0.3 * t));
    drift = std::max(drift,
                     open_map.update(pc, vc, R0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).info.position_error);
  }
  EXPECT_GT(drift, 100 * worst);
}

TEST(JointMap, DampedNearSingularityAndFinite) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  mpic::JointMap map(model, mpic::JointMapParameters{}, 0.002);
  // Wrist singularity of the UR5: q5 = 0 aligns the axes of joints 4 and 6.
  Vector6d q = workConfig();
  q[4] = 1e-7;
  mpic::VectorJ x;
  double w = 0.0;
  const double lambda = map.solve(model.jacobian(q), Vector6d::Constant(0.1), x, w);
  EXPECT_LT(w, 1e-3);
  EXPECT_GT(lambda, 0.04);
  EXPECT_TRUE(x.allFinite());
  EXPECT_LT(x.norm(), 1e3);
  // Away from it, no damping.
  EXPECT_EQ(map.solve(model.jacobian(workConfig()), Vector6d::Constant(0.1), x, w), 0.0);
  EXPECT_GT(w, 1e-3);
}

TEST(JointMap, OrientationImpedanceYieldsToAMomentAndReturns) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  mpic::JointMapParameters p;
  mpic::JointMap map(model, p, 0.002);
  map.reset(workConfig());
  Eigen::Vector3d pos;
  Eigen::Matrix3d R0;
  model.forwardKinematics(workConfig(), pos, R0);
  const Eigen::Vector3d moment(0.0, 0.0, 2.0);
  for (int k = 0; k < 2000; ++k) map.update(pos, Eigen::Vector3d::Zero(), R0, Eigen::Vector3d::Zero(), moment);
  const Eigen::Vector3d e = mpic::rotationLog(map.command().R_c * R0.transpose());
  EXPECT_NEAR(e.z(), 2.0 / p.orientation.K.z(), 1e-4);  // static deflection m / K
  for (int k = 0; k < 3000; ++k)
    map.update(pos, Eigen::Vector3d::Zero(), R0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_LT(mpic::rotationLog(map.command().R_c * R0.transpose()).norm(), 1e-6);
}

TEST(JointMap, InvalidParameters) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  auto expectError = [&](const mpic::JointMapParameters& p, const std::string& field) {
    try {
      mpic::JointMap map(model, p, 0.002);
      FAIL() << "no error for " << field;
    } catch (const mpic::MpicError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  mpic::JointMapParameters p;
  p.damping_max = -1.0;
  expectError(p, "damping_max");
  p = {};
  p.manipulability_threshold = std::nan("");
  expectError(p, "manipulability_threshold");
  p = {};
  p.correction_iterations = -1;
  expectError(p, "correction_iterations");
  p = {};
  p.orientation.K[1] = 0.0;
  expectError(p, "orientation.K[1]");
  p = {};
  p.orientation.M[2] = INFINITY;
  expectError(p, "orientation.M[2]");
  p = {};
  p.orientation.D[0] = -2.0;
  expectError(p, "orientation.D[0]");
}

}  // namespace
