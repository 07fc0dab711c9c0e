// The solve's worst case: a time budget that qpOASES honours (falling back within every hard bound), the
// same answers from every backend on an infeasible set, and nothing printed from the update path.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <mpic/errors.hpp>
#include <mpic/mpic.hpp>

#include "stream.hpp"

namespace {

using V3 = Eigen::Vector3d;

using mpic_test::streamInput;
using mpic_test::streamParameters;

TEST(SolverBudget, OutOfTimeFallsBackWithinEveryBound) {
  mpic::MpicParameters p = streamParameters(50);
  p.solver.time_budget_us = 2.0;  // far below what an active Np = 50 solve takes
  mpic::Mpic mpc(p);
  mpc.reset(V3::Zero());
  mpic::MpicInput in = mpc.makeInput();
  mpic::MpicOutput out = mpc.makeOutput();
  int over = 0;
  for (int k = 0; k < 1000; ++k) {
    streamInput(k, mpc.period(), in);
    mpc.update(in, out);
    ASSERT_TRUE(out.status == mpic::Status::SolvedUnconstrained || out.status == mpic::Status::Solved ||
                out.status == mpic::Status::OverBudget)
        << k << " " << mpic::toString(out.status);
    over += out.status == mpic::Status::OverBudget;
    // The fallback (previous plan shifted, then braking) keeps every hard bound, velocity included.
    ASSERT_LE(out.info.command_excess, 1e-9) << k;
    ASSERT_TRUE(out.command.p.allFinite() && out.command.v.allFinite());
  }
  EXPECT_GT(over, 0);
}

// A speed limit that binds (the stream's y velocity reaches 0.05 m/s): the speed polytope's rows couple the axes, and
// on the cycles where they begin to bind the coupled QP needs some hundred active-set changes (milliseconds at
// Np = 50). Without a budget those cycles are the coupled QP's; with one, out of time there, the fallback keeps every
// bound, the speed limit and the acceleration limit.
TEST(SolverBudget, OutOfTimeOnTheCoupledQpKeepsTheSpeedLimit) {
  for (const double budget : {mpic::kInf, 400.0}) {
    mpic::MpicParameters p = streamParameters(50);
    p.constraints.speed_limit = 0.045;
    p.solver.time_budget_us = budget;
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero());
    mpic::MpicInput in = mpc.makeInput();
    mpic::MpicOutput out = mpc.makeOutput();
    int over = 0, coupled = 0;
    for (int k = 0; k < 1500; ++k) {
      streamInput(k, mpc.period(), in);
      mpc.update(in, out);
      ASSERT_TRUE(out.command.p.allFinite() && out.command.v.allFinite() && out.command.a.allFinite()) << k;
      ASSERT_LE(out.info.command_excess, 1e-9) << k;
      ASSERT_LE(out.command.v.norm(), p.constraints.speed_limit + 1e-9) << k;
      ASSERT_LE(out.command.a.norm(), p.constraints.acceleration_limit + 1e-9) << k;
      over += out.status == mpic::Status::OverBudget;
      coupled += out.status == mpic::Status::Solved && !out.info.split_axes && !out.info.solver_skipped;
    }
    if (std::isfinite(budget)) {
      EXPECT_GT(over, 0);  // the coupled transitions take several times the budget
    } else {
      EXPECT_EQ(over, 0);
      EXPECT_GT(coupled, 20);  // the premise: the coupled QP decides cycles of this stream
    }
  }
}

TEST(SolverBudget, GenerousBudgetChangesNothing) {
  for (double budget : {mpic::kInf, 1e6}) {
    mpic::MpicParameters p = streamParameters(10);
    p.solver.time_budget_us = budget;
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero());
    mpic::MpicInput in = mpc.makeInput();
    mpic::MpicOutput out = mpc.makeOutput();
    for (int k = 0; k < 2000; ++k) {
      streamInput(k, mpc.period(), in);
      mpc.update(in, out);
      ASSERT_TRUE(mpic::isSolved(out.status)) << k;
    }
  }
}

// over_time says that an update took longer than its budget, whatever the backend: never without a budget (nor
// within a generous one), on every cycle of a budget of 0.01 µs (no update is that short: the solves are refused and
// the fallback is sent, late), and exactly where the update's own time is over the budget.
TEST(SolverBudget, AnUpdateLongerThanTheBudgetSaysSo) {
  for (const mpic::QpBackend backend : {mpic::QpBackend::Dual, mpic::QpBackend::qpOASES})
    for (const double budget : {mpic::kInf, 1e6, 0.01}) {
      mpic::MpicParameters p = streamParameters(10);
      p.solver.backend = backend;
      p.solver.time_budget_us = budget;
      mpic::Mpic mpc(p);
      mpc.reset(V3::Zero());
      mpic::MpicInput in = mpc.makeInput();
      mpic::MpicOutput out = mpc.makeOutput();
      int late = 0;
      for (int k = 0; k < 300; ++k) {
        streamInput(k, mpc.period(), in);
        mpc.update(in, out);
        ASSERT_EQ(out.info.over_time, out.info.solve_time_us > budget) << k;
        ASSERT_LE(out.info.command_excess, 1e-9) << k;
        late += out.info.over_time;
      }
      EXPECT_EQ(late, budget < 10.0 ? 300 : 0) << mpic::toString(backend) << " " << budget;
    }
}

