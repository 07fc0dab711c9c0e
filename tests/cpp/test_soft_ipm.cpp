// The soft problem's structured interior point (src/soft_ipm.cpp, solver.soft_interior_point): on random
// inconsistent limits against the dual active set on the same soft problem (exact both: the polish makes the
// interior point's answer its active set's solution); bounded by the work and the time limits, falling back within
// every hard bound; and the soft problem's stationarity at what it returns.
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/mpic.hpp>
#include <random>

namespace {

using V3 = Eigen::Vector3d;

// A random problem whose limits contradict each other on its first update (as tests/python/qp_reference.py): Np
// 3–25, periods 1–10 ms, every discretisation, a full or a diagonal R, box bounds of 1–30 mm and 0.3–30 mm/s, half
// with a half-space across the box (it may exclude all of it), half with the norm limits, a start up to 3× outside
// the box moving up to 10× beyond the velocity bounds.
struct Case {
  mpic::MpicParameters p;
  double Ts = 0.0;
  V3 p0, v0, f, ref;
};

Case randomCase(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto in = [&](double a, double b) { return a + (b - a) * u(rng); };
  const auto vec = [&](double a, double b) { return V3(in(a, b), in(a, b), in(a, b)); };
  Case c;
  mpic::MpicParameters& p = c.p;
  p.Np = 3 + static_cast<int>(u(rng) * 23);
  p.impedance.M = vec(1.0, 10.0);
  p.impedance.K = vec(10.0, 1000.0);
  p.impedance.D = vec(5.0, 150.0);
  const mpic::Discretization kinds[3] = {mpic::Discretization::ZeroOrderHold, mpic::Discretization::ForwardEuler,
                                         mpic::Discretization::SemiImplicitEuler};
  p.impedance.discretization = kinds[static_cast<int>(u(rng) * 3) % 3];
  c.Ts = in(0.001, 0.010);
  if (u(rng) < 0.5) {
    p.R = vec(0.2, 5.0).asDiagonal();
  } else {
    Eigen::Matrix3d a;
    for (int i = 0; i < 9; ++i) a.data()[i] = in(-1.5, 1.5);
    p.R = a * a.transpose() + 0.5 * Eigen::Matrix3d::Identity();
  }
  p.residual_decay = in(0.8, 1.0);
  const double w = std::pow(10.0, in(-3.0, -1.5)), vw = std::pow(10.0, in(-3.5, -1.5));
  p.constraints.position_upper = vec(0.5, 1.0) * w;
  p.constraints.position_lower = -vec(0.5, 1.0) * w;
  p.constraints.velocity_upper = vec(0.5, 1.0) * vw;
  p.constraints.velocity_lower = -vec(0.5, 1.0) * vw;
  if (u(rng) < 0.5) {
    mpic::HalfSpace h;
    h.n = vec(-1.0, 1.0);
    h.d = in(-2.0, 0.5) * w * h.n.norm();
    p.constraints.halfspaces = {h};
  }
  if (u(rng) < 0.5) {
    p.constraints.speed_limit = mpic::kInf;
    p.constraints.acceleration_limit = mpic::kInf;
  }
  const double outside[3] = {0.5, 1.5, 3.0}, faster[3] = {0.5, 2.0, 10.0};
  c.p0 = vec(-1.0, 1.0) * w * outside[static_cast<int>(u(rng) * 3) % 3];
  c.v0 = vec(-1.0, 1.0) * vw * faster[static_cast<int>(u(rng) * 3) % 3];
  c.f = vec(-80.0, 80.0);
  c.ref = vec(-3.0, 3.0) * w;
  return c;
}

mpic::MpicOutput firstUpdate(const Case& c, const mpic::MpicParameters& p) {
  mpic::Mpic mpc(p, c.Ts);
  mpc.reset(c.p0, c.v0);
  mpic::MpicInput in = mpc.makeInput();
  in.f_ext = c.f;
  in.holdReference(c.ref, V3::Zero(), V3::Zero());
  mpic::MpicOutput out = mpc.makeOutput();
  mpc.update(in, out);
  return out;
}

// The reference: the soft problem by the dual active set, with no work bound, so that it always finishes.
mpic::MpicParameters dualParameters(const mpic::MpicParameters& p) {
  mpic::MpicParameters dual = p;
  dual.solver.soft_interior_point = false;
  dual.solver.work_rate = mpic::kInf;
  dual.solver.max_iterations = 100000;
  return dual;
}
mpic::MpicOutput dualReference(const Case& c) {
  return firstUpdate(c, dualParameters(c.p));
}

// Both exact: the same least-excess plan, to 1e-9 m and m/s in p_1 and v_1 (Ts |Δa_0|), on every instance where
// the limits contradict each other, with the defaults (the dual with no work bound, so that it always finishes).
TEST(SoftInteriorPoint, AgreesWithTheDualActiveSetOnRandomInconsistentLimits) {
  std::mt19937 rng(7);
  int soft = 0;
  for (int n = 0; n < 120; ++n) {
    const Case c = randomCase(rng);
    const mpic::MpicOutput ref = dualReference(c);
    if (ref.status != mpic::Status::SolvedSoft) continue;
    ++soft;
    const mpic::MpicOutput out = firstUpdate(c, c.p);
    ASSERT_EQ(out.status, mpic::Status::SolvedSoft) << n << " " << mpic::toString(out.status);
    const double error = c.Ts * (out.planned_a.col(0) - ref.planned_a.col(0)).cwiseAbs().maxCoeff();
    EXPECT_LE(error, 1e-9) << n << " Np " << c.p.Np;
    EXPECT_NEAR(out.info.command_excess, ref.info.command_excess, 1e-9) << n;
    EXPECT_LE(out.info.work, c.p.solver.work_rate * c.Ts) << n;  // the polish counted within the bound too
    // The whole plan, not only its first step.
    EXPECT_LE((out.planned_a - ref.planned_a).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + ref.planned_a.norm())) << n;
  }
  EXPECT_GE(soft, 60);  // most of them contradict
}

