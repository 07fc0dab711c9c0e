// The structured interior point of the split axes (src/axis_ipm.cpp): on random axis problems against the dual
// active set on the same condensed QP built densely here; in the MPIC against the dual backend cycle by cycle on
// the stream; on infeasible sets (the backend decides); under a time budget. And the dual's Givens rotations on
// rows small enough that a² + b² underflows, and on a hot start broken by rounding.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <mpic/mpic.hpp>
#include <random>
#include <vector>

#include "axis_ipm.hpp"
#include "qp_solver.hpp"
#include "step_cost.hpp"
#include "stream.hpp"

namespace {

using V3 = Eigen::Vector3d;
using mpic_test::Lockstep;
using mpic_test::streamInput;
using mpic_test::streamParameters;

constexpr double kInf = std::numeric_limits<double>::infinity();

// One random axis problem, as the interior point takes it (model, rows, r0, bounds) and as a dense condensed QP
// in Δu (H = Tᵀ W T, g = Tᵀ W r0, A Δu = the rows on the zero-start prediction), built here from the model alone.
struct AxisCase {
  int N = 0;
  double Ts = 0.0, beta = 0.0, kappa = 0.0, delta = 0.0;
  Eigen::VectorXd w, r0, lo, hi;
  std::vector<mpic::AxisInteriorPoint::Row> rows;
  Eigen::MatrixXd H, A;
  Eigen::VectorXd g;