// The margin is kept back from the budget: the solves get the rest. A budget of 1 s less a margin of all but 0.01 µs
// leaves them nothing (every cycle that needs a QP falls back, within every bound, and none is late: the update has
// the whole second); without the margin the same budget changes nothing. A margin must be >= 0 and under the budget.
TEST(SolverBudget, TheMarginIsKeptBackFromTheSolves) {
  for (const mpic::QpBackend backend : {mpic::QpBackend::Dual, mpic::QpBackend::qpOASES})
    for (const double margin : {0.0, 1e6 - 0.01}) {
      mpic::MpicParameters p = streamParameters(50);
      p.solver.backend = backend;
      p.solver.time_budget_us = 1e6;
      p.solver.time_budget_margin_us = margin;
      mpic::Mpic mpc(p);
      mpc.reset(V3::Zero());
      mpic::MpicInput in = mpc.makeInput();
      mpic::MpicOutput out = mpc.makeOutput();
      int over = 0, needed = 0;
      for (int k = 0; k < 600; ++k) {
        streamInput(k, mpc.period(), in);
        mpc.update(in, out);
        ASSERT_LE(out.info.command_excess, 1e-9) << k;
        ASSERT_FALSE(out.info.over_time) << k;
        over += out.status == mpic::Status::OverBudget;
        needed += !out.info.solver_skipped;
      }
      ASSERT_GT(needed, 50);  // the premise: the stream needs the QP
      EXPECT_EQ(over, margin > 0.0 ? needed : 0) << mpic::toString(backend) << " " << margin;
    }
  for (const double margin : {-1.0, 500.0, 600.0}) {
    mpic::MpicParameters p;
    p.solver.time_budget_us = 500.0;
    p.solver.time_budget_margin_us = margin;
    try {
      p.validate("mpic");
      FAIL() << margin;
    } catch (const mpic::MpicError& e) {
      const std::string expected = margin < 0.0 ? "mpic.solver.time_budget_margin_us = -1: must be finite and >= 0"
                                                : "must be < time_budget_us (500 µs)";
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  }
  mpic::MpicParameters p;
  p.solver.time_budget_margin_us = 25.0;  // without a budget: nothing to keep back from, and nothing wrong
  EXPECT_NO_THROW(p.validate());
}

TEST(SolverBudget, OnlyAnInterruptibleBackendTakesOne) {
  mpic::MpicParameters p;
  p.solver.backend = mpic::QpBackend::Eiquadprog;
  p.solver.time_budget_us = 500.0;
  try {
    p.validate();
    FAIL();
  } catch (const mpic::MpicError& e) {
    EXPECT_NE(std::string(e.what()).find("solver.time_budget_us = 500: must be inf with backend eiquadprog"),
              std::string::npos)
        << e.what();
  }
}

// solver.work_rate: a bound on counted work, not on time. Far below what the stream's coupled solves take (a full R:
// no split), it cuts them: status max_iterations, the fallback within every hard bound, the work it counted within
// the bound; and two runs of the same stream end every update alike, bit for bit (no clock in the decision).
TEST(SolverBudget, TheWorkBoundIsACountTheSameEveryRun) {
  mpic::MpicParameters p = streamParameters(25);
  p.R << 1.0, 0.3, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0, 1.0;  // couples x and y: the coupled dual, which counts its work
  p.solver.work_rate = 2e8;                            // 4e5 multiply-adds at 2 ms: a few iterations at Np = 25
  const double limit = p.solver.work_rate * mpic::kDefaultPeriod;
  std::vector<mpic::Status> first;
  std::vector<double> first_a;
  for (int run = 0; run < 2; ++run) {
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero());
    mpic::MpicInput in = mpc.makeInput();
    mpic::MpicOutput out = mpc.makeOutput();
    int cut = 0, solved = 0;
    for (int k = 0; k < 600; ++k) {
      streamInput(k, mpc.period(), in);
      mpc.update(in, out);
      ASSERT_LE(out.info.work, limit) << k;
      ASSERT_LE(out.info.command_excess, 1e-9) << k;
      cut += out.status == mpic::Status::MaxIterations;
      solved += out.status == mpic::Status::Solved;
      if (run == 0) {
        first.push_back(out.status);
        first_a.push_back(out.command.a.x());
      } else {
        ASSERT_EQ(out.status, first[k]) << k;
        ASSERT_EQ(out.command.a.x(), first_a[k]) << k;
      }
    }
    EXPECT_GT(cut, 0);
    EXPECT_GT(solved, 0);  // the cut solves go on in the next updates
  }
}