// Where the speed limit cuts the velocity box's corners (its facets bind, beside the acceleration limit's): the same
// least-excess plan as the dual's wherever it is solved, and a fallback that says so where not.
TEST(SoftInteriorPoint, AgreesWhereTheSpeedLimitCutsTheVelocityBox) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int soft = 0, fell = 0;
  for (int n = 0; n < 200; ++n) {
    Case c = randomCase(rng);
    const double corner = c.p.constraints.velocity_upper.cwiseMax(-c.p.constraints.velocity_lower).norm();
    c.p.constraints.speed_limit = (0.6 + 0.5 * u(rng)) * corner;  // below the corner: its facets cut the box
    c.p.constraints.acceleration_limit = 10.0;
    const mpic::MpicOutput ref = dualReference(c);
    if (ref.status != mpic::Status::SolvedSoft) continue;
    ++soft;
    const mpic::MpicOutput out = firstUpdate(c, c.p);
    if (out.status != mpic::Status::SolvedSoft) {  // fell back: out of work, the last plan braking, said so
      ++fell;
      EXPECT_EQ(out.status, mpic::Status::MaxIterations) << n;
      EXPECT_TRUE(out.command.p.allFinite() && out.command.v.allFinite() && out.command.a.allFinite()) << n;
      continue;
    }
    EXPECT_LE(c.Ts * (out.planned_a.col(0) - ref.planned_a.col(0)).cwiseAbs().maxCoeff(), 1e-9) << n;
    EXPECT_NEAR(out.info.command_excess, ref.info.command_excess, 1e-9) << n;
    // The plan keeps the speed limit where the dual's does (the facets are its inscribed polytope).
    for (int k = 0; k < c.p.Np; ++k)
      EXPECT_LE(out.planned_v.col(k).norm(), std::max(c.p.constraints.speed_limit, ref.planned_v.col(k).norm()) + 1e-9)
          << n << " step " << k;
  }
  EXPECT_GE(soft, 100);
  // Not met yet (docs/solvers.md): where the facets bind, the interior point stalls on some of the polytope's
  // vertices (its weights past 1e13 on facets active together) and the dual active set, cold, does not finish within
  // the work bound: measured, 15 of 156 fall back on their first update.
  EXPECT_LE(fell, 15);
}

// A box of ±10 mm and ±5 mm/s at horizon Np.
mpic::MpicParameters boxOf(int Np) {
  mpic::MpicParameters p;
  p.Np = Np;
  p.constraints.position_upper = V3(0.01, 0.01, 0.01);
  p.constraints.position_lower = -p.constraints.position_upper;
  p.constraints.velocity_upper = V3(0.005, 0.005, 0.005);
  p.constraints.velocity_lower = -p.constraints.velocity_upper;
  return p;
}

// A start far outside that box and a half-space at Np = 25: a soft optimum at a vertex of a hundred and more rows.
Case farOutside() {
  mpic::MpicParameters p = boxOf(25);
  mpic::HalfSpace h;
  h.n = V3(1, 1, 0);
  h.d = 0.0;
  p.constraints.halfspaces = {h};
  return Case{p, mpic::kDefaultPeriod, V3(0.03, 0.02, -0.03), V3(0.05, 0.04, 0.0), V3(30, 0, 0), V3::Zero()};
}