  // Residuals ρ (zero-start) and row values of a Δu.
  void evaluate(const Eigen::VectorXd& du, Eigen::VectorXd& rho, Eigen::VectorXd& values) const {
    double u = 0.0, p = 0.0, v = 0.0;
    rho.resize(N);
    values.resize(static_cast<int>(rows.size()));
    std::size_t j = 0;
    for (int k = 0; k < N; ++k) {
      u += du[k];
      rho[k] = u + kappa * p + delta * v;
      p += Ts * v + beta * u;
      v += Ts * u;
      for (; j < rows.size() && rows[j].step == k + 1; ++j)
        values[static_cast<int>(j)] = rows[j].cp * p + rows[j].cv * v;
    }
  }
  double cost(const Eigen::VectorXd& du) const {  // ½ Σ w (ρ + r0)²
    Eigen::VectorXd rho, values;
    evaluate(du, rho, values);
    return 0.5 * (rho + r0).cwiseAbs2().dot(w);
  }
  double violation(const Eigen::VectorXd& du) const {
    Eigen::VectorXd rho, values;
    evaluate(du, rho, values);
    return std::max((lo - values).maxCoeff(), (values - hi).maxCoeff());
  }
  void build() {
    const int m = static_cast<int>(rows.size());
    Eigen::MatrixXd T(N, N);
    A.resize(m, N);
    Eigen::VectorXd e = Eigen::VectorXd::Zero(N), rho, values;
    for (int l = 0; l < N; ++l) {
      e.setZero();
      e[l] = 1.0;
      evaluate(e, rho, values);
      T.col(l) = rho;
      A.col(l) = values;
    }
    H = T.transpose() * w.asDiagonal() * T;
    g = T.transpose() * w.asDiagonal() * r0;
  }
};

AxisCase randomCase(std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  AxisCase c;
  c.N = 2 + static_cast<int>(U(rng) * 58);
  c.Ts = std::vector<double>{0.002, 0.005, 0.01}[static_cast<int>(U(rng) * 3)];
  c.beta = std::vector<double>{c.Ts * c.Ts / 2, 0.0, c.Ts * c.Ts}[static_cast<int>(U(rng) * 3)];  // zoh, Euler, semi
  const double M = 1.0 + 9.0 * U(rng);
  c.kappa = (10.0 + 990.0 * U(rng)) / M;
  c.delta = (5.0 + 145.0 * U(rng)) / M;
  const double decay = 0.8 + 0.2 * U(rng), R = 0.2 + 4.8 * U(rng);
  c.w.resize(c.N);
  for (int k = 0; k < c.N; ++k) c.w[k] = R * std::pow(decay, k);
  c.r0 = Eigen::VectorXd::NullaryExpr(c.N, [&] { return -40.0 + 80.0 * U(rng); });
  const double wp = U(rng) < 0.5 ? 1e-3 : 1e-2;
  for (int k = 1; k <= c.N; ++k) {
    c.rows.push_back({k, 1.0, U(rng) < 0.2 ? 0.05 * U(rng) : 0.0});  // position (with a braking term at times)
    c.rows.push_back({k, 0.0, 1.0});                                 // velocity
  }
  const int m = static_cast<int>(c.rows.size());
  c.lo.resize(m);
  c.hi.resize(m);
  for (int j = 0; j < m; ++j) {
    const double width = c.rows[j].cp != 0.0 ? wp : 2.0 * wp;
    c.lo[j] = U(rng) < 0.1 ? -kInf : -width * (0.5 + 0.5 * U(rng));
    c.hi[j] = U(rng) < 0.1 ? kInf : width * (0.5 + 0.5 * U(rng));
  }
  if (U(rng) < 0.25) {  // infeasible: the position must rise by wp/2 from step 2 on at a speed of at most 1 µm/s
    for (int j = 0; j < m; ++j) {
      if (c.rows[j].step < 2) continue;
      if (c.rows[j].cp != 0.0)
        c.lo[j] = 0.5 * wp, c.hi[j] = kInf;
      else
        c.hi[j] = 1e-6;
    }
  }
  c.build();
  return c;
}

// The interior point's solution against the dual's on the same QP: the first input to 1e-6 relative (the
// issue's criterion for u0), the cost to 1e-9 relative, every row within 1e-9; an infeasible set never solved.
TEST(AxisInteriorPoint, MatchesTheDualActiveSetOnRandomAxisProblems) {
  std::mt19937 rng(7);
  int solved = 0, infeasible = 0, active = 0;
  std::vector<int> iterations;
  for (int trial = 0; trial < 300; ++trial) {
    const AxisCase c = randomCase(rng);
    mpic::AxisInteriorPoint ip(c.N, c.rows);
    ip.setModel(c.Ts, c.beta, c.kappa, c.delta, c.w);
    mpic::SolverParameters settings;
    const Eigen::VectorXd free_lo = Eigen::VectorXd::Constant(c.N, -kInf), free_hi = -free_lo;
    auto dual = mpic::makeDualActiveSet(c.H, c.A, settings, nullptr);
    Eigen::VectorXd x_dual = Eigen::VectorXd::Zero(c.N), x_ip = Eigen::VectorXd::Zero(c.N);
    const mpic::QpResult d = dual->solve(c.g, free_lo, free_hi, c.lo, c.hi, x_dual, kInf, 10000);
    const mpic::QpResult r = ip.solve(c.r0, c.lo, c.hi, x_ip, kInf, 60);
    if (d.outcome == mpic::QpOutcome::Infeasible) {
      ++infeasible;
      EXPECT_NE(r.outcome, mpic::QpOutcome::Solved) << trial;
      continue;
    }
    ASSERT_EQ(d.outcome, mpic::QpOutcome::Solved) << trial;
    ASSERT_EQ(r.outcome, mpic::QpOutcome::Solved) << trial;
    ++solved;
    active += d.iterations > 0;
    EXPECT_LE(c.violation(x_ip), 1e-9) << trial;
    const double u0 = x_dual[0];
    EXPECT_NEAR(x_ip[0], u0, 1e-6 * (1.0 + std::abs(u0))) << trial;
    EXPECT_NEAR(c.cost(x_ip), c.cost(x_dual), 1e-9 * (1.0 + c.cost(x_dual))) << trial;
    iterations.push_back(r.iterations);
  }
  // Nearly constant work: the median solve takes at most 25 iterations (the hardest here: 48, where the dual
  // made 108 active-set changes).
  std::nth_element(iterations.begin(), iterations.begin() + iterations.size() / 2, iterations.end());
  EXPECT_LE(iterations[iterations.size() / 2], 25);
  EXPECT_GT(solved, 100);
  EXPECT_GT(infeasible, 10);
  EXPECT_GT(active, 100);
}

// Warm solves screen out the farther side of each two-sided row (from the last solution moved one step). r0 moved
// by up to ±60 each solve: the screened solution mostly breaks a side left out (219 of 264 solves), and the solve
// goes again with every side. Every answer against the dual's on the same QP, as above; out of iterations (the
// screened solve's and the full one's together over 60: the MPIC's backend then takes the axis) in 1.
TEST(AxisInteriorPoint, WarmSolvesWithSidesScreenedOutMatchTheDual) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int solved = 0, failed = 0, misses = 0;
  for (int trial = 0; trial < 40; ++trial) {
    AxisCase c = randomCase(rng);
    mpic::AxisInteriorPoint ip(c.N, c.rows);
    ip.setModel(c.Ts, c.beta, c.kappa, c.delta, c.w);
    mpic::SolverParameters settings;
    const Eigen::VectorXd free_lo = Eigen::VectorXd::Constant(c.N, -kInf), free_hi = -free_lo;
    for (int solve = 0; solve < 8; ++solve) {
      if (solve > 0) c.r0 += Eigen::VectorXd::NullaryExpr(c.N, [&] { return -60.0 + 120.0 * U(rng); });
      c.build();
      auto dual = mpic::makeDualActiveSet(c.H, c.A, settings, nullptr);
      Eigen::VectorXd x_dual = Eigen::VectorXd::Zero(c.N), x_ip = Eigen::VectorXd::Zero(c.N);
      const mpic::QpResult d = dual->solve(c.g, free_lo, free_hi, c.lo, c.hi, x_dual, kInf, 10000);
      const mpic::QpResult r = ip.solve(c.r0, c.lo, c.hi, x_ip, kInf, 60);
      if (d.outcome != mpic::QpOutcome::Solved) {
        EXPECT_NE(r.outcome, mpic::QpOutcome::Solved) << trial << " " << solve;
        continue;
      }
      if (r.outcome == mpic::QpOutcome::Failed) {  // out of iterations: in the MPIC the backend takes the axis
        ++failed;
        continue;
      }
      ASSERT_EQ(r.outcome, mpic::QpOutcome::Solved) << trial << " " << solve;
      ++solved;
      EXPECT_LE(c.violation(x_ip), 1e-9) << trial << " " << solve;
      EXPECT_NEAR(x_ip[0], x_dual[0], 1e-6 * (1.0 + std::abs(x_dual[0]))) << trial << " " << solve;
      EXPECT_NEAR(c.cost(x_ip), c.cost(x_dual), 1e-9 * (1.0 + c.cost(x_dual))) << trial << " " << solve;
    }
    misses += ip.screenMisses();
  }
  EXPECT_GT(solved, 150);
  EXPECT_GT(misses, 20) << solved;
  EXPECT_LT(failed, solved / 20) << misses;
}

