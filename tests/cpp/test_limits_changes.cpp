// Limits that move, the gains and the standards: impedance changes while the command runs, ISO/TS 15066 power and
// force limiting and speed and separation monitoring. (Moving bounds: test_limits.cpp.)
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/controller.hpp>
#include <mpic/errors.hpp>
#include <mpic/mpic.hpp>
#include <random>

namespace {

using V3 = Eigen::Vector3d;

}  // namespace

// After an impedance change (no ramp) the MPIC computes exactly what one configured with the new gains does
// from the same state: the rebuilt Hessian, residual map and factor are those of a fresh build.
// The dual backend takes the ramp's Hessian with a square root of its inverse from the structure (T⁻¹ L̄⁻ᵀ, no
// factor): with a diagonal R (the axes' problems too) and a full one (L_R⁻ᵀ mixes the axes).
TEST(ImpedanceChange, ARebuiltProblemEqualsAFreshOne) {
  for (auto backend : {mpic::QpBackend::Dual, mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog})
    for (const bool full_R : {false, true}) {
      mpic::MpicParameters p;
      p.solver.backend = backend;
      p.constraints.position_upper.x() = 0.01;
      mpic::Mpic a(p);
      a.reset(V3::Zero());
      auto in = a.makeInput();
      auto out = a.makeOutput();
      in.f_ext = V3(20, 5, 0);
      for (int k = 0; k < 300; ++k) a.update(in, out);
      mpic::MpicParameters q = p;
      q.impedance.K = V3(50, 80, 20);
      q.impedance.D = V3(40, 60, 10);
      q.impedance.M = V3(2, 3, 4);
      q.R = V3(1.0, 2.0, 0.5).asDiagonal();
      if (full_R) {
        q.R(0, 1) = q.R(1, 0) = 0.4;
        q.R(1, 2) = q.R(2, 1) = -0.3;
      }
      a.setImpedance(q.impedance, q.R);
      mpic::Mpic b(q);
      b.reset(a.command().p, a.command().v, a.command().a);
      auto ob = b.makeOutput();
      // The first update of b has no previous force sample: feed one first (the reference is held at the reset).
      for (int k = 0; k < 200; ++k) {
        in.f_ext = V3(20.0 + 10.0 * std::sin(0.05 * k), 5, 0);
        a.update(in, out);
        b.update(in, ob);
        if (k == 0) {
          EXPECT_LE((a.hessian() - b.hessian()).cwiseAbs().maxCoeff(), 1e-9 * b.hessian().cwiseAbs().maxCoeff());
          EXPECT_LE((a.residualMatrix() - b.residualMatrix()).cwiseAbs().maxCoeff(), 1e-12);
        }
        ASSERT_EQ(out.status, ob.status) << k;
        ASSERT_LE((out.command.a - ob.command.a).norm(), 1e-7 * (1.0 + ob.command.a.norm())) << k;
      }
    }
}

// A ramp that keeps R replaces only the leading block of the soft problem's Hessian (its slack weights stay):
// solved soft after the ramp, the ramped MPIC equals a fresh one configured with the gains it ramped to.
TEST(ImpedanceChange, ASoftSolveAfterARampEqualsAFreshOne) {
  for (auto backend : {mpic::QpBackend::Dual, mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog}) {
    mpic::MpicParameters p;
    p.solver.backend = backend;
    p.constraints.position_upper.x() = 0.01;
    mpic::Mpic a(p);
    a.reset(V3(0.03, 0, 0));  // 2 cm beyond the bound: back within it only over many cycles
    auto in = a.makeInput();
    auto out = a.makeOutput();
    mpic::MpicParameters q = p;
    q.impedance.K = V3(50, 80, 20);
    q.impedance.D = V3(40, 60, 10);
    a.setImpedance(q.impedance, p.R, 5 * a.period());
    in.f_ext = V3(20, 5, 0);
    for (int k = 0; k < 5; ++k) a.update(in, out);  // the ramp
    mpic::Mpic b(q);
    b.reset(a.command().p, a.command().v, a.command().a);
    auto ob = b.makeOutput();
    int soft = 0;
    for (int k = 0; k < 100; ++k) {
      in.f_ext = V3(20.0 + 10.0 * std::sin(0.05 * k), 5, 0);
      a.update(in, out);
      b.update(in, ob);
      ASSERT_EQ(out.status, ob.status) << static_cast<int>(backend) << " " << k;
      ASSERT_LE((out.command.a - ob.command.a).norm(), 1e-7 * (1.0 + ob.command.a.norm()))
          << static_cast<int>(backend) << " " << k;
      soft += out.status == mpic::Status::SolvedSoft;
    }
    EXPECT_GT(soft, 20) << static_cast<int>(backend);
  }
}