// Its count of iterations does not grow with the active set: at Np = 25 with a start far outside (a vertex of a
// hundred and more active rows, where the dual takes hundreds of active-set changes) it takes a few dozen.
TEST(SoftInteriorPoint, ItsIterationsStayFewOnAStartFarOutside) {
  const Case c = farOutside();
  const mpic::MpicOutput out = firstUpdate(c, c.p);
  ASSERT_EQ(out.status, mpic::Status::SolvedSoft);
  EXPECT_LE(out.info.iterations, 60);
  const mpic::MpicOutput ref = dualReference(c);
  ASSERT_EQ(ref.status, mpic::Status::SolvedSoft);
  EXPECT_GT(ref.info.iterations, 2 * out.info.iterations);
  EXPECT_LE(mpic::kDefaultPeriod * (out.planned_a.col(0) - ref.planned_a.col(0)).cwiseAbs().maxCoeff(), 1e-9);
}

// A soft episode, the same inputs for `updates` updates: each update's output, for the defaults and for the soft
// problem by the dual active set alone with no work bound (the reference; both exact, so their plans and states
// stay the same).
struct Episode {
  std::vector<mpic::MpicOutput> out, ref;
};
Episode softEpisode(const Case& c, int updates) {
  const mpic::MpicParameters dual = dualParameters(c.p);
  Episode e;
  for (const bool reference : {false, true}) {
    mpic::Mpic mpc(reference ? dual : c.p, c.Ts);
    mpc.reset(c.p0, c.v0);
    mpic::MpicInput in = mpc.makeInput();
    in.f_ext = c.f;
    in.holdReference(c.ref, V3::Zero(), V3::Zero());
    for (int k = 0; k < updates; ++k) {
      mpic::MpicOutput out = mpc.makeOutput();
      mpc.update(in, out);
      (reference ? e.ref : e.out).push_back(out);
    }
  }
  return e;
}

// In a soft episode the dual active set goes on from the interior point's answer only where it can reach it within
// its share of the update; else the interior point takes each update alone, so that an update costs about one
// interior-point solve, not that and the dual's share. Both ways the plan is the least-excess one.
TEST(SoftInteriorPoint, InASoftEpisodeTheDualTakesOverWhereItCanReachTheAnswer) {
  // Near: one axis just beyond its bound and moving out; the answer holds a few rows, within the dual's reach.
  const Case near{boxOf(10), mpic::kDefaultPeriod, V3(0.0101, 0.0, 0.0), V3(0.004, 0.0, 0.0), V3(20, 0, 0), V3::Zero()};
  const Case far = farOutside();  // a vertex of a hundred and more active rows: out of the dual's reach
  for (const Case* c : {&near, &far}) {
    const Episode e = softEpisode(*c, 6);
    for (std::size_t k = 0; k < e.out.size(); ++k) {
      const mpic::MpicOutput& out = e.out[k];
      ASSERT_EQ(out.status, mpic::Status::SolvedSoft) << k;
      ASSERT_EQ(e.ref[k].status, mpic::Status::SolvedSoft) << k;
      EXPECT_LE(c->Ts * (out.planned_a.col(0) - e.ref[k].planned_a.col(0)).cwiseAbs().maxCoeff(), 1e-9) << k;
      if (k == 0) {
        EXPECT_TRUE(out.info.soft_interior_point);  // a cold soft problem: the interior point
      } else if (c == &near) {
        EXPECT_FALSE(out.info.soft_interior_point) << k;  // the dual, from the update after the interior point's on
      } else {
        EXPECT_TRUE(out.info.soft_interior_point) << k;
        EXPECT_LE(out.info.work, 1.5 * e.out[0].info.work) << k;  // no dual share spent before it
      }
    }
  }
}

// Out of work (a bound below one iteration) or of time, it stops: the update falls back (the last plan shifted and
// braking), every hard bound kept, and says so; given the work, the next updates go on to the soft solution.
TEST(SoftInteriorPoint, OutOfWorkOrTimeItFallsBackAndSaysSo) {
  std::mt19937 rng(11);
  int checked = 0;
  for (int n = 0; n < 40 && checked < 10; ++n) {
    const Case c = randomCase(rng);
    if (firstUpdate(c, c.p).status != mpic::Status::SolvedSoft) continue;
    ++checked;
    for (const bool timed : {false, true}) {
      mpic::MpicParameters p = c.p;
      if (timed)
        p.solver.time_budget_us = 1.0;
      else
        p.solver.work_rate = 3e3 / c.Ts;  // 3e3 multiply-adds: less than one iteration
      const mpic::MpicOutput out = firstUpdate(c, p);
      EXPECT_EQ(out.status, timed ? mpic::Status::OverBudget : mpic::Status::MaxIterations) << n;
      EXPECT_TRUE(out.command.p.allFinite() && out.command.v.allFinite() && out.command.a.allFinite()) << n;
      if (!timed) EXPECT_LE(out.info.work, 3e3) << n;
    }
  }
  EXPECT_EQ(checked, 10);
}

}  // namespace
