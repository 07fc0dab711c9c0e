// The energy tank (EnergyTank): its level the port's balance, the impedance ramp it stretches, the reference it makes
// wait; and the ramp's pace in the MPIC (Mpic::setRampPace).
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/energy_tank.hpp>
#include <mpic/errors.hpp>
#include <mpic/mpic.hpp>
#include <random>

namespace {

using V3 = Eigen::Vector3d;
constexpr double kTs = 0.002;
constexpr int kNp = 10;

mpic::ImpedanceParameters gains(double K) {
  mpic::ImpedanceParameters g;
  g.M = V3::Constant(5.0);
  g.D = V3::Constant(100.0);
  g.K = V3::Constant(K);
  return g;
}

/// A reference over the horizon at p moving at v.
void moving(mpic::MpicInput& in, const V3& p, const V3& v) {
  for (int k = 0; k < in.p_d.cols(); ++k) {
    in.p_d.col(k) = p + (k * kTs) * v;
    in.v_d.col(k) = v;
    in.a_d.col(k).setZero();
  }
}

double storage(const mpic::CartesianCommand& c, const V3& r, const V3& vr, const mpic::ImpedanceParameters& g) {
  return 0.5 * ((c.v - vr).cwiseAbs2().dot(g.M) + (c.p - r).cwiseAbs2().dot(g.K));
}

TEST(EnergyTank, RejectsLevelsOutOfOrder) {
  const auto expectError = [](const mpic::EnergyTankParameters& p, const std::string& field) {
    try {
      mpic::EnergyTank(p, kTs, kNp);
      FAIL() << "no error for " << field;
    } catch (const mpic::MpicError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  mpic::EnergyTankParameters p;
  p.minimum = 2.0;
  p.maximum = 1.0;
  expectError(p, "tank.minimum");
  p = mpic::EnergyTankParameters{};
  p.initial = 3.0;
  expectError(p, "tank.initial");
}

TEST(EnergyTank, TheLevelIsThePortsWorkLessTheStoragesGrowth) {
  // Far from its minimum and maximum, T = T(0) + H(0) − H + W every cycle, whatever moves.
  mpic::EnergyTankParameters p;
  p.initial = 50.0;
  p.minimum = 0.0;
  p.maximum = 100.0;
  p.power_limit = mpic::kInf;
  mpic::EnergyTank tank(p, kTs, kNp);
  mpic::MpicInput in(kNp);
  const mpic::ImpedanceParameters g = gains(500.0);
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  mpic::CartesianCommand c;
  V3 tcp = V3::Zero(), f = V3::Zero(), f_last = V3::Zero(), tcp_last = V3::Zero();
  double W = 0.0, H0 = 0.0;
  for (int k = 0; k < 500; ++k) {
    moving(in, V3(1e-4 * k, 0.0, 0.0), V3(0.05, 0.0, 0.0));
    tank.govern(c, g, V3::Zero(), V3::Zero(), in);
    const V3 r = in.p_d.col(0), vr = in.v_d.col(0);
    c.p += V3(n(rng), n(rng), n(rng)) * 1e-3;
    c.v = V3(n(rng), n(rng), n(rng)) * 1e-2;
    tcp = c.p + V3(n(rng), n(rng), n(rng)) * 1e-4;
    f = V3(n(rng), n(rng), n(rng)) * 10.0;
    tank.account(c, g, tcp, f, in);
    if (k == 0) H0 = storage(c, r, vr, g);
    if (k > 0) W += 0.5 * (f + f_last).dot(tcp - tcp_last);
    f_last = f;
    tcp_last = tcp;
    EXPECT_NEAR(tank.info().storage, storage(c, r, vr, g), 1e-12);
    EXPECT_NEAR(tank.info().port_work, W, 1e-12);
    EXPECT_NEAR(tank.info().level, p.initial + H0 - storage(c, r, vr, g) + W, 1e-9) << k;
  }
  EXPECT_EQ(tank.info().forced, 0.0);
}

TEST(EnergyTank, ARampItCannotPayStretches) {
  // Displaced 0.1 m along x, a step of +100 N/m costs ½ 100 0.1² = 0.5 J; 0.45 J above the minimum pays 90 % of it.
  mpic::EnergyTankParameters p;  // 0.5 J, minimum 0.05 J
  p.power_limit = mpic::kInf;
  mpic::EnergyTank tank(p, kTs, kNp);
  mpic::MpicInput in(kNp);
  moving(in, V3::Zero(), V3::Zero());
  mpic::CartesianCommand c;
  c.p = V3(0.1, 0.0, 0.0);
  tank.govern(c, gains(100.0), V3::Zero(), V3(100.0, 0.0, 0.0), in);
  EXPECT_NEAR(tank.info().ramp_pace, 0.9, 1e-12);
  EXPECT_NEAR(tank.info().ramp_delay, 0.1 * kTs, 1e-12);
  // A lower stiffness at the same displacement is free, and so is any ramp at the reference.
  tank.govern(c, gains(100.0), V3::Zero(), V3(-100.0, 0.0, 0.0), in);
  EXPECT_EQ(tank.info().ramp_pace, 1.0);
  c.p.setZero();
  tank.govern(c, gains(100.0), V3::Zero(), V3(1e4, 0.0, 0.0), in);
  EXPECT_EQ(tank.info().ramp_pace, 1.0);
  // The power limit: at most power_limit · period a cycle.
  p.power_limit = 10.0;
  mpic::EnergyTank limited(p, kTs, kNp);
  c.p = V3(0.1, 0.0, 0.0);
  limited.govern(c, gains(100.0), V3::Zero(), V3(100.0, 0.0, 0.0), in);
  EXPECT_NEAR(limited.info().ramp_pace, 10.0 * kTs / 0.5, 1e-12);
}

TEST(EnergyTank, AReferenceThatStretchesTheSpringWaitsThenCatchesUp) {
  // The command held at 0 (a bound), the reference 50 mm on and moving on at 0.1 m/s: each cycle its motion stretches
  // the spring by K x̃ w period = 5 mJ. With 20 mJ above the minimum the tank pays a few cycles, then the reference
  // waits; once the given one stops and the port refills the tank, the one followed catches up with it.
  mpic::EnergyTankParameters p;
  p.initial = 0.07;
  p.minimum = 0.05;
  p.power_limit = mpic::kInf;
  mpic::EnergyTank tank(p, kTs, kNp);
  mpic::MpicInput in(kNp);
  const mpic::ImpedanceParameters g = gains(500.0);
  mpic::CartesianCommand c;  // at rest at 0
  V3 given(-0.05, 0.0, 0.0);
  const V3 w(-0.1, 0.0, 0.0);
  double followed = 0.0, H0 = 0.0;
  int waited = 0;
  for (int k = 0; k < 200; ++k) {
    moving(in, given, w);
    tank.govern(c, g, V3::Zero(), V3::Zero(), in);
    followed = in.p_d(0, 0);
    waited += tank.info().reference_pace < 1.0;
    tank.account(c, g, V3::Zero(), V3::Zero(), in);
    if (k == 0) H0 = tank.info().storage;
    EXPECT_EQ(in.p_d(0, 0), given.x()) << "the given reference restored";
    EXPECT_GE(tank.info().level, p.minimum);
    given += kTs * w;
  }
  EXPECT_GT(waited, 190);
  const double gap = tank.info().reference_lag;
  EXPECT_GT(gap, 0.03);                                     // the given one moved 40 mm on
  EXPECT_NEAR(followed, given.x() + gap, 2.0 * kTs * 0.1);  // the one followed is that far behind it
  // No work at the port: the storage grew by what the tank paid, at most the 0.02 J above its minimum.
  EXPECT_LE(tank.info().storage, H0 + 0.02 + 1e-9);
  EXPECT_NEAR(tank.info().storage - H0, p.initial - tank.info().level, 1e-12);
  // The given reference stops; the arm yields along the force it is pushed with (the port fills the tank): the gap is
  // caught up, at most catch_up_speed (0.05 m/s) faster than the given one.
  V3 tcp = V3::Zero();
  const V3 push(-10.0, 0.0, 0.0);
  for (int k = 0; k < 3000; ++k) {
    moving(in, given, V3::Zero());
    tank.govern(c, g, V3::Zero(), V3::Zero(), in);
    tank.account(c, g, tcp, push, in);
    tcp += V3(-4e-4, 0.0, 0.0);  // 4 mJ of work a cycle
  }
  EXPECT_LT(tank.info().reference_lag, 0.01 * gap);
  EXPECT_LT(tank.info().forced, 1e-12);  // (rounding)
}

TEST(EnergyTank, AReferenceItCanPayIsUntouched) {
  mpic::EnergyTank tank(mpic::EnergyTankParameters{}, kTs, kNp);
  mpic::MpicInput in(kNp);
  moving(in, V3(0.3, 0.1, 0.2), V3(0.01, -0.02, 0.0));
  const Eigen::Matrix3Xd p = in.p_d, v = in.v_d, a = in.a_d;
  mpic::CartesianCommand c;
  c.p = V3(0.301, 0.1, 0.2);
  tank.govern(c, gains(500.0), V3::Zero(), V3::Zero(), in);
  EXPECT_EQ(tank.info().reference_pace, 1.0);
  EXPECT_TRUE(in.p_d == p && in.v_d == v && in.a_d == a);
}

TEST(MpicRamp, APaceStretchesTheRampAndPaceOneIsTheRampAsSet) {
  mpic::MpicParameters p;
  mpic::Mpic a(p), b(p), half(p);
  for (mpic::Mpic* m : {&a, &b, &half}) m->reset(V3(0.01, 0.0, 0.0), V3::Zero());
  mpic::ImpedanceParameters stiff = p.impedance;
  stiff.K *= 3.0;
  for (mpic::Mpic* m : {&a, &b, &half}) m->setImpedance(stiff, 10 * kTs);
  b.setRampPace(1.0);
  half.setRampPace(0.5);
  mpic::MpicInput in = a.makeInput();
  mpic::MpicOutput oa(p.Np), ob(p.Np), oh(p.Np);
  V3 dM, dK;
  ASSERT_TRUE(half.rampStep(dM, dK));
  EXPECT_NEAR(dK.x(), (stiff.K.x() - p.impedance.K.x()) / 10.0, 1e-9);
  for (int k = 0; k < 10; ++k) {
    a.update(in, oa);
    b.update(in, ob);
    half.update(in, oh);
    ASSERT_TRUE(oa.command.p == ob.command.p && oa.command.v == ob.command.v) << k;
  }
  EXPECT_EQ(a.parameters().impedance.K, stiff.K);
  EXPECT_FALSE(a.rampStep(dM, dK));
  EXPECT_NEAR(half.parameters().impedance.K.x(), 0.5 * (p.impedance.K.x() + stiff.K.x()), 1e-9);
  half.setRampPace(0.0);
  half.update(in, oh);
  EXPECT_NEAR(half.parameters().impedance.K.x(), 0.5 * (p.impedance.K.x() + stiff.K.x()), 1e-9);
  half.setRampPace(1.0);
  for (int k = 0; k < 5; ++k) half.update(in, oh);
  EXPECT_EQ(half.parameters().impedance.K, stiff.K);
}

TEST(EnergyTank, InAFaultHoldTheLevelIsTheJointWorkAndTheRejectionFallsToNoneAtTheMinimum) {
  mpic::EnergyTankParameters p;  // T(0) 0.5, T_min 0.05, T_max 1: the band is 0.0475 J
  mpic::EnergyTank tank(p, kTs, kNp);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  mpic::VectorJ q = mpic::VectorJ::Zero(6), tau(6);
  double work = 0.0;
  mpic::VectorJ q_last, tau_last;
  EXPECT_EQ(tank.holdRejection(false), 1.0);
  // A push the hold drives the arm against: ½ (τ + τ_last)ᵀ Δq < 0 each cycle, the level falls by it.
  for (int k = 0; k < 400 && tank.info().level > p.minimum + 1e-9; ++k) {
    for (int j = 0; j < 6; ++j) tau[j] = 20.0 + n(rng);
    if (k > 0) q -= mpic::VectorJ::Constant(6, 1e-4);
    tank.accountHold(q, tau);
    if (k > 0) work += 0.5 * (tau + tau_last).dot(q - q_last);
    q_last = q;
    tau_last = tau;
    if (tank.info().forced == 0.0) EXPECT_NEAR(tank.info().level, p.initial + work, 1e-12);
    EXPECT_NEAR(tank.info().port_work, work, 1e-12);
    EXPECT_EQ(tank.info().storage, 0.0);
    const double share = tank.holdRejection(false);
    EXPECT_NEAR(share, std::min((tank.info().level - p.minimum) / (0.05 * (p.maximum - p.minimum)), 1.0), 1e-12);
  }
  EXPECT_EQ(tank.info().level, p.minimum);
  EXPECT_EQ(tank.holdRejection(false), 0.0);
  EXPECT_EQ(tank.info().hold_rejection, 0.0);
  EXPECT_EQ(tank.holdRejection(true), 1.0);  // past a bound: never refused
  // Out of the hold and back: no work across the gap (a jump in q is not the port's).
  tank.leaveHold();
  const double level = tank.info().level;
  q -= mpic::VectorJ::Constant(6, 0.5);
  tank.accountHold(q, tau);
  EXPECT_EQ(tank.info().level, level);
  // The person pushing the arm on pays the tank back: the rejection returns.
  for (int k = 0; k < 200; ++k) {
    q += mpic::VectorJ::Constant(6, 1e-4);
    tank.accountHold(q, tau);
  }
  EXPECT_EQ(tank.holdRejection(false), 1.0);
}

}  // namespace
