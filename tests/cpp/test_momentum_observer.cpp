// The generalized-momentum observer on its own: its discrete response is the first-order one it is built as, it
// recovers a TCP force from the joints on an arm moving under it, the bias at rest is taken off, the sign is the
// push's, and bad input or a singular pose never gives a non-finite wrench.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <mpic/errors.hpp>
#include <mpic/momentum_observer.hpp>

#include "ur5.hpp"

namespace {

using mpic::Vector6d;
using mpic::VectorJ;
using mpic_test::ur5WithTool;
using mpic_test::workPose;
constexpr double kTs = 0.002;

mpic::MomentumObserverParameters noBias() {
  mpic::MomentumObserverParameters p;
  p.bias_time = 0.0;
  return p;
}

}  // namespace

TEST(MomentumObserver, AtRestTheEstimateIsTheDiscreteFirstOrderResponseToTheExternalTorque) {
  // q̇ = 0 throughout, the arm held by τ = g − τ_ext: then r_k = r_{k−1} + K Ts (τ_ext − r_{k−1}) exactly.
  mpic::RobotModel model = ur5WithTool();
  mpic::MomentumObserver observer(model, noBias(), kTs);
  const VectorJ q = workPose(), rest = VectorJ::Zero(6);
  const VectorJ tau_ext = (VectorJ(6) << 3.0, -2.0, 5.0, 0.5, -0.3, 0.1).finished();
  observer.reset(q, rest);
  const double K = 150.0;
  for (int k = 1; k <= 40; ++k) {
    observer.update(q, rest, model.gravity(q) - tau_ext);
    const double share = 1.0 - std::pow(1.0 - K * kTs, k);
    ASSERT_LT((observer.externalTorque() - share * tau_ext).norm(), 1e-12 * tau_ext.norm()) << k;
  }
  // 90 % within 2.3 / K (15 ms at K = 150, under 20 ms).
  EXPECT_GT(observer.externalTorque().dot(tau_ext) / tau_ext.squaredNorm(), 0.9);
}

TEST(MomentumObserver, RecoversATcpForceOnAnArmThatMovesUnderIt) {
  // The plant is the same rigid-body model integrated finely (0.1 ms), held near the pose by a soft PD plus
  // gravity (the torque held over each 2 ms period, as a controller's), a force f at the TCP pushing it: the observer,
  // every 2 ms from the torque applied and (q, q̇), gives τ_ext = Jᵀ f and the wrench f, with the sign of the push.
  mpic::RobotModel model = ur5WithTool(), plant = ur5WithTool();
  mpic::MomentumObserver observer(model, noBias(), kTs);
  const Eigen::Vector3d f(12.0, -7.0, 20.0);
  VectorJ q = workPose(), qd = VectorJ::Zero(6);
  const VectorJ q0 = q;
  const mpic::MatrixJ M0 = plant.massMatrix(q0);
  observer.reset(q, qd);
  double moved = 0.0;
  for (int k = 0; k < 250; ++k) {  // 0.5 s
    // A PD through the inertia (ωn = 20 rad/s) toward a swing of the first three joints (0.4 rad at 1 Hz: up to
    // 2.5 rad/s, where C(q, q̇)ᵀ q̇ is several N m), held over the next period.
    const double t = k * kTs;
    VectorJ target = q0, target_v = VectorJ::Zero(6);
    target.head<3>().array() += 0.4 * std::sin(2.0 * M_PI * t);
    target_v.head<3>().setConstant(0.4 * 2.0 * M_PI * std::cos(2.0 * M_PI * t));
    const VectorJ tau = plant.gravity(q) + M0 * (400.0 * (target - q) + 40.0 * (target_v - qd));
    for (int s = 0; s < 20; ++s) {
      Vector6d w;
      w << f, Eigen::Vector3d::Zero();
      const VectorJ tau_ext = plant.jacobian(q).transpose() * w;
      qd += 1e-4 * plant.forwardDynamics(q, qd, tau + tau_ext);
      q += 1e-4 * qd;
    }
    observer.update(q, qd, tau);
    moved = std::max(moved, qd.cwiseAbs().maxCoeff());
  }
  ASSERT_GT(moved, 2.0);  // the arm swung under the push: C(q, q̇)ᵀ q̇ matters
  Vector6d w_true;
  w_true << f, Eigen::Vector3d::Zero();
  const VectorJ tau_true = model.jacobian(q).transpose() * w_true;
  EXPECT_LT((observer.externalTorque() - tau_true).norm(), 0.02 * tau_true.norm())
      << observer.externalTorque().transpose() << " against " << tau_true.transpose();
  bool singular = true;
  const Vector6d w = observer.wrench(model.jacobian(q), &singular);
  EXPECT_FALSE(singular);
  EXPECT_LT((w.head<3>() - f).norm(), 0.02 * f.norm()) << w.transpose();
  EXPECT_LT(w.tail<3>().norm(), 0.02 * f.norm() * 0.5);  // none applied: within 2 % of f's moment at 0.5 m
  EXPECT_GT(w[0], 0.0);                                  // a push along +x reads +x
}