// The case: the bound behind a start moving toward it at 0.047 m/s, |v_x| <= 0.0083 (norm limits off).
TEST(SolverBudget, EveryBackendGivesTheSameLeastExcessOnAnInfeasibleSet) {
  double excess[3], v[3];
  int i = 0;
  for (auto backend : {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::Dual}) {
    mpic::MpicParameters p;
    p.solver.backend = backend;
    p.constraints.position_upper = V3(-1.3e-4, mpic::kInf, mpic::kInf);
    p.constraints.velocity_upper = V3(0.0083, mpic::kInf, mpic::kInf);
    p.constraints.velocity_lower = V3(-0.0083, -mpic::kInf, -mpic::kInf);
    p.constraints.speed_limit = mpic::kInf;
    p.constraints.acceleration_limit = mpic::kInf;
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero(), V3(0.047, 0, 0));
    mpic::MpicInput in = mpc.makeInput();
    in.holdReference(V3::Zero(), V3::Zero(), V3::Zero());
    in.f_ext = V3(39, 0, 0);
    mpic::MpicOutput out = mpc.makeOutput();
    mpc.update(in, out);
    EXPECT_EQ(out.status, mpic::Status::SolvedSoft) << mpic::toString(backend);
    EXPECT_TRUE(out.info.used_soft) << mpic::toString(backend);
    excess[i] = out.info.command_excess;
    v[i++] = out.command.v.x();
  }
  for (int j = 0; j < i; ++j) {
    EXPECT_NEAR(v[j], -0.0083, 1e-9) << j;  // back at the velocity bound: the least excess it allows
    EXPECT_NEAR(excess[j], excess[0], 1e-9) << j;
  }
}

// The Np = 3 soft case, where eiquadprog's solution was 7e-3 off in a_y (an ill-conditioned soft Hessian).
TEST(SolverBudget, SoftSolutionsAgreeAcrossBackends) {
  Eigen::Vector3d a[3];
  int i = 0;
  for (auto backend : {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::Dual}) {
    mpic::MpicParameters p;
    p.Np = 3;
    p.solver.backend = backend;
    p.constraints.position_upper = V3(-1e-3, mpic::kInf, mpic::kInf);
    p.constraints.position_lower = V3(-mpic::kInf, -3e-4, -mpic::kInf);
    p.constraints.velocity_upper = V3(0.01, mpic::kInf, mpic::kInf);
    p.constraints.velocity_lower = V3(-0.01, -mpic::kInf, -mpic::kInf);
    p.constraints.speed_limit = mpic::kInf;
    p.constraints.acceleration_limit = mpic::kInf;
    mpic::Mpic mpc(p);
    const V3 p0(0, -2e-4, -2.5e-3);
    mpc.reset(p0, V3(-0.05, -0.09, 0.01));
    mpic::MpicInput in = mpc.makeInput();
    in.holdReference(p0, V3::Zero(), V3::Zero());
    in.f_ext = V3(16, -10, 40);
    mpic::MpicOutput out = mpc.makeOutput();
    mpc.update(in, out);
    EXPECT_EQ(out.status, mpic::Status::SolvedSoft) << mpic::toString(backend);
    a[i++] = out.command.a;
  }
  for (int j = 1; j < i; ++j) EXPECT_LT((a[j] - a[0]).norm(), 1e-6 * a[0].norm()) << j << ": " << a[j].transpose();
}

TEST(SolverBudget, TheUpdatePathPrintsNothing) {
  // qpOASES' message handler is global: another Mpic's construction or destruction must not make this one print.
  mpic::MpicParameters p = streamParameters(10);
  p.constraints.position_upper = V3(-0.02, 0.01, mpic::kInf);  // the start is outside: soft solves
  p.constraints.position_lower = V3(-0.03, -0.01, -mpic::kInf);
  p.solver.max_iterations = 2;  // and hard solves that run out of iterations
  auto keep = std::make_unique<mpic::Mpic>(p);
  keep->reset(V3::Zero(), V3(0.1, 0, 0));
  { mpic::Mpic other(p); }
  mpic::MpicInput in = keep->makeInput();
  mpic::MpicOutput out = keep->makeOutput();
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  for (int k = 0; k < 200; ++k) {
    streamInput(k, keep->period(), in);
    keep->update(in, out);
  }
  const std::string printed = testing::internal::GetCapturedStdout() + testing::internal::GetCapturedStderr();
  EXPECT_TRUE(printed.empty()) << printed.substr(0, 300);
}

}  // namespace
