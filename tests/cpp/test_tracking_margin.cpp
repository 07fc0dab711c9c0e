// The bound on the arm: the MPIC's rows tightened by margins (MpicInput::margins), and the stage that sets them from
// what the arm's tracking of the command misses (TrackingMargin), alone and in the controller.
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/controller.hpp>
#include <mpic/errors.hpp>
#include <mpic/mpic.hpp>
#include <mpic/tracking_margin.hpp>

#include "ur5.hpp"

namespace {

using V3 = Eigen::Vector3d;
constexpr double kTol = 1e-9;
constexpr double kTs = 0.002;

mpic::MpicParameters wallAhead(double x_max) {
  mpic::MpicParameters p;
  p.constraints.position_upper = V3(x_max, mpic::kInf, mpic::kInf);
  p.constraints.halfspaces.push_back({V3(1.0, 1.0, 0.0), 0.05});  // x + y <= 0.05: not unit, |n| = √2
  return p;
}

/// An MPIC of `p` reset at p0, v0, pulled toward `target` (held at every step), with one column of margins, all zero.
struct Pulled {
  mpic::MpicParameters p;
  mpic::Mpic mpc;
  mpic::MpicInput in;
  mpic::MpicOutput out;
  Pulled(const mpic::MpicParameters& params, const V3& target, const V3& p0 = V3::Zero(), const V3& v0 = V3::Zero())
      : p(params), mpc(params, kTs), in(mpc.makeInput()), out(mpc.makeOutput()) {
    mpc.reset(p0, v0);
    in.holdReference(target, V3::Zero(), V3::Zero());
    in.margins.assign(p.constraints, 1);
  }
};

TEST(MpicMargins, TheTightenedRowsHoldOnThePlan) {
  Pulled run(wallAhead(0.01), V3(0.05, 0.05, 0.0));  // far beyond both rows: the arm is pulled at them
  const mpic::MpicParameters& p = run.p;
  mpic::Mpic& mpc = run.mpc;
  mpic::MpicInput& in = run.in;
  mpic::MpicOutput& out = run.out;
  in.margins.position(0, 0) = 0.002;
  in.margins.halfspaces(0, 0) = 0.003;
  double worst_axis = -1.0, worst_half = -1.0;
  for (int k = 0; k < 1500; ++k) {
    mpc.update(in, out);
    ASSERT_TRUE(mpic::isSolved(out.status)) << k;
    EXPECT_FALSE(out.info.margin_dropped) << k;
    for (int j = 0; j < p.Np; ++j) {
      worst_axis = std::max(worst_axis, out.planned_p(0, j) - (0.01 - 0.002));
      worst_half = std::max(
          worst_half, (out.planned_p(0, j) + out.planned_p(1, j)) / std::sqrt(2.0) - (0.05 / std::sqrt(2.0) - 0.003));
    }
  }
  EXPECT_LE(worst_axis, kTol);
  EXPECT_LE(worst_half, kTol);
  // Both held at the tightened levels, not short of them.
  EXPECT_NEAR(out.command.p.x(), 0.008, 1e-6);
  EXPECT_NEAR((out.command.p.x() + out.command.p.y()) / std::sqrt(2.0), 0.05 / std::sqrt(2.0) - 0.003, 1e-6);
  EXPECT_EQ(out.info.command_excess, 0.0);  // the excess is over the bounds themselves
}

TEST(MpicMargins, ZeroMarginsLeaveTheProblemAsWithout) {
  // A wall that moves, a push into it, and a reference beyond it: with margins that are all zero (one column and Np
  // columns) the commands are those without margins, bit for bit.
  const mpic::MpicParameters p = wallAhead(0.01);
  mpic::Mpic none(p, kTs), zero(p, kTs), zero_np(p, kTs);
  for (auto* m : {&none, &zero, &zero_np}) m->reset(V3::Zero());
  auto in = none.makeInput();
  auto out_none = none.makeOutput(), out_zero = zero.makeOutput(), out_np = zero.makeOutput();
  mpic::MpicInput in_zero = in, in_np = in;
  in_zero.margins.assign(p.constraints, 1);
  in_np.margins.assign(p.constraints, p.Np);
  for (int k = 0; k < 1200; ++k) {
    const double wall = 0.01 - 0.004 * std::sin(0.005 * k);
    for (auto* i : {&in, &in_zero, &in_np}) {
      i->holdReference(V3(0.03, 0.02 * std::sin(0.01 * k), 0.0), V3::Zero(), V3::Zero());
      i->f_ext = V3(k > 300 ? 25.0 : 0.0, 0.0, 0.0);
      i->limits.position_upper = V3(wall, mpic::kInf, mpic::kInf);
    }
    none.update(in, out_none);
    zero.update(in_zero, out_zero);
    zero_np.update(in_np, out_np);
    for (const auto* o : {&out_zero, &out_np}) {
      ASSERT_EQ(o->status, out_none.status) << k;
      ASSERT_TRUE(o->command.p == out_none.command.p && o->command.v == out_none.command.v &&
                  o->command.a == out_none.command.a)
          << k;
    }
  }
}

TEST(MpicMargins, MarginsThatLeaveNoPlanAreDroppedBeforeTheSoftProblem) {
  // The command moves at the wall at 0.1 m/s, 1 mm short of it: a 5 mm margin cannot be kept (the next position is
  // fixed by the state), the wall itself can: the margins are dropped, the hard problem solved, the wall kept.
  Pulled run(wallAhead(0.01), V3(0.05, 0.0, 0.0), V3(0.009, 0.0, 0.0), V3(0.1, 0.0, 0.0));
  mpic::Mpic& mpc = run.mpc;
  mpic::MpicInput& in = run.in;
  mpic::MpicOutput& out = run.out;
  in.margins.position(0, 0) = 0.005;
  mpc.update(in, out);
  EXPECT_TRUE(out.info.margin_dropped);
  EXPECT_EQ(out.status, mpic::Status::Solved);
  EXPECT_FALSE(out.info.used_soft);
  EXPECT_LE(out.planned_p.row(0).maxCoeff(), 0.01 + kTol);
  // A margin is not carried over a drop: the next update applies its input's again (the stage that sets them lets
  // them grow from zero after a drop, TrackingMargin::dropped), and without margins the wall is held.
  in.margins.clear();
  for (int k = 0; k < 200; ++k) {
    mpc.update(in, out);
    ASSERT_TRUE(mpic::isSolved(out.status)) << k;
    ASSERT_FALSE(out.info.margin_dropped) << k;
  }
  EXPECT_NEAR(out.command.p.x(), 0.01, 1e-6);
}

TEST(MpicMargins, AVelocityMarginTakesAtMostHalfTheLevel) {
  mpic::MpicParameters p;
  p.constraints.velocity_upper = V3(0.01, mpic::kInf, mpic::kInf);
  Pulled run(p, V3(1.0, 0.0, 0.0));
  mpic::Mpic& mpc = run.mpc;
  mpic::MpicInput& in = run.in;
  mpic::MpicOutput& out = run.out;
  in.margins.velocity(0, 0) = 0.5;  // far more than the level
  for (int k = 0; k < 500; ++k) mpc.update(in, out);
  EXPECT_NEAR(out.command.v.x(), 0.005, 1e-9);
}

TEST(MpicMargins, ABadMarginIsRejectedAndNoneApplied) {
  Pulled run(wallAhead(0.01), V3(0.05, 0.0, 0.0));
  const mpic::MpicParameters& p = run.p;
  mpic::Mpic& mpc = run.mpc;
  mpic::MpicInput& in = run.in;
  mpic::MpicOutput& out = run.out;
  for (const double bad : {-0.001, std::nan(""), mpic::kInf}) {
    in.margins.assign(p.constraints, 1);
    in.margins.position(0, 0) = bad;
    for (int k = 0; k < 400; ++k) mpc.update(in, out);
    EXPECT_EQ(out.status, mpic::Status::InvalidInput) << bad;
    EXPECT_NEAR(out.command.p.x(), 0.01, 1e-6) << bad;  // at the bound itself: no margin
  }
  in.margins.position.resize(3, 2);  // neither 1 nor Np columns
  in.margins.position.setZero();
  mpc.update(in, out);
  EXPECT_EQ(out.status, mpic::Status::InvalidInput);
  in.margins.clear();
  mpc.update(in, out);
  EXPECT_TRUE(mpic::isSolved(out.status) && out.status != mpic::Status::InvalidInput);
}

// The stage alone: a command held 0.5 mm short of the wall x <= 0.01, a TCP that deviates from it as told.
struct Stage {
  mpic::ConstraintParameters c;
  mpic::TrackingMarginParameters tp;
  mpic::TrackingMargin margin;
  mpic::MpicInput in{mpic::kDefaultHorizon};
  mpic::CartesianCommand command;
  V3 force = V3::Zero();  // the measured force at the TCP
  // The wall as an axis bound, or as the half-space 2x <= 2 x_max (a normal not of unit length).
  explicit Stage(const mpic::TrackingMarginParameters& params, double x_max = 0.01, bool halfspace = false)
      : tp(params) {
    if (halfspace)
      c.halfspaces.push_back({V3(2.0, 0.0, 0.0), 2.0 * x_max});
    else
      c.position_upper = V3(x_max, mpic::kInf, mpic::kInf);
    c.speed_limit = 0.25;
    margin = mpic::TrackingMargin(tp, c, mpic::kDefaultHorizon, kTs);
    in.limits.assign(c, mpic::kDefaultHorizon);
    in.margins.assign(c, mpic::kDefaultHorizon);
    command.p = V3(0.0095, 0.0, 0.0);
  }
  void step(const V3& deviation) {
    const V3 p_tcp = command.p + deviation, v_tcp = V3::Zero();
    in.speed_limit = mpic::kInf;
    margin.update(mpic::TrackingSample{p_tcp, v_tcp, command, force}, c.speed_limit, in);
  }
};

TEST(TrackingMargin, ConvergesOnASyntheticLagOfKnownSize) {
  // An arm that oscillates ±0.3 mm about its command along the wall's normal (stick-slip at the bound): the margin
  // converges to gain × 0.3 mm, whatever the phase it is sampled at.
  mpic::TrackingMarginParameters tp;
  Stage s(tp);
  const double amplitude = 3e-4;
  // Between two peaks of |sin| (0.25 s apart at 2 Hz) the envelope decays by exp(−0.25 s / decay_time).
  const double expected = tp.gain * amplitude, dip = std::exp(-0.25 / tp.decay_time);
  double high = 0.0, low = mpic::kInf;
  for (int k = 0; k < 3000; ++k) {
    s.step(V3(amplitude * std::sin(2.0 * M_PI * 2.0 * k * kTs), 0.0, 0.0));
    if (k < 2500) continue;  // the last second
    high = std::max(high, s.margin.info().position.x());
    low = std::min(low, s.in.margins.position.row(0).minCoeff());
  }
  // Step 1 takes what step k + 1 planned a cycle before: the smallest envelope of the last Np cycles at most.
  EXPECT_LE(high, expected * (1.0 + 1e-9));
  EXPECT_GE(high, expected * std::exp(-mpic::kDefaultHorizon * kTs / tp.decay_time) * (1.0 - 1e-3));
  EXPECT_GE(low, expected * dip * (1.0 - 1e-3));
  EXPECT_EQ(s.margin.info().position.y(), 0.0);  // no bound on y
  // A steady lag of 0.2 mm: once the larger oscillation has decayed, its margin.
  for (int k = 0; k < 10000; ++k) s.step(V3(-2e-4, 0.0, 0.0));
  EXPECT_NEAR(s.margin.info().position.x(), tp.gain * 2e-4, 1e-9);
  // No deviation: the envelope decays with decay_time.
  const int cycles = static_cast<int>(std::lround(tp.decay_time / kTs));
  for (int k = 0; k < cycles; ++k) s.step(V3::Zero());
  EXPECT_NEAR(s.margin.info().position.x(), tp.gain * 2e-4 * std::exp(-1.0), 1e-3 * tp.gain * 2e-4);
}

TEST(TrackingMargin, AMovingLevelTakesTheArmsLagBehindAMovingCommand) {
  // The command moving at 5 cm/s away from the wall x <= 0.01, the TCP 15 ms behind it (0.75 mm), and the wall
  // closing in at 5 cm/s over the preview: the lag time is estimated, and each step's margin has gain × 15 ms × 5 cm/s
  // on top of the envelope's, grown at lag_rate at most. A level that does not move takes none.
  mpic::TrackingMarginParameters tp;
  const double tau = 0.015, v = -0.05;
  const int Np = mpic::kDefaultHorizon;
  Stage moving(tp), fixed(tp);
  tp.lag = false;
  Stage without(tp);
  for (int k = 0; k < Np; ++k) moving.in.limits.position_upper(0, k) = 0.01 + v * kTs * (k + 1);
  without.in.limits = moving.in.limits;
  for (Stage* s : {&moving, &fixed, &without}) s->command.v = V3(v, 0.0, 0.0);
  Eigen::RowVectorXd last = Eigen::RowVectorXd::Zero(Np);
  for (int k = 0; k < 2000; ++k) {
    for (Stage* s : {&moving, &fixed, &without}) s->step(V3(-tau * v, 0.0, 0.0));
    const Eigen::RowVectorXd lag = moving.in.margins.position.row(0) - without.in.margins.position.row(0);
    for (int j = 0; j + 1 < Np; ++j) ASSERT_LE(lag(j), last(j + 1) + 1e-12) << k;
    ASSERT_LE(lag(Np - 1), last(Np - 1) + tp.lag_rate * kTs + 1e-12) << k;
    last = lag;
  }
  EXPECT_NEAR(moving.margin.info().lag_time, tau, 1e-12);
  EXPECT_NEAR(fixed.margin.info().lag_time, tau, 1e-12);
  EXPECT_EQ(without.margin.info().lag_time, 0.0);
  for (int j = 0; j < Np; ++j) EXPECT_NEAR(last(j), tp.gain * tau * -v, 1e-12) << j;
  EXPECT_TRUE(fixed.in.margins.position.row(0).isApprox(without.in.margins.position.row(0), 0.0));
  EXPECT_GT(without.margin.info().position.x(), 0.0);  // the envelope's margin, the same in all three
  // A reading that is not finite is left out of the fit: the estimate stays.
  moving.step(V3(std::nan(""), 0.0, 0.0));
  moving.step(V3(-tau * v, 0.0, 0.0));
  EXPECT_NEAR(moving.margin.info().lag_time, tau, 1e-12);
}

TEST(TrackingMargin, NoMarginWhereNoBoundIsNear) {
  mpic::TrackingMarginParameters tp;
  Stage s(tp, 0.1);  // the wall 9 cm ahead of the command
  for (int k = 0; k < 1000; ++k) s.step(V3(1e-3 * std::sin(0.05 * k), 2e-4, 0.0));
  EXPECT_EQ(s.margin.info().position, V3::Zero());
  EXPECT_TRUE(s.in.margins.position.isZero(0.0));
  EXPECT_EQ(s.margin.info().speed, 0.0);  // the command at rest, far below the speed limit
}

TEST(TrackingMargin, GrowsAtItsRateOverTheHorizonAndFallsAtOnce) {
  mpic::TrackingMarginParameters tp;
  tp.position_rate = 0.005;
  Stage s(tp);
  Eigen::RowVectorXd last = Eigen::RowVectorXd::Zero(mpic::kDefaultHorizon);
  const int Np = mpic::kDefaultHorizon;
  for (int k = 0; k < 200; ++k) {
    s.step(V3(-1e-3, 0.0, 0.0));  // a 1 mm lag at once: margin 1.5 mm, reached at 5 mm/s
    const Eigen::RowVectorXd now = s.in.margins.position.row(0);
    for (int j = 0; j + 1 < Np; ++j) ASSERT_LE(now(j), last(j + 1) + 1e-15) << k;
    ASSERT_LE(now(Np - 1), last(Np - 1) + tp.position_rate * kTs + 1e-15) << k;
    last = now;
  }
  EXPECT_NEAR(s.margin.info().position.x(), tp.gain * 1e-3, 1e-12);
  tp.position_cap = 5e-4;  // a cap below the envelope: the cap
  Stage capped(tp);
  for (int k = 0; k < 200; ++k) capped.step(V3(-1e-3, 0.0, 0.0));
  EXPECT_DOUBLE_EQ(capped.margin.info().position.x(), 5e-4);
  // The bound moves away: the margin falls to none at once.
  s.in.limits.position_upper.row(0).setConstant(0.5);
  s.step(V3(-1e-3, 0.0, 0.0));
  EXPECT_EQ(s.margin.info().position.x(), 0.0);
  // A floor: the least margin near a bound, with no deviation at all.
  tp = mpic::TrackingMarginParameters{};
  tp.position_floor = 1e-4;
  Stage floored(tp);
  for (int k = 0; k < 200; ++k) floored.step(V3::Zero());
  EXPECT_DOUBLE_EQ(floored.margin.info().position.x(), 1e-4);
}

TEST(TrackingMargin, AnArmHeldBeyondTheTightenedLevelReleasesTheMargin) {
  // The arm against a surface at the wall (x = 10 mm), pushed back by it, does not follow a command the margin holds
  // off it: once it has stayed beyond the tightened level for hold_time the margin is released, and not learnt again
  // while the arm stays there (else it would pin the command into the surface and wind the tracker up).
  mpic::TrackingMarginParameters tp;
  tp.yield_stiffness = mpic::kInf;  // the release alone (the yield to the force: below)
  Stage s(tp);
  s.command.p.x() = 0.0099;
  s.force = V3(30.0, 0.0, 0.0);  // the surface pushes back
  double largest = 0.0;
  long cycles_with_margin = 0;
  for (int k = 0; k < 2000; ++k) {
    s.command.p.x() = 0.0099 - s.margin.info().position.x();  // the command keeps its tightened level
    const V3 arm(0.01, 0.0, 0.0);                             // held at the wall
    s.step(arm - s.command.p);
    largest = std::max(largest, s.margin.info().position.x());
    cycles_with_margin += s.margin.info().position.x() > 0.0;
  }
  EXPECT_EQ(s.margin.released(), 1);
  EXPECT_EQ(s.margin.info().position.x(), 0.0);
  EXPECT_LE(cycles_with_margin * kTs, tp.hold_time + mpic::kDefaultHorizon * kTs + 1e-9);
  EXPECT_GT(largest, 0.0);
  // Without a force that holds it the same arm is not taken for held: the margin stays (a stick-slip at the bound).
  Stage free(tp);
  for (int k = 0; k < 2000; ++k) {
    free.command.p.x() = 0.0099 - free.margin.info().position.x();
    free.step(V3(0.01, 0.0, 0.0) - free.command.p);
  }
  EXPECT_EQ(free.margin.released(), 0);
  EXPECT_GT(free.margin.info().position.x(), 0.0);
  // The arm comes off the wall with the command (1 mm inside it): the margin is learnt again.
  s.force.setZero();
  s.command.p.x() = 0.009;
  for (int k = 0; k < 500; ++k) s.step(V3(2e-4 * std::sin(0.05 * k), 0.0, 0.0));
  EXPECT_GT(s.margin.info().position.x(), 0.0);
}

TEST(TrackingMargin, AMarginGivesWayToTheForceOnlyWhereTheArmIsPinnedAtTheBound) {
  // A lag of 0.2 mm learnt (margin 0.3 mm), then a 10 N push outward along the wall's normal; the wall an axis bound
  // and a half-space alike.
  for (const bool halfspace : {false, true}) {
    SCOPED_TRACE(halfspace ? "half-space" : "axis");
    mpic::TrackingMarginParameters tp;
    Stage s(tp, 0.01, halfspace);
    const auto margin = [&s, halfspace] {
      return halfspace ? s.margin.info().halfspace : s.margin.info().position.x();
    };
    for (int k = 0; k < 500; ++k) s.step(V3(-2e-4, 0.0, 0.0));
    EXPECT_NEAR(margin(), 3e-4, 1e-12);
    s.force = V3(10.0, 0.0, 0.0);
    // An arm that follows its command under the push keeps the whole margin: it is what keeps the arm inside.
    for (int k = 0; k < 200; ++k) s.step(V3(-2e-4, 0.0, 0.0));
    EXPECT_NEAR(margin(), 3e-4, 1e-12);
    // An arm pushed through the bound (0.1 mm beyond it) is not held by anything at the bound: the margin stays.
    for (int k = 0; k < 200; ++k) s.step(V3(0.0101 - s.command.p.x(), 0.0, 0.0));
    EXPECT_NEAR(margin(), 3e-4, 1e-12);
    // Pinned at the bound (on a surface there) while the command keeps 0.5 mm off it: after yield_time the margin
    // is less by 10 N / yield_stiffness, and stays so while the arm is pinned.
    const V3 at_bound(0.01 - s.command.p.x(), 0.0, 0.0);
    int cycles = 0;
    for (; (cycles + 1) * kTs < tp.yield_time - 0.5 * kTs; ++cycles) {  // the timer short of yield_time
      s.step(at_bound);
      EXPECT_NEAR(margin(), 3e-4, 1e-12) << "cycle " << cycles;
    }
    EXPECT_EQ(cycles, 24);
    for (int k = 0; k < 200; ++k) s.step(at_bound);
    EXPECT_NEAR(margin(), 3e-4 - 10.0 / tp.yield_stiffness, 1e-12);
    EXPECT_EQ(s.margin.released(), 0);  // 10 N is below hold_force: yielded, not released
    // A push inward takes nothing away: the margin grows back at its rate.
    s.force = V3(-10.0, 0.0, 0.0);
    for (int k = 0; k < 100; ++k) s.step(V3(-2e-4, 0.0, 0.0));
    EXPECT_NEAR(margin(), 3e-4, 1e-12);
  }
  // With yield_time 0 the pinned arm's margin gives way at once.
  mpic::TrackingMarginParameters tp;
  tp.yield_time = 0.0;
  Stage at_once(tp);
  for (int k = 0; k < 500; ++k) at_once.step(V3(-2e-4, 0.0, 0.0));
  at_once.force = V3(10.0, 0.0, 0.0);
  at_once.step(V3(0.01 - at_once.command.p.x(), 0.0, 0.0));
  EXPECT_NEAR(at_once.margin.info().position.x(), 3e-4 - 10.0 / tp.yield_stiffness, 1e-12);
}

TEST(TrackingMargin, ParametersAreChecked) {
  mpic::TrackingMarginParameters tp;
  tp.position_floor = 0.003;  // above the 2 mm cap
  mpic::ConstraintParameters c;
  try {
    mpic::TrackingMargin m(tp, c, 10, kTs);
    FAIL() << "accepted a floor above the cap";
  } catch (const mpic::MpicError& e) {
    EXPECT_NE(std::string(e.what()).find("margin.position_floor"), std::string::npos) << e.what();
  }
  tp = mpic::TrackingMarginParameters{};
  tp.decay_time = 0.0;
  EXPECT_THROW(mpic::TrackingMargin(tp, c, 10, kTs), mpic::MpicError);
}

// The controller on a simulated UR5 (its own model as the plant, 1 kHz), a wall 5 mm ahead and a person pushing into
// it.
struct PushedArm {
  mpic::RobotModel plant = mpic_test::ur5WithTool();
  mpic::Controller controller;
  mpic::Vector6d q = mpic_test::workPose(), qd = mpic::Vector6d::Zero();
  V3 p0;
  explicit PushedArm(const mpic::ControllerParameters& base) {
    Eigen::Matrix3d R;
    plant.forwardKinematics(q, p0, R);
    mpic::ControllerParameters params = base;
    params.mpic.constraints.position_upper = V3(p0.x() + 0.005, mpic::kInf, mpic::kInf);
    controller.configure(plant, params);
    controller.reset(0.0, q, qd);
  }
  /// Runs `cycles`; returns the largest TCP excess over the wall and calls f(out) after each cycle.
  template <typename F>
  double run(int cycles, F&& f) {
    auto ref = controller.makeReference();
    auto out = controller.makeOutput();
    double excess = 0.0;
    const double wall = p0.x() + 0.005;
    for (int k = 1; k <= cycles; ++k) {
      const double t = k * controller.period();
      // The reference sweeps along the wall (y) and into it, the push starts at 0.5 s.
      ref.holdReference(p0 + V3(0.02, 0.03 * std::sin(2.0 * t), 0.0), V3(0.0, 0.06 * std::cos(2.0 * t), 0.0),
                        V3::Zero());
      const V3 push(t > 0.5 ? 30.0 : 0.0, 0.0, 0.0);
      Eigen::Matrix3d R;
      V3 p;
      plant.forwardKinematics(q, p, R);
      mpic::Vector6d w;
      w << R.transpose() * push, V3(0.0, 0.0, 0.15).cross(R.transpose() * push);
      controller.update(t, q, qd, w, ref, out);
      for (int i = 0; i < 2; ++i) {
        mpic::Vector6d wrench;
        wrench << push, V3::Zero();
        const mpic::Vector6d tau_ext = plant.jacobian(q).transpose() * wrench;
        qd += 0.001 * plant.forwardDynamics(q, qd, out.tau + tau_ext);
        q += 0.001 * qd;
      }
      plant.forwardKinematics(q, p, R);
      excess = std::max(excess, p.x() - wall);
      f(out);
    }
    return excess;
  }
};

TEST(ControllerMargin, OffOrZeroIsToday) {
  // Disabled, or enabled with a zero cap (every margin zero): the same torques, bit for bit.
  mpic::ControllerParameters off, zero;
  off.margin.enabled = false;
  zero.margin.position_cap = zero.margin.velocity_cap = 0.0;
  PushedArm a(off), b(zero);
  std::vector<mpic::VectorJ> taus;
  a.run(1500, [&](const mpic::ControllerOutput& o) { taus.push_back(o.tau); });
  int k = 0, same = 0;
  b.run(1500, [&](const mpic::ControllerOutput& o) {
    same += o.tau == taus[static_cast<std::size_t>(k++)];
    EXPECT_EQ(o.margin.position, V3::Zero());
  });
  EXPECT_EQ(same, 1500);
}

TEST(ControllerMargin, TheCommandKeepsTheMarginAndTheArmTheBound) {
  mpic::ControllerParameters on, off;
  off.margin.enabled = false;
  PushedArm a(on), b(off);
  double worst_command = -1.0, largest = 0.0;
  const double wall = a.p0.x() + 0.005;
  const double excess_on = a.run(3000, [&](const mpic::ControllerOutput& o) {
    worst_command = std::max(worst_command, o.cartesian.p.x() - (wall - o.margin.position.x()));
    largest = std::max(largest, o.margin.position.x());
  });
  const double excess_off = b.run(3000, [](const mpic::ControllerOutput&) {});
  EXPECT_LE(worst_command, kTol);  // the command within the tightened level, every cycle
  EXPECT_GT(largest, 0.0);
  EXPECT_LE(largest, on.margin.position_cap);
  EXPECT_LT(excess_on, excess_off) << excess_on << " " << excess_off;
}

}  // namespace