// max_iterations bounds the dual's active-set changes, the drops of its hot start included: a kept set that is all
// wrong (here: every row freed by a linear term whose unconstrained optimum is strictly inside) is not dropped past
// the limit, and the next solve goes on from where it stopped to the same answer as a fresh solver's.
TEST(Dual, HotStartDropsCountAgainstMaxIterations) {
  std::mt19937 rng(11);
  int capped = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const AxisCase c = randomCase(rng);
    if (!(c.lo.array() < 0.0).all() || !(c.hi.array() > 0.0).all()) continue;  // x = 0 strictly inside
    mpic::SolverParameters settings;
    const Eigen::VectorXd free_lo = Eigen::VectorXd::Constant(c.N, -kInf), free_hi = -free_lo;
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(c.N);
    auto dual = mpic::makeDualActiveSet(c.H, c.A, settings, nullptr);
    Eigen::VectorXd x = zero;
    const mpic::QpResult first = dual->solve(c.g, free_lo, free_hi, c.lo, c.hi, x, kInf, 10000);
    if (first.outcome != mpic::QpOutcome::Solved || first.iterations < 2) continue;
    const double tol = 1e-10 * (1.0 + x.cwiseAbs().maxCoeff());  // the exact step from x: its rounding
    // g = 0: the optimum is x = 0, no row active; the kept set has rows to drop.
    const mpic::QpResult one = dual->solve(zero, free_lo, free_hi, c.lo, c.hi, x, kInf, 1);
    if (one.outcome == mpic::QpOutcome::Solved) {
      EXPECT_LT(x.cwiseAbs().maxCoeff(), tol) << trial;  // at most one row was kept
      continue;
    }
    ASSERT_EQ(one.outcome, mpic::QpOutcome::MaxIterations) << trial;
    ++capped;
    const mpic::QpResult rest = dual->solve(zero, free_lo, free_hi, c.lo, c.hi, x, kInf, 10000);
    ASSERT_EQ(rest.outcome, mpic::QpOutcome::Solved) << trial;
    EXPECT_LT(x.cwiseAbs().maxCoeff(), tol) << trial;
  }
  EXPECT_GT(capped, 20);
}

