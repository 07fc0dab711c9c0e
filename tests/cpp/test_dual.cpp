// The project's own dual active-set backend against qpOASES, cycle by cycle on closed-loop streams (so its hot
// start, the kept factors and their rebuilds are exercised), with the norm limits on and off, rows of A that turn,
// an impedance ramp that refactors H, infeasible sets and its time and iteration budgets.
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/mpic.hpp>
#include <string>

#include "stream.hpp"

namespace {

using V3 = Eigen::Vector3d;

using mpic_test::streamInput;
using mpic_test::streamParameters;

// Two Mpics, qpOASES and dual, fed the same inputs; the dual one's command is copied into the reference one each
// cycle (correct()), so both solve exactly the same problem and a difference cannot grow through the loop.
// qpOASES (a) and the dual (b) in lockstep, both going on from the dual's command.
struct Pair : mpic_test::Lockstep {
  explicit Pair(mpic::MpicParameters p)
      : Lockstep(withBackend(p, mpic::QpBackend::qpOASES), withBackend(p, mpic::QpBackend::Dual)) {}
  static mpic::MpicParameters withBackend(mpic::MpicParameters p, mpic::QpBackend b) {
    p.solver.backend = b;
    return p;
  }
  // Returns the plans' largest difference relative to the reference plan's size (0 where nothing was solved).
  double step(const mpic::MpicInput& in) {
    update(in);
    EXPECT_EQ(ref_out.status, dual_out.status);
    if (!dual_out.info.used_soft) EXPECT_LE(dual_out.info.command_excess, 1e-9);
    EXPECT_NEAR(dual_out.info.command_excess, ref_out.info.command_excess, 1e-9);
    const double scale = 1.0 + ref_out.planned_a.cwiseAbs().maxCoeff();
    const double diff = (ref_out.planned_a - dual_out.planned_a).cwiseAbs().maxCoeff() / scale;
    follow(dual_out);
    ++cycles;
    solved += dual_out.status == mpic::Status::Solved || dual_out.status == mpic::Status::SolvedSoft;
    return diff;
  }
  mpic::Mpic &ref = a, &dual = b;
  mpic::MpicOutput &ref_out = a_out, &dual_out = b_out;
  int cycles = 0, solved = 0;
};

class DualStream : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(DualStream, SameAnswersAsQpOasesEveryCycle) {
  const auto [Np, norm_limits] = GetParam();
  Pair pair(streamParameters(Np, norm_limits));
  pair.reset(V3::Zero());
  mpic::MpicInput in = pair.ref.makeInput();
  double worst = 0.0;
  const int cycles = Np <= 10 ? 4000 : 1000;
  for (int k = 0; k < cycles; ++k) {
    streamInput(k, pair.ref.period(), in);
    worst = std::max(worst, pair.step(in));
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(pair.solved, cycles / 4) << "the stream must keep rows active";
}

INSTANTIATE_TEST_SUITE_P(Horizons, DualStream,
                         ::testing::Combine(::testing::Values(3, 10, 25), ::testing::Values(true, false)));

// A half-space whose normal turns every cycle (its rows of A rewritten) and an impedance ramp (H refactored) while
// the arm is pushed into them: the kept active set carries over both.
TEST(Dual, TurningHalfSpaceAndImpedanceRamp) {
  mpic::MpicParameters p = streamParameters(10, true);
  p.constraints.halfspaces = {mpic::HalfSpace{V3(1, 0, 0), 0.006}};
  Pair pair(p);
  pair.reset(V3::Zero());
  mpic::MpicInput in = pair.ref.makeInput();
  in.limits.assign(p.constraints);
  double worst = 0.0;
  for (int k = 0; k < 3000; ++k) {
    streamInput(k, pair.ref.period(), in);
    const double a = 0.3 * std::sin(k * 0.004);
    in.limits.halfspace_normals.col(0) = V3(std::cos(a), std::sin(a), 0.0);
    if (k == 500 || k == 1500) {
      mpic::ImpedanceParameters imp = p.impedance;
      imp.K = k == 500 ? V3(50, 50, 50) : p.impedance.K;
      pair.ref.setImpedance(imp, 0.2);
      pair.dual.setImpedance(imp, 0.2);
    }
    worst = std::max(worst, pair.step(in));
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(pair.solved, 500);
}

// Infeasible sets: the hard solve reports it and the soft problem (solved by the same backend) gives the least
// excess the velocity bounds allow, as qpOASES does, on a stream started outside the bounds (the single
// case: test_solver_budget.cpp, with every backend).
TEST(Dual, InfeasibleSetsGiveTheLeastExcess) {
  mpic::MpicParameters q = streamParameters(10, true);
  q.constraints.position_upper = V3(-0.02, 0.01, mpic::kInf);  // the start is 2 cm outside
  q.constraints.position_lower = V3(-0.03, -0.01, -mpic::kInf);
  Pair outside(q);
  outside.reset(V3::Zero(), V3(0.1, 0, 0));
  mpic::MpicInput in2 = outside.ref.makeInput();
  int soft = 0;
  for (int k = 0; k < 400; ++k) {
    streamInput(k, outside.ref.period(), in2);
    outside.update(in2);
    ASSERT_EQ(outside.ref_out.status, outside.dual_out.status) << k;
    soft += outside.dual_out.status == mpic::Status::SolvedSoft;
    ASSERT_NEAR(outside.dual_out.info.command_excess, outside.ref_out.info.command_excess, 1e-9) << k;
    ASSERT_LT((outside.dual_out.command.a - outside.ref_out.command.a).norm(),
              1e-6 * (1.0 + outside.ref_out.command.a.norm()))
        << k;
    outside.follow(outside.dual_out);
  }
  EXPECT_GT(soft, 10);
}

// Out of time or of iterations, the update returns the shifted previous plan completed by braking: every hard
// bound holds and the status says so.
TEST(Dual, BudgetsAreHonouredWithinEveryBound) {
  for (const bool time_budget : {true, false}) {
    mpic::MpicParameters p = streamParameters(50, true);
    p.solver.backend = mpic::QpBackend::Dual;
    if (time_budget)
      p.solver.time_budget_us = 1.0;
    else
      p.solver.max_iterations = 3;
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero());
    mpic::MpicInput in = mpc.makeInput();
    mpic::MpicOutput out = mpc.makeOutput();
    int short_of_budget = 0;
    for (int k = 0; k < 1000; ++k) {
      streamInput(k, mpc.period(), in);
      mpc.update(in, out);
      const bool fallback = out.status == (time_budget ? mpic::Status::OverBudget : mpic::Status::MaxIterations);
      ASSERT_TRUE(mpic::isSolved(out.status) || fallback) << k << " " << mpic::toString(out.status);
      short_of_budget += fallback;
      ASSERT_LE(out.info.command_excess, 1e-9) << k;
      ASSERT_LE(out.info.iterations, time_budget ? 1000 : 6) << k;  // hard and soft solve, 3 each at most
    }
    EXPECT_GT(short_of_budget, 0) << time_budget;
  }
}

}  // namespace
