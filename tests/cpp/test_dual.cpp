// The project's own dual active-set backend against qpOASES, cycle by cycle on closed-loop streams (so its hot
// start, the kept factors and their rebuilds are exercised), with the norm limits on and off, rows of A that turn,
// an impedance ramp that refactors H, infeasible sets and its time and iteration budgets.
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/mpic.hpp>
#include <random>
#include <string>
#include <vector>

#include "qp_solver.hpp"
#include "stream.hpp"

namespace mpic {
// The MPIC's structured row products (the dual backend's RowProduct), from outside.
struct MpicRowsProbe {
  static void all(const Mpic& m, const Eigen::VectorXd& du, Eigen::VectorXd& out) { m.multiplyRows(du, out); }
  static void some(const Mpic& m, const Eigen::VectorXd& du, const std::vector<int>& rows, Eigen::VectorXd& out) {
    m.multiplySomeRows(du, rows.data(), static_cast<int>(rows.size()), out);
  }
};
}  // namespace mpic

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

// The prediction's rows, all of them and some (the screened passes), equal A Δu: axis bounds, half-spaces with
// their terminal twins (v_Np's coefficient), velocity half-spaces, the speed and acceleration polytopes; a row not
// asked for is left as it was.
TEST(Dual, SomeRowsOfThePredictionEqualThoseOfA) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (const int Np : {3, 10, 25}) {
    mpic::MpicParameters p = streamParameters(Np, true);
    p.constraints.halfspaces = {{V3(1.0, 2.0, -0.5), 0.02}, {V3(0.0, -1.0, 0.0), 0.03}};
    p.constraints.velocity_halfspaces = {{V3(-0.3, 0.2, 1.0), 0.1}};
    const mpic::Mpic mpc(p);
    const Eigen::MatrixXd& A = mpc.constraintMatrix();
    int terminal = 0;  // rows reading v_Np through a position row: their Δu coefficients differ from p_Np's alone
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd du(A.cols());
      for (Eigen::Index i = 0; i < du.size(); ++i) du[i] = 5.0 * uni(rng);
      const Eigen::VectorXd expected = A * du;
      Eigen::VectorXd all(A.rows());
      mpic::MpicRowsProbe::all(mpc, du, all);
      std::vector<int> rows;
      for (int r = 0; r < A.rows(); ++r)
        if (uni(rng) > 0.3) rows.push_back(r);
      Eigen::VectorXd some = Eigen::VectorXd::Constant(A.rows(), std::nan(""));
      mpic::MpicRowsProbe::some(mpc, du, rows, some);
      std::size_t next = 0;
      for (int r = 0; r < A.rows(); ++r) {
        const double tol = 1e-12 * (1.0 + A.row(r).cwiseAbs().dot(du.cwiseAbs()));
        EXPECT_NEAR(all[r], expected[r], tol) << Np << " row " << r;
        if (next < rows.size() && rows[next] == r) {
          EXPECT_NEAR(some[r], expected[r], tol) << Np << " row " << r;
          ++next;
        } else {
          EXPECT_TRUE(std::isnan(some[r])) << Np << " row " << r << " was not asked for";
        }
      }
    }
    const int last = 3 * (Np - 1);  // Δu of the last step moves p_Np by c Ts², v_Np by Ts
    for (int r = 0; r < A.rows(); ++r) terminal += A.row(r).tail(3).norm() > 0.0 && A.row(r).head(last).norm() > 0.0;
    EXPECT_GT(terminal, 0) << Np;
  }
}

// A row product over a dense A that counts what the solver asks of it, with or without the rows one by one.
struct DenseRows final : mpic::RowProduct {
  DenseRows(const Eigen::MatrixXd& A, bool some) : A(A), offers_some(some) {}
  void multiply(const Eigen::VectorXd& x, Eigen::VectorXd& Ax) const override {
    Ax = A * x;
    ++full;
  }
  bool multiplySome(const Eigen::VectorXd& x, const int* rows, int count, Eigen::VectorXd& Ax) const override {
    if (!offers_some) return false;
    std::vector<char> listed(A.rows(), 0);
    for (int k = 0; k < count; ++k) {
      if (k > 0) EXPECT_LT(rows[k - 1], rows[k]);
      Ax[rows[k]] = A.row(rows[k]).dot(x);
      listed[rows[k]] = 1;
    }
    // What the screening promises: every row it leaves out holds at x.
    if (lbA && ubA)
      for (Eigen::Index r = 0; r < A.rows(); ++r)
        if (!listed[r]) {
          const double v = A.row(r).dot(x), tol = 1e-12 * (1.0 + std::abs(v));
          left_out_broken += v > (*ubA)[r] + tol || v < (*lbA)[r] - tol;
        }
    some_rows += count;
    return true;
  }
  const Eigen::MatrixXd& A;
  bool offers_some;
  const Eigen::VectorXd *lbA = nullptr, *ubA = nullptr;  // the solve's bounds, for the check of the rows left out
  mutable long full = 0, some_rows = 0, left_out_broken = 0;
};