// Under a time limit: one too short for any iteration stops the solve before its first (over_budget, du left as it
// was); the next solve, with time enough, starts from that iterate and solves the same problem as an untimed one.
// And a preempted iteration does not keep it refused.
TEST(AxisInteriorPoint, ResumesAfterALimitTooShortForAnIteration) {
  std::mt19937 rng(11);
  AxisCase c = randomCase(rng);
  while (true) {  // a feasible case with active rows
    mpic::AxisInteriorPoint probe(c.N, c.rows);
    probe.setModel(c.Ts, c.beta, c.kappa, c.delta, c.w);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(c.N);
    const mpic::QpResult r = probe.solve(c.r0, c.lo, c.hi, x, kInf, 60);
    if (r.outcome == mpic::QpOutcome::Solved && r.iterations > 3) break;
    c = randomCase(rng);
  }
  mpic::AxisInteriorPoint ip(c.N, c.rows), untimed(c.N, c.rows);
  ip.setModel(c.Ts, c.beta, c.kappa, c.delta, c.w);
  untimed.setModel(c.Ts, c.beta, c.kappa, c.delta, c.w);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(c.N, 7.0), reference = Eigen::VectorXd::Zero(c.N);
  const mpic::QpResult stopped = ip.solve(c.r0, c.lo, c.hi, x, 1e-12, 60);
  EXPECT_EQ(stopped.outcome, mpic::QpOutcome::OverBudget);
  EXPECT_EQ(stopped.iterations, 0);
  EXPECT_EQ(x, Eigen::VectorXd::Constant(c.N, 7.0));
  ASSERT_EQ(untimed.solve(c.r0, c.lo, c.hi, reference, kInf, 60).outcome, mpic::QpOutcome::Solved);
  const mpic::QpResult resumed = ip.solve(c.r0, c.lo, c.hi, x, 1.0, 60);
  ASSERT_EQ(resumed.outcome, mpic::QpOutcome::Solved);
  EXPECT_NEAR(x[0], reference[0], 1e-6 * (1.0 + std::abs(reference[0])));
  EXPECT_LE(c.violation(x), 1e-9);

  // One preempted iteration (a second per unit of work, recorded as the last one measured): the next iteration
  // is refused on it once, and the solve after that runs again. Before the refusal replaced the outlier, every
  // later solve was refused, for ever: a refused iteration is never run, so nothing new was measured.
  ip.iterationCost().record(1.0);
  EXPECT_EQ(ip.solve(c.r0, c.lo, c.hi, x, 1.0, 60).outcome, mpic::QpOutcome::OverBudget);
  EXPECT_EQ(ip.solve(c.r0, c.lo, c.hi, x, 1.0, 60).outcome, mpic::QpOutcome::Solved);
}

