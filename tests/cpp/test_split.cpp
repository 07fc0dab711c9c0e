// solver.split_axes: with a diagonal R the MPIC first solves one QP per axis; its answer must be the coupled
// QP's, cycle by cycle, for every backend, whether the rows that couple the axes (norm limits, half-spaces) hold
// on it (the split is used) or not (the coupled QP decides), through a ramp to a full R (not separable) and back,
// on infeasible sets, and within the iteration budget.
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/mpic.hpp>
#include <string>

#include "stream.hpp"

namespace {

using V3 = Eigen::Vector3d;

using mpic_test::streamInput;
using mpic_test::streamParameters;

// The backend under test and the coupled reference it is compared with.
struct Backends {
  mpic::QpBackend split, reference;
};

// The coupled solve (split_axes off) as the reference, fed the same inputs; the split one's command is copied
// into it every cycle, so both solve exactly the same problem. The reference is the same backend, except for
// eiquadprog: its coupled solve is itself off by up to 7.6e-5 on the speed-limited stream (where the split and
// the dual agree to 1e-12), so it is compared with the dual's, on the cycles the split decided.
struct Pair : mpic_test::Lockstep {
  Pair(mpic::MpicParameters p, Backends b)
      : Lockstep(with(p, b.reference, false), with(p, b.split, true)), own_fallback(b.split != b.reference) {}
  static mpic::MpicParameters with(mpic::MpicParameters p, mpic::QpBackend backend, bool split) {
    p.solver.backend = backend;
    p.solver.split_axes = split;
    return p;
  }
  void step(const mpic::MpicInput& in, int k) {
    update(in);
    ASSERT_EQ(coupled_out.status, split_out.status) << k;
    ASSERT_FALSE(coupled_out.info.split_axes) << k;
    ASSERT_NEAR(split_out.info.command_excess, coupled_out.info.command_excess, 1e-9) << k;
    const double scale = 1.0 + coupled_out.planned_a.cwiseAbs().maxCoeff();
    if (split_out.info.split_axes || !own_fallback)
      ASSERT_LT((coupled_out.planned_a - split_out.planned_a).cwiseAbs().maxCoeff(), 1e-6 * scale) << k;
    used += split_out.info.split_axes;
    fell_back += !split_out.info.split_axes && !split_out.info.solver_skipped;
    soft += split_out.status == mpic::Status::SolvedSoft;
    follow(split_out);
  }
  mpic::Mpic &coupled = a, &split = b;
  mpic::MpicOutput &coupled_out = a_out, &split_out = b_out;
  bool own_fallback;
  int used = 0, fell_back = 0, soft = 0;
};

class SplitAxes : public ::testing::TestWithParam<Backends> {};

// The stream with a speed limit that binds near the y velocity bound: some cycles the per-axis plan breaks a
// facet of the speed polytope and the coupled QP must take over.
TEST_P(SplitAxes, SameAnswerAsTheCoupledQpOnAStream) {
  for (const int Np : {10, 25}) {
    mpic::MpicParameters p = streamParameters(Np, true);
    p.constraints.speed_limit = 0.03;
    Pair pair(p, GetParam());
    pair.reset(V3::Zero());
    mpic::MpicInput in = pair.split.makeInput();
    const int cycles = 3000;
    for (int k = 0; k < cycles; ++k) {
      streamInput(k, pair.split.period(), in);
      ASSERT_NO_FATAL_FAILURE(pair.step(in, k)) << Np;
    }
    EXPECT_GT(pair.used, cycles / 10) << Np;
    EXPECT_GT(pair.fell_back, 10) << Np << ": the coupled rows must bind on some cycles";
  }
}

// The stream's x position bounds and y velocity bounds written as half-spaces along the axes (either sign, not
// unit): they read one axis each, so they join that axis' QP and the split decides the cycles they bind, with the
// coupled QP's answer. The same bounds as coupled rows (a component of 1e-12 on another axis) leave those cycles to
// the coupled QP.
TEST_P(SplitAxes, HalfSpacesAlongAnAxisAreThatAxisRows) {
  const auto run = [&](double off_axis, int& used, int& fell_back) {
    mpic::MpicParameters p = streamParameters(10, false);
    p.constraints.position_upper.x() = mpic::kInf;
    p.constraints.position_lower.x() = -mpic::kInf;
    p.constraints.velocity_upper.y() = mpic::kInf;
    p.constraints.velocity_lower.y() = -mpic::kInf;
    p.constraints.halfspaces = {mpic::HalfSpace{V3(2.0, off_axis, 0), 0.02},       // x <= 0.01
                                mpic::HalfSpace{V3(-1.0, 0, off_axis), 0.01}};     // x >= -0.01
    p.constraints.velocity_halfspaces = {mpic::HalfSpace{V3(0, -0.5, 0), 0.004}};  // v_y >= -0.008
    Pair pair(p, GetParam());
    pair.reset(V3::Zero());
    mpic::MpicInput in = pair.split.makeInput();
    for (int k = 0; k < 3000; ++k) {
      streamInput(k, pair.split.period(), in);
      ASSERT_NO_FATAL_FAILURE(pair.step(in, k)) << off_axis;
    }
    used = pair.used;
    fell_back = pair.fell_back;
  };
  int used = 0, fell_back = 0, used_coupled = 0, fell_back_coupled = 0;
  run(0.0, used, fell_back);
  run(1e-12, used_coupled, fell_back_coupled);
  EXPECT_GT(fell_back_coupled, 1000) << "the bounds bind on many cycles";
  EXPECT_GT(used, used_coupled + 1000);
  EXPECT_LT(fell_back, 10);
}

// A half-space that turns (coupled rows of A rewritten) and R ramped to a full matrix and back: while R is not
// diagonal the problem does not separate and the split must not be used.
TEST_P(SplitAxes, TurningHalfSpaceAndARampThroughAFullR) {
  mpic::MpicParameters p = streamParameters(10, true);
  p.constraints.halfspaces = {mpic::HalfSpace{V3(1, 0, 0), 0.006}};
  Pair pair(p, GetParam());
  pair.reset(V3::Zero());
  mpic::MpicInput in = pair.split.makeInput();
  in.limits.assign(p.constraints);
  Eigen::Matrix3d full;
  full << 1.0, 0.3, 0.1, 0.3, 2.0, -0.2, 0.1, -0.2, 1.5;
  int used_while_full = 0;
  for (int k = 0; k < 3000; ++k) {
    streamInput(k, pair.split.period(), in);
    const double a = 0.3 * std::sin(k * 0.004);
    in.limits.halfspace_normals.col(0) = V3(std::cos(a), std::sin(a), 0.0);
    if (k == 500 || k == 1500) {
      const Eigen::Matrix3d R = k == 500 ? full : Eigen::Matrix3d::Identity();
      pair.coupled.setImpedance(p.impedance, R, 0.2);
      pair.split.setImpedance(p.impedance, R, 0.2);
    }
    ASSERT_NO_FATAL_FAILURE(pair.step(in, k));
    if (k > 500 && k < 1500) used_while_full += pair.split_out.info.split_axes;
  }
  EXPECT_EQ(used_while_full, 0);
  EXPECT_GT(pair.used, 100);
  EXPECT_GT(pair.fell_back, 100);
}

// Started 2 cm outside the x bounds: an axis' own QP is infeasible, so the full one is (the split is a
// relaxation); the soft problem gives the same least excess as through the coupled hard solve (the same
// backend's soft solve both ways: eiquadprog's soft optimum is known to be loose, test_solver_budget.cpp).
TEST_P(SplitAxes, InfeasibleAxisGivesTheSameSoftAnswer) {
  mpic::MpicParameters p = streamParameters(10, true);
  p.constraints.position_upper = V3(-0.02, 0.01, mpic::kInf);
  p.constraints.position_lower = V3(-0.03, -0.01, -mpic::kInf);
  Pair pair(p, {GetParam().split, GetParam().split});
  pair.reset(V3::Zero(), V3(0.1, 0, 0));
  mpic::MpicInput in = pair.split.makeInput();
  for (int k = 0; k < 400; ++k) {
    streamInput(k, pair.split.period(), in);
    ASSERT_NO_FATAL_FAILURE(pair.step(in, k));
  }
  EXPECT_GT(pair.soft, 10);
}

INSTANTIATE_TEST_SUITE_P(Backends, SplitAxes,
                         ::testing::Values(Backends{mpic::QpBackend::Dual, mpic::QpBackend::Dual},
                                           Backends{mpic::QpBackend::qpOASES, mpic::QpBackend::qpOASES},
                                           Backends{mpic::QpBackend::Eiquadprog, mpic::QpBackend::Dual}),
                         [](const auto& info) { return std::string(mpic::toString(info.param.split)); });

// The axes share the hard QP's iteration budget: an update runs at most max_iterations for the hard problem (its
// axes and the coupled solve together) and as many for the soft one.
TEST(SplitAxesBudget, TheAxesShareTheHardProblemsIterations) {
  mpic::MpicParameters p = streamParameters(50, true);
  p.solver.backend = mpic::QpBackend::Dual;
  p.solver.max_iterations = 4;
  p.solver.interior_point_horizon = 0;  // the backend's own iterations (the interior point's: below)
  mpic::Mpic mpc(p);
  mpc.reset(V3::Zero());
  mpic::MpicInput in = mpc.makeInput();
  mpic::MpicOutput out = mpc.makeOutput();
  int out_of_iterations = 0, split = 0;
  for (int k = 0; k < 1000; ++k) {
    streamInput(k, mpc.period(), in);
    mpc.update(in, out);
    ASSERT_LE(out.info.iterations, 8) << k;
    ASSERT_LE(out.info.command_excess, 1e-9) << k;
    if (out.info.split_axes) ASSERT_LE(out.info.iterations, 4) << k;
    out_of_iterations += out.status == mpic::Status::MaxIterations;
    split += out.info.split_axes;
  }
  EXPECT_GT(out_of_iterations, 0);
  EXPECT_GT(split, 0);
  // The interior point's iterations count too: it needs more than 4 here, so the budget ends the hard problem
  // (the backend gets none left) and the soft one gets its own.
  p.solver.interior_point_horizon = 1;
  mpic::Mpic ip(p);
  ip.reset(V3::Zero());
  for (int k = 0; k < 300; ++k) {
    streamInput(k, ip.period(), in);
    ip.update(in, out);
    ASSERT_LE(out.info.iterations, 8) << k;
    ASSERT_LE(out.info.command_excess, 1e-9) << k;
  }
}

}  // namespace