TEST(MomentumObserver, TheBiasAtRestIsTakenOffAndAMotionRestartsIt) {
  mpic::RobotModel model = ur5WithTool();
  mpic::MomentumObserverParameters p;
  p.bias_time = 0.1;
  mpic::MomentumObserver observer(model, p, kTs);
  const VectorJ q = workPose(), rest = VectorJ::Zero(6);
  const VectorJ model_error = (VectorJ(6) << 0.0, 1.5, -0.8, 0.2, 0.0, 0.0).finished();  // gravity known wrongly
  observer.reset(q, rest);
  ASSERT_TRUE(observer.biasing());
  VectorJ moving = VectorJ::Constant(6, 0.1);
  observer.update(q, moving, model.gravity(q) + model_error);  // the arm moves: the window starts again
  int cycles = 1;
  while (observer.biasing() && cycles < 1000) {
    observer.update(q, rest, model.gravity(q) + model_error);
    ++cycles;
  }
  ASSERT_FALSE(observer.biasing());
  EXPECT_GE(cycles, 50 + 17);  // the settle (5 / K) and the window (bias_time), after the motion
  EXPECT_LT(observer.externalTorque().norm(), 3e-3 * model_error.norm());
  EXPECT_LT((observer.bias() + model_error).norm(), 3e-3 * model_error.norm());  // r → −(τ − g) at rest
  // A push after the bias reads as itself.
  const VectorJ push = (VectorJ(6) << 1.0, 0.0, 0.0, 0.0, 0.0, 0.0).finished();
  for (int k = 0; k < 100; ++k) observer.update(q, rest, model.gravity(q) + model_error - push);
  EXPECT_LT((observer.externalTorque() - push).norm(), 1e-2);
}

TEST(MomentumObserver, NoRestWithinTheDeadlineMeansNoBiasNeverALateOne) {
  mpic::RobotModel model = ur5WithTool();
  mpic::MomentumObserverParameters p;  // the defaults: settle 34 ms + a 0.2 s window within 0.5 s
  mpic::MomentumObserver observer(model, p, kTs);
  const VectorJ q = workPose(), rest = VectorJ::Zero(6), moving = VectorJ::Constant(6, 0.1);
  const VectorJ push = (VectorJ(6) << 2.0, 0.0, 0.0, 0.0, 0.0, 0.0).finished();
  observer.reset(q, rest);
  int cycles = 0;
  while (observer.biasing() && cycles < 1000) {
    observer.update(q, moving, model.gravity(q));
    ++cycles;
  }
  EXPECT_EQ(cycles, 250);  // 0.5 s: given up
  // At rest under a push afterwards the push is read as itself, not taken as a bias.
  for (int k = 0; k < 200; ++k) observer.update(q, rest, model.gravity(q) - push);
  EXPECT_FALSE(observer.biasing());
  EXPECT_EQ(observer.bias(), VectorJ::Zero(6));
  EXPECT_LT((observer.externalTorque() - push).norm(), 1e-2);
  // A deadline the settle and the window do not fit in is refused.
  p.bias_deadline = 0.1;
  EXPECT_THROW(mpic::MomentumObserver(model, p, kTs), mpic::MpicError);
}

TEST(MomentumObserver, BadInputAndSingularPosesGiveFiniteWrenchesAndBadGainsAreRefused) {
  mpic::RobotModel model = ur5WithTool();
  mpic::MomentumObserver observer(model, noBias(), kTs);
  VectorJ q = workPose();
  const VectorJ rest = VectorJ::Zero(6);
  observer.reset(q, rest);
  VectorJ nan = VectorJ::Constant(6, std::numeric_limits<double>::quiet_NaN());
  observer.update(q, rest, nan);
  EXPECT_TRUE(observer.externalTorque().allFinite());
  observer.update(q, rest, model.gravity(q));
  EXPECT_TRUE(observer.externalTorque().allFinite());
  q[4] = 0.0;  // wrist singularity of the UR5 (q5 = 0)
  bool singular = false;
  const Vector6d w = observer.wrench(model.jacobian(q), &singular);
  EXPECT_TRUE(singular);
  EXPECT_TRUE(w.allFinite());
  mpic::MomentumObserverParameters p;
  p.gain = Eigen::VectorXd::Constant(1, 600.0);  // K Ts = 1.2: an unstable Euler step
  try {
    mpic::MomentumObserver bad(model, p, kTs);
    FAIL() << "accepted an unstable gain";
  } catch (const mpic::MpicError& e) {
    EXPECT_NE(std::string(e.what()).find("momentum_observer.gain[0]"), std::string::npos) << e.what();
  }
}