// The budget's estimate of a step (step_cost.hpp, the dual's and the interior point's): the largest rate of the
// last steps, so one preempted step raises it; a step refused on it puts the window's median in the largest's
// place. Before that, one preempted interior-point iteration at Np = 200 under a 500 µs budget refused every later
// iteration (none ran to be measured): 2870 of 4000 stream cycles over budget with no iteration at all. And the
// update's tail after its solves, which nothing refuses: a preempted one is capped.
TEST(StepCost, OnePreemptedStepDoesNotRefuseEveryLaterStep) {
  mpic::StepCost c;
  c.fill(1e-8);
  for (int i = 0; i < 40; ++i) c.record(1e-8 * (1.0 + 0.05 * (i % 3)));
  EXPECT_DOUBLE_EQ(c.rate, 1.1e-8);
  c.record(1e-5);  // preempted: 1000 times the others
  EXPECT_DOUBLE_EQ(c.rate, 1e-5);
  c.refused();
  EXPECT_DOUBLE_EQ(c.rate, 1.1e-8);  // the next largest: the preempted step forgotten
  // A window of similar rates: refusal keeps it near them (the median in the largest's place).
  mpic::StepCost d;
  d.fill(2e-8);
  d.record(3e-8);
  d.refused();
  EXPECT_DOUBLE_EQ(d.rate, 2e-8);
  // Forgotten after a window of steps without a refusal too.
  mpic::StepCost e;
  e.fill(1e-8);
  e.record(1e-5);
  for (int i = 0; i < mpic::kStepWindow - 1; ++i) e.record(1e-8);
  EXPECT_DOUBLE_EQ(e.rate, 1e-5);
  e.record(1e-8);
  EXPECT_DOUBLE_EQ(e.rate, 1e-8);
  // A cost nothing refuses (the update's tail after its solves): the first measurement fills the window, and a
  // preempted one counts as at most `cap` times the median.
  mpic::StepCost tail;
  tail.recordCapped(2e-6, 4.0);
  EXPECT_DOUBLE_EQ(tail.rate, 2e-6);
  for (int i = 0; i < 10; ++i) tail.recordCapped(3e-6, 4.0);
  EXPECT_DOUBLE_EQ(tail.rate, 3e-6);
  tail.recordCapped(5e-3, 4.0);  // preempted
  EXPECT_DOUBLE_EQ(tail.rate, 8e-6);
  tail.recordCapped(6e-6, 4.0);  // a real change (twice the others) is taken as it is
  EXPECT_DOUBLE_EQ(tail.rate, 8e-6);
  for (int i = 0; i < mpic::kStepWindow; ++i) tail.recordCapped(6e-6, 4.0);
  EXPECT_DOUBLE_EQ(tail.rate, 6e-6);
}

// In the MPIC: the interior point (from Np = 1 on) and the dual backend alone, fed the same inputs and the same
// state every cycle (correct()), give the same status, the same first input to 1e-6 relative and commands within
// every bound.
class InteriorPointStream : public ::testing::TestWithParam<int> {};

// The interior point from Np = 1 on, first on every axis (a), and the dual backend alone (b), in lockstep.
Lockstep interiorPointAndDual(mpic::MpicParameters p) {
  mpic::MpicParameters ip = p;
  ip.solver.interior_point_horizon = 1;
  ip.solver.interior_point_after = 0;
  p.solver.interior_point_horizon = 0;
  return Lockstep(ip, p);
}