// K from 500 to 50 and back in the middle of a 20 N push: p_c and v_c never step (each cycle changes them by no
// more than the acceleration limit allows), a_c stays within the limit, and a ramp spreads the change of a_c:
// its largest step per cycle falls by about the ramp's length against a switch without one.
TEST(ImpedanceChange, StiffnessChangedMidPushIsBumpFree) {
  auto run = [](double ramp_time, double& worst_da) {
    mpic::MpicParameters p;
    p.constraints.position_upper.x() = 0.2;
    mpic::Mpic mpc(p);
    const double Ts = mpc.period(), a_max = p.constraints.acceleration_limit, beta = mpc.model().beta();
    mpc.reset(V3::Zero());
    auto in = mpc.makeInput();
    auto out = mpc.makeOutput();
    mpic::ImpedanceParameters soft = p.impedance, stiff = p.impedance;
    soft.K = V3(50, 50, 50);
    worst_da = 0.0;
    mpic::CartesianCommand prev = mpc.command();
    for (int k = 0; k < 3000; ++k) {
      in.f_ext = V3(k < 2500 ? 20.0 * std::min(1.0, k / 250.0) : 0.0, 0, 0);  // a push that builds up over 0.5 s
      if (k == 1000) mpc.setImpedance(soft, ramp_time);
      if (k == 1750) mpc.setImpedance(stiff, ramp_time);
      mpc.update(in, out);
      EXPECT_TRUE(mpic::isSolved(out.status));
      const auto& c = out.command;
      EXPECT_LE(c.a.norm(), a_max * (1 + 1e-9));
      EXPECT_LE((c.v - prev.v).norm(), Ts * a_max * (1 + 1e-9)) << k;
      EXPECT_LE((c.p - prev.p - Ts * prev.v).norm(), beta * a_max * (1 + 1e-9)) << k;
      if (k >= 1000 && k < 2500) worst_da = std::max(worst_da, (c.a - prev.a).norm());
      prev = c;
    }
  };
  double jump = 0.0, ramped = 0.0;
  run(0.0, jump);
  run(0.2, ramped);
  // The switch without a ramp: a_c jumps by about Δκ (p − p_d) = 90 s⁻² · 0.04 m (capped by the limit).
  EXPECT_GT(jump, 1.0);
  EXPECT_LT(ramped, jump / 20.0) << "a 100-cycle ramp should spread the step";
}

TEST(ImpedanceChange, BadValuesAreRejectedNamingTheField) {
  mpic::Mpic mpc{mpic::MpicParameters{}};
  mpic::ImpedanceParameters imp;
  imp.K.x() = -1.0;
  try {
    mpc.setImpedance(imp);
    FAIL();
  } catch (const mpic::MpicError& e) {
    EXPECT_NE(std::string(e.what()).find("impedance.K"), std::string::npos) << e.what();
  }
  imp = {};
  imp.discretization = mpic::Discretization::ForwardEuler;
  EXPECT_THROW(mpc.setImpedance(imp), mpic::MpicError);
  EXPECT_THROW(mpc.setImpedance(mpic::ImpedanceParameters{}, -0.1), mpic::MpicError);
  EXPECT_THROW(mpc.setImpedance(mpic::ImpedanceParameters{}, -Eigen::Matrix3d::Identity()), mpic::MpicError);
}

// ---- ISO/TS 15066: power and force limiting, speed and separation monitoring --------------------------------