// The dual's screened passes (a row whose violation at the last full pass is more than ‖a_r‖ ‖x − x_there‖ below
// zero is not evaluated again) on random dense QPs with many rows near their bounds, hot-started through a drifting
// linear term: every solve agrees with qpOASES', screened with the rows one by one from the row product or, with
// no row product, from the solver's own A, and unscreened with a row product that offers no rows on their own (a
// full pass every time: its product is taken to be cheap per row); the screening is seen to skip most rows.
TEST(Dual, ScreenedPassesAgreeWithQpOases) {
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss;
  mpic::SolverParameters settings;
  // Many variables, and few (where a step's direction is close to a row's normal more often: the screening's bound
  // is then nearly tight, and a screen too narrow leaves out rows that are broken).
  for (int instance = 0; instance < 12; ++instance) {
    const int n = instance < 4 ? 24 : 3, m = instance < 4 ? 300 : 120;
    Eigen::MatrixXd B(n, n), A(m, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) B(i, j) = gauss(rng);
    const Eigen::MatrixXd H = B * B.transpose() + n * Eigen::MatrixXd::Identity(n, n);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < n; ++j) A(i, j) = gauss(rng);
    Eigen::VectorXd lbA(m), ubA(m), g(n);
    for (int i = 0; i < m; ++i) {  // A x within 1 of 0 along a row's norm: many rows bind, in pairs of opposite sides
      const double w = A.row(i).norm() * (0.5 + std::abs(gauss(rng)));
      lbA[i] = i % 3 == 0 ? -mpic::kInf : -w;
      ubA[i] = i % 3 == 1 ? mpic::kInf : w;
    }
    const Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -mpic::kInf), ub = -lb;
    for (int j = 0; j < n; ++j) g[j] = 40.0 * gauss(rng);
    DenseRows with_some(A, true), without_some(A, false);
    with_some.lbA = &lbA;
    with_some.ubA = &ubA;
    auto a = mpic::makeDualActiveSet(H, A, settings, &with_some);
    auto b = mpic::makeDualActiveSet(H, A, settings, &without_some);
    auto c = mpic::makeDualActiveSet(H, A, settings, nullptr);
    auto ref = mpic::makeQpOases(H, A, settings);
    Eigen::VectorXd xa = Eigen::VectorXd::Zero(n), xb = xa, xc = xa, xr = xa;
    int iterations = 0;
    for (int cycle = 0; cycle < 30; ++cycle) {
      for (int j = 0; j < n; ++j) g[j] += 8.0 * gauss(rng);  // the hot start's set is off by a few rows
      const mpic::QpResult ra = a->solve(g, lb, ub, lbA, ubA, xa, mpic::kInf, 1000);
      const mpic::QpResult rb = b->solve(g, lb, ub, lbA, ubA, xb, mpic::kInf, 1000);
      const mpic::QpResult rc = c->solve(g, lb, ub, lbA, ubA, xc, mpic::kInf, 1000);
      const mpic::QpResult rr = ref->solve(g, lb, ub, lbA, ubA, xr, mpic::kInf, 1000);
      ASSERT_EQ(rr.outcome, mpic::QpOutcome::Solved) << instance << " " << cycle;
      ASSERT_EQ(ra.outcome, mpic::QpOutcome::Solved) << instance << " " << cycle;
      ASSERT_EQ(rb.outcome, mpic::QpOutcome::Solved) << instance << " " << cycle;
      ASSERT_EQ(rc.outcome, mpic::QpOutcome::Solved) << instance << " " << cycle;
      const double scale = 1.0 + xr.norm();
      EXPECT_LE((xa - xr).norm(), 1e-8 * scale) << instance << " " << cycle;
      EXPECT_LE((xb - xr).norm(), 1e-8 * scale) << instance << " " << cycle;
      EXPECT_LE((xc - xr).norm(), 1e-8 * scale) << instance << " " << cycle;
      const Eigen::VectorXd Ax = A * xa;
      EXPECT_LE((Ax - ubA).maxCoeff(), 1e-9) << instance << " " << cycle;
      EXPECT_LE((lbA - Ax).maxCoeff(), 1e-9) << instance << " " << cycle;
      iterations += ra.iterations;
    }
    // Screened, and no row it left out broken; with many variables (long solves) fewer full passes than iterations
    // and the rows asked for one by one a fraction of the rest.
    EXPECT_GT(with_some.some_rows, 0) << instance;
    EXPECT_EQ(with_some.left_out_broken, 0) << instance;
    if (n > 3) {
      EXPECT_GT(iterations, 60) << instance;
      EXPECT_LT(with_some.full, iterations) << instance;
      EXPECT_LT(with_some.some_rows, (iterations - with_some.full) * (m / 2)) << instance;
    }
    EXPECT_EQ(without_some.some_rows, 0) << instance;
    EXPECT_GE(without_some.full, iterations) << instance;  // unscreened: a full pass at least every iteration
  }
}

}  // namespace