TEST_P(InteriorPointStream, SameCommandsAsTheDualEveryCycle) {
  Lockstep run = interiorPointAndDual(streamParameters(GetParam(), true));
  const mpic::MpicOutput &ip_out = run.a_out, &dual_out = run.b_out;
  run.reset(V3::Zero());
  mpic::MpicInput in = run.a.makeInput();
  int used = 0;
  for (int k = 0; k < 1500; ++k) {
    streamInput(k, run.a.period(), in);
    run.update(in);
    ASSERT_EQ(ip_out.status, dual_out.status) << k;
    ASSERT_LE(ip_out.info.command_excess, 1e-9) << k;
    ASSERT_LE(ip_out.info.plan_excess, 1e-9) << k;
    const V3 a = dual_out.command.a;
    ASSERT_LT((ip_out.command.a - a).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + a.cwiseAbs().maxCoeff())) << k;
    ASSERT_EQ(dual_out.info.interior_point_axes, 0) << k;
    if (ip_out.info.interior_point_axes > 0) {
      ASSERT_TRUE(ip_out.info.split_axes) << k;
      ++used;
    }
    run.follow(dual_out);
  }
  EXPECT_GT(used, 500);
}

INSTANTIATE_TEST_SUITE_P(Horizons, InteriorPointStream, ::testing::Values(10, 60),
                         [](const auto& info) { return "Np" + std::to_string(info.param); });

// The defaults at Np = 100 (from interior_point_horizon on, below interior_point_first_horizon): the dual first on
// each axis, the interior point taking over an axis the dual cannot settle in interior_point_after changes and
// holding it. Against the dual alone in lockstep: the same status and first input every cycle, every bound kept;
// and both ways of solving used: the x axis pressed into its bound by the interior point, cycles of the dual alone
// (the y axis at its speed cap is a vertex the dual keeps in no change).
TEST(InteriorPoint, HoldsAnAxisTheDualCannotSettle) {
  mpic::MpicParameters p = streamParameters(100, false);
  mpic::MpicParameters dual = p;
  dual.solver.interior_point_horizon = 0;
  Lockstep run(p, dual);
  run.reset(V3::Zero());
  mpic::MpicInput in = run.a.makeInput();
  int held = 0, dual_only = 0;
  for (int k = 0; k < 1500; ++k) {
    streamInput(k, run.a.period(), in);
    run.update(in);
    ASSERT_EQ(run.a_out.status, run.b_out.status) << k;
    ASSERT_LE(run.a_out.info.command_excess, 1e-9) << k;
    ASSERT_LE(run.a_out.info.plan_excess, 1e-9) << k;
    const V3 a = run.b_out.command.a;
    ASSERT_LT((run.a_out.command.a - a).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + a.cwiseAbs().maxCoeff())) << k;
    if (run.a_out.status == mpic::Status::Solved) {
      ASSERT_TRUE(run.a_out.info.split_axes) << k;
      held += run.a_out.info.interior_point_axes > 0;
      dual_only += run.a_out.info.interior_point_axes == 0;
    }
    run.follow(run.b_out);
  }
  EXPECT_GT(held, 200);
  EXPECT_GT(dual_only, 200);
}

// Started 2 cm outside the x bounds: the interior point cannot solve the axis, the backend finds it infeasible
// and the soft problem gives the same least excess as the dual alone.
TEST(InteriorPoint, InfeasibleAxisGoesToTheBackend) {
  mpic::MpicParameters p = streamParameters(10, true);
  p.constraints.position_upper = V3(-0.02, 0.01, mpic::kInf);
  p.constraints.position_lower = V3(-0.03, -0.01, -mpic::kInf);
  Lockstep run = interiorPointAndDual(p);
  const mpic::MpicOutput &ip_out = run.a_out, &dual_out = run.b_out;
  run.reset(V3::Zero(), V3(0.1, 0, 0));
  mpic::MpicInput in = run.a.makeInput();
  int soft = 0;
  for (int k = 0; k < 400; ++k) {
    streamInput(k, run.a.period(), in);
    run.update(in);
    ASSERT_EQ(ip_out.status, dual_out.status) << k;
    ASSERT_NEAR(ip_out.info.command_excess, dual_out.info.command_excess, 1e-9) << k;
    soft += ip_out.status == mpic::Status::SolvedSoft;
    run.follow(dual_out);
  }
  EXPECT_GT(soft, 10);
}