namespace {
mpic::RobotModel ur5Tool() {
  mpic::RobotModel m(MPIC_UR5_URDF, "tool0");
  m.setToolOffset(V3(0.0, 0.0, 0.15));
  return m;
}
const mpic::Vector6d kWork = (mpic::Vector6d() << 0.3, -1.2, 1.6, -1.9, -1.57, 0.0).finished();
}  // namespace

// The Annex's formula for a point mass: v = F_T / √(μ k), μ = (1/m_H + 1/m_R)⁻¹, and its table's hand row.
TEST(Pfl, SpeedEqualsTheFormulaForAPointMass) {
  const mpic::BodyRegionLimits hand = mpic::isoBodyRegionLimits(mpic::BodyRegion::Hand);
  EXPECT_EQ(hand.transient_force, 280.0);
  EXPECT_EQ(hand.stiffness, 75e3);
  EXPECT_EQ(hand.mass, 0.6);
  const mpic::BodyRegionLimits chest = mpic::isoBodyRegionLimits(mpic::BodyRegion::Chest);
  EXPECT_EQ(chest.transient_force, 280.0);
  EXPECT_EQ(chest.stiffness, 25e3);
  EXPECT_EQ(chest.mass, 40.0);
  EXPECT_EQ(mpic::isoBodyRegionLimits(mpic::BodyRegion::BackShoulders).transient_force, 420.0);
  EXPECT_EQ(mpic::isoBodyRegionLimits(mpic::BodyRegion::BackShoulders).stiffness, 35e3);
  for (double m_R : {0.5, 2.0, 10.0, 40.0}) {
    const double mu = 1.0 / (1.0 / 0.6 + 1.0 / m_R);
    EXPECT_NEAR(mpic::pflSpeedLimit(hand, m_R), 280.0 / std::sqrt(mu * 75e3), 1e-12);
  }
  // Hand, 10 kg: μ = 0.566 kg, v = 280 / √(0.566 · 75 000) = 1.359 m/s (by hand).
  EXPECT_NEAR(mpic::pflSpeedLimit(hand, 10.0), 1.359, 1e-3);
  EXPECT_NEAR(mpic::pflSpeedLimit(hand, mpic::kInf), 280.0 / std::sqrt(0.6 * 75e3), 1e-12);
  mpic::PflParameters p;
  p.region = mpic::BodyRegion::Chest;
  p.stiffness = 30e3;  // an override
  EXPECT_EQ(p.limits().stiffness, 30e3);
  EXPECT_EQ(p.limits().mass, 40.0);
}

// The controller's m_R is the arm's: 1 / (uᵀ J_v M⁻¹ J_vᵀ u) from the model at the measured q, along the configured
// direction; in every direction the largest over all u (checked against 20 000 random directions).
TEST(Pfl, EffectiveMassIsTheModelsAlongTheDirection) {
  mpic::RobotModel model = ur5Tool();
  const Eigen::Matrix<double, 6, 6> M = model.massMatrix(kWork);
  const Eigen::Matrix<double, 6, 6> J = model.jacobian(kWork);
  const Eigen::Matrix3d Li = J.topRows<3>() * M.inverse() * J.topRows<3>().transpose();
  for (const V3& dir : {V3(0, 0, -2), V3(1, 1, 0), V3::Zero().eval()}) {
    mpic::ControllerParameters p;
    p.pfl.enabled = true;
    p.pfl.region = mpic::BodyRegion::Chest;
    p.pfl.direction = dir;
    mpic::Controller c(model, p);
    c.reset(0.0, kWork, mpic::Vector6d::Zero());
    auto ref = c.makeReference();
    auto out = c.makeOutput();
    c.update(0.002, kWork, mpic::Vector6d::Zero(), mpic::Vector6d::Zero(), ref, out);
    double expected = 0.0;
    if (dir.norm() > 0) {
      const V3 u = dir.normalized();
      expected = 1.0 / u.dot(Li * u);
    } else {
      std::mt19937 rng(3);
      std::normal_distribution<double> N(0.0, 1.0);
      for (int k = 0; k < 20000; ++k) {
        const V3 u = V3(N(rng), N(rng), N(rng)).normalized();
        expected = std::max(expected, 1.0 / u.dot(Li * u));
      }
      EXPECT_GE(out.effective_mass, expected * (1 - 1e-9));
      EXPECT_LE(out.effective_mass, expected * 1.01) << "the worst direction is attained";
      expected = out.effective_mass;
    }
    EXPECT_NEAR(out.effective_mass, expected, 1e-9 * expected);
    EXPECT_GT(out.effective_mass, 0.5);
    EXPECT_NEAR(out.pfl_speed_limit, mpic::pflSpeedLimit(p.pfl.limits(), out.effective_mass), 1e-12);
  }
}