// A budget far below one interior-point solve at Np = 200: the update stops it and sends the shifted previous
// plan, within every bound, status over_budget; never a non-finite command.
TEST(InteriorPoint, TimeBudgetStopsItWithinTheBounds) {
  mpic::MpicParameters p = streamParameters(200, true);
  p.solver.time_budget_us = 20.0;
  mpic::Mpic mpc(p);
  mpc.reset(V3::Zero());
  mpic::MpicInput in = mpc.makeInput();
  mpic::MpicOutput out = mpc.makeOutput();
  int over = 0;
  for (int k = 0; k < 300; ++k) {
    streamInput(k, mpc.period(), in);
    mpc.update(in, out);
    ASSERT_TRUE(out.command.a.allFinite() && out.command.p.allFinite()) << k;
    ASSERT_LE(out.info.command_excess, 1e-9) << k;
    over += out.status == mpic::Status::OverBudget;
  }
  EXPECT_GT(over, 0);
}

// Np = 200 with the dual capped at 4 iterations per axis before the interior point: its kept active set grows
// to ~175 of 200 rows, nearly dependent, and the Givens rotations of its factor updates meet entries of 1e-170,
// where a² + b² underflows. That had turned J into NaN at cycle 1949 (a NaN plan reported as solved on every later
// cycle, each then sent to the coupled QP); now every cycle is decided by the split, with finite plans.
TEST(Dual, NearlyDependentActiveSetStaysFinite) {
  mpic::MpicParameters p = streamParameters(200, true);
  p.solver.interior_point_after = 4;
  p.solver.interior_point_first_horizon = 1000;  // the dual tried on every axis every cycle, as when it was found
  p.solver.interior_point_probe = 1;
  mpic::Mpic mpc(p);
  mpc.reset(V3::Zero());
  mpic::MpicInput in = mpc.makeInput();
  mpic::MpicOutput out = mpc.makeOutput();
  for (int k = 0; k < 2100; ++k) {
    streamInput(k, mpc.period(), in);
    mpc.update(in, out);
    ASSERT_TRUE(out.planned_a.allFinite()) << k;
    ASSERT_TRUE(out.info.solver_skipped || out.info.split_axes) << k;
    ASSERT_LE(out.info.command_excess, 1e-9) << k;
  }
}

// Np = 200 without the norm limits and the dual capped at 2 iterations per axis: at cycle 1571 the settle on the kept
// active set gave a point at ±inf, whose row values the dual took for a violation no step could fix and called the
// axis infeasible. The update then sent the stream to the soft problem (1001 iterations, 0.7 s, max_iterations and
// the fallback) and did so again at cycle 1804. A broken point now restarts the solve from the unconstrained
// optimum: every cycle is decided by the split, solved.
TEST(Dual, BrokenHotStartIsNotCalledInfeasible) {
  mpic::MpicParameters p = streamParameters(200, false);
  p.solver.interior_point_after = 2;
  p.solver.interior_point_first_horizon = 1000;  // as when it was found
  p.solver.interior_point_probe = 1;
  mpic::Mpic mpc(p);
  mpc.reset(V3::Zero());
  mpic::MpicInput in = mpc.makeInput();
  mpic::MpicOutput out = mpc.makeOutput();
  for (int k = 0; k < 1900; ++k) {
    streamInput(k, mpc.period(), in);
    mpc.update(in, out);
    ASSERT_TRUE(out.info.solver_skipped || out.info.split_axes) << k << " " << mpic::toString(out.status);
    ASSERT_TRUE(out.status == mpic::Status::Solved || out.status == mpic::Status::SolvedUnconstrained) << k;
    ASSERT_LE(out.info.plan_excess, 1e-9) << k;
  }
}

}  // namespace