// ISO/TS 15066 5.5.4 by hand: S = 1 m, v_h = 1.6 m/s, T_r = 0.1 s, a = 10 m/s², C = 0, Z = 0.02 m.
// S_p(v_r) = 1.6 (0.1 + v_r/10) + 0.1 v_r + v_r²/20 + 0.02 = 1 → v_r = 10 (√(0.26² + 0.164) − 0.26) = 2.2125 m/s.
TEST(Ssm, ProtectiveSeparationByHand) {
  mpic::SsmParameters s;
  const double v = s.speedLimit(1.0, 1.6, 10.0);
  EXPECT_NEAR(v, 2.2125, 1e-4);
  const double Sp = 1.6 * (0.1 + v / 10.0) + 0.1 * v + v * v / 20.0 + 0.0 + 0.02;
  EXPECT_NEAR(Sp, 1.0, 1e-12);
  EXPECT_EQ(s.speedLimit(0.15, 1.6, 10.0), 0.0) << "inside C + Z + v_h T_r: stop";
  s.intrusion = 0.2;
  EXPECT_LT(s.speedLimit(1.0, 1.6, 10.0), v);
  // Shrinks monotonically to zero as the person approaches.
  double prev = mpic::kInf;
  for (double S = 2.0; S > 0.0; S -= 0.01) {
    const double vr = s.speedLimit(S, 1.6, 10.0);
    EXPECT_LE(vr, prev);
    prev = vr;
  }
  EXPECT_EQ(prev, 0.0);
}

// A person walking straight at the TCP: the controller's SSM limit follows the formula at the measured
// separation, reaches zero before the person reaches the keep-out sphere, and the command stays out of it.
TEST(Ssm, APersonWalkingInSlowsTheCommandToRestOutsideTheKeepOut) {
  mpic::RobotModel model = ur5Tool();
  mpic::ControllerParameters p;
  p.ssm.points = 1;
  mpic::Controller c(model, p);
  c.reset(0.0, kWork, mpic::Vector6d::Zero());
  auto ref = c.makeReference();
  auto out = c.makeOutput();
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  model.forwardKinematics(kWork, p0, R0);
  ref.holdReference(p0 + V3(0, 0.2, 0), V3::Zero(), V3::Zero());  // the reference pulls the arm sideways
  ref.R_d = R0;
  // A closed loop on the model: the plant is the controller's own model, integrated semi-implicitly.
  mpic::Vector6d q = kWork, qd = mpic::Vector6d::Zero();
  double min_clearance = mpic::kInf;
  for (int k = 1; k < 2000; ++k) {
    const double t = k * 0.002;
    // 0.5 m/s toward the reference's target, stopping 0.15 m from it (inside the distance where v_r = 0).
    ref.human_points.col(0) = p0 + V3(std::max(0.15, 1.2 - 0.5 * t), 0.2, 0.0);
    c.update(t, q, qd, mpic::Vector6d::Zero(), ref, out);
    const double S = (out.tcp_position - ref.human_points.col(0)).norm();
    EXPECT_NEAR(out.separation, S, 1e-12);
    EXPECT_NEAR(out.ssm_speed_limit, p.ssm.speedLimit(S, p.ssm.human_speed, p.mpic.constraints.acceleration_limit),
                1e-12);
    min_clearance = std::min(min_clearance, (out.cartesian.p - ref.human_points.col(0)).norm());
    qd += 0.002 * model.forwardDynamics(q, qd, out.tau);
    q += 0.002 * qd;
  }
  EXPECT_EQ(out.ssm_speed_limit, 0.0);
  EXPECT_LT(out.cartesian.v.norm(), 1e-3);
  EXPECT_GE(min_clearance, p.ssm.keep_out - 1e-9);
}
