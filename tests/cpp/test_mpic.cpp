#include <gtest/gtest.h>

#include <mpic/mpic.hpp>
#include <random>

#include "stream.hpp"

namespace {

using V3 = Eigen::Vector3d;

V3 randomVec(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return V3(u(rng), u(rng), u(rng)) * scale;
}

void randomReference(std::mt19937& rng, mpic::MpicInput& in) {
  for (int k = 0; k < in.p_d.cols(); ++k) {
    in.p_d.col(k) = randomVec(rng, 0.1);
    in.v_d.col(k) = randomVec(rng, 0.05);
    in.a_d.col(k) = randomVec(rng, 0.5);
  }
  in.f_ext = randomVec(rng, 20.0);
}

// The Hessian built from the structure (T lower triangular per axis, R̄ block diagonal) equals the dense product
// Tᵀ R̄ T (Eq. 28) to rounding, is exactly symmetric, and stays so through an impedance ramp; with a full R (coupled
// axes) and a diagonal one (its own recurrence), short and long horizons, a strong decay of the weights and none.
TEST(Mpic, HessianEqualsTheDenseProduct) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  for (const int Np : {1, 3, 10, 25, 60})
    for (const bool full_R : {false, true})
      for (const double decay : {0.9, 0.05, 1.0}) {
        mpic::MpicParameters p;
        p.Np = Np;
        p.impedance.M = V3(u(rng), u(rng), u(rng)) * 5.0;
        p.impedance.D = V3(u(rng), u(rng), u(rng)) * 100.0;
        p.impedance.K = V3(u(rng), u(rng), u(rng)) * 500.0;
        p.residual_decay = decay;
        if (full_R) {
          Eigen::Matrix3d L = Eigen::Matrix3d::Random();
          p.R = L * L.transpose() + Eigen::Matrix3d::Identity();
        }
        mpic::Mpic mpc(p);
        const auto check = [&](const mpic::MpicParameters& q, const char* when) {
          const Eigen::MatrixXd& T = mpc.residualMatrix();
          Eigen::MatrixXd Rbar = Eigen::MatrixXd::Zero(3 * Np, 3 * Np);
          for (int k = 0; k < Np; ++k) Rbar.block<3, 3>(3 * k, 3 * k) = std::pow(q.residual_decay, k) * q.R;
          const Eigen::MatrixXd dense = T.transpose() * Rbar * T;
          const Eigen::MatrixXd& H = mpc.hessian();
          EXPECT_LE((H - dense).cwiseAbs().maxCoeff(), 1e-12 * dense.cwiseAbs().maxCoeff()) << Np << " " << when;
          // Entry by entry too, on the scale of its row's and column's diagonal (|H_ab| <= √(H_aa H_bb)): the
          // last steps' entries are small where the decay is strong.
          double worst = 0.0;
          for (int a = 0; a < 3 * Np; ++a)
            for (int b = 0; b < 3 * Np; ++b)
              worst = std::max(worst, std::abs(H(a, b) - dense(a, b)) / std::sqrt(dense(a, a) * dense(b, b)));
          EXPECT_LE(worst, 1e-12) << Np << " " << decay << " " << when;
          EXPECT_EQ(H, H.transpose()) << Np << " " << when;
        };
        check(p, "built");
        // Halfway through a ramp to other gains (the Hessian is rebuilt each cycle of it).
        mpc.reset(V3::Zero());
        auto in = mpc.makeInput();
        auto out = mpc.makeOutput();
        mpic::ImpedanceParameters to = p.impedance;
        to.K *= 3.0;
        to.D *= 0.5;
        const double ramp = 10 * mpc.period();
        mpc.setImpedance(to, p.R, ramp);
        for (int c = 0; c < 5; ++c) mpc.update(in, out);
        check(mpc.parameters(), "ramp");
        // To a diagonal R (its own path, which writes only the per-axis blocks), from a full one in one case: the
        // blocks that couple the axes end exactly zero.
        mpc.setImpedance(p.impedance, Eigen::Vector3d(1.0, 2.0, 0.5).asDiagonal(), ramp);
        for (int c = 0; c < 12; ++c) mpc.update(in, out);
        check(mpc.parameters(), "ramp to a diagonal R");
        for (int a = 0; a < 3 * Np; ++a)
          for (int b = 0; b < 3 * Np; ++b)
            if (a % 3 != b % 3) EXPECT_EQ(mpc.hessian()(a, b), 0.0) << Np << " " << a << " " << b;
      }
}

TEST(Mpic, UnconstrainedEqualsImpedanceControl) {
  std::mt19937 rng(7);
  for (auto disc : {mpic::Discretization::ZeroOrderHold, mpic::Discretization::ForwardEuler,
                    mpic::Discretization::SemiImplicitEuler}) {
    for (auto backend : {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::Dual}) {
      mpic::MpicParameters p;
      p.impedance.discretization = disc;
      p.solver.backend = backend;
      p.solver.skip_when_inactive = false;               // solve the QP even though nothing binds
      p.constraints.position_upper = V3::Constant(1e3);  // present but never active
      p.constraints.speed_limit = mpic::kInf;            // random references: no norm limit either
      p.constraints.acceleration_limit = mpic::kInf;
      mpic::Mpic mpc(p);
      mpic::ImpedanceController ic(p.impedance);
      const V3 p0 = randomVec(rng, 0.1), v0 = randomVec(rng, 0.05);
      mpc.reset(p0, v0);
      ic.reset(p0, v0);
      auto in = mpc.makeInput();
      auto out = mpc.makeOutput();
      mpic::CartesianCommand c;
      for (int step = 0; step < 200; ++step) {
        randomReference(rng, in);
        mpc.update(in, out);
        ic.update(in.f_ext, in.p_d.col(0), in.v_d.col(0), in.a_d.col(0), c);
        ASSERT_EQ(out.status, mpic::Status::Solved);
        ASSERT_LT((out.command.p - c.p).cwiseAbs().maxCoeff(), 1e-9) << mpic::toString(backend);
        ASSERT_LT((out.command.v - c.v).cwiseAbs().maxCoeff(), 1e-9);
        ASSERT_LT((out.command.a - c.a).cwiseAbs().maxCoeff(), 1e-9);
      }
    }
  }
}

TEST(Mpic, SkipPathEqualsImpedanceControl) {
  std::mt19937 rng(3);
  mpic::MpicParameters p;
  p.constraints.speed_limit = mpic::kInf;  // random references jump: nothing may bind
  p.constraints.acceleration_limit = mpic::kInf;
  mpic::Mpic mpc(p);
  mpic::ImpedanceController ic(p.impedance);
  mpc.reset(V3::Zero());
  ic.reset(V3::Zero());
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  mpic::CartesianCommand c;
  for (int step = 0; step < 100; ++step) {
    randomReference(rng, in);
    EXPECT_EQ(mpc.update(in, out), mpic::Status::SolvedUnconstrained);
    ic.update(in.f_ext, in.p_d.col(0), in.v_d.col(0), in.a_d.col(0), c);
    EXPECT_LT((out.command.p - c.p).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT(out.info.residual_norm, 1e-9);
  }
}

class ClosedLoopPush : public ::testing::TestWithParam<std::tuple<mpic::QpBackend, mpic::Discretization>> {};

// A constant push drives the commanded state into the bounds for seconds: the command that leaves the
// controller stays within every bound (IC would settle f/K = 0.04 m beyond the position bound).
TEST_P(ClosedLoopPush, CommandRespectsEveryBound) {
  mpic::MpicParameters p;
  p.solver.backend = std::get<0>(GetParam());
  p.impedance.discretization = std::get<1>(GetParam());
  p.constraints.position_upper = V3(0.01, 0.02, mpic::kInf);
  p.constraints.position_lower = V3(-mpic::kInf, -0.02, -0.05);
  p.constraints.velocity_upper = V3(0.05, 0.005, 0.05);
  p.constraints.velocity_lower = V3(-0.05, -0.005, -0.05);
  p.constraints.halfspaces.push_back({V3(1.0, 1.0, 0.0), 0.015});
  mpic::Mpic mpc(p);
  mpc.reset(V3::Zero());
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  in.holdReference(V3::Zero(), V3::Zero(), V3::Zero());
  double worst = 0.0;
  int solved = 0;
  for (int step = 0; step < 3000; ++step) {  // 6 s
    const double t = step * mpic::kDefaultPeriod;
    in.f_ext = t < 3.0 ? V3(20.0, 15.0, -30.0) : V3(-20.0, -15.0, 10.0);
    mpc.update(in, out);
    ASSERT_TRUE(mpic::isSolved(out.status)) << mpic::toString(out.status) << " at step " << step;
    solved += out.status == mpic::Status::Solved;
    const auto& c = out.command;
    for (int i = 0; i < 3; ++i) {
      worst = std::max({worst, c.p[i] - p.constraints.position_upper[i], p.constraints.position_lower[i] - c.p[i],
                        c.v[i] - p.constraints.velocity_upper[i], p.constraints.velocity_lower[i] - c.v[i]});
    }
    worst = std::max(worst, (c.p.x() + c.p.y() - 0.015) / std::sqrt(2.0));
    EXPECT_LE(out.info.command_excess, 1e-9);
  }
  EXPECT_LE(worst, 1e-9);
  EXPECT_GT(solved, 500);  // the constraints really were active
  // Pushed into the x bound for seconds, the command sits on it (held there, not bouncing off).
}

INSTANTIATE_TEST_SUITE_P(
    Backends, ClosedLoopPush,
    ::testing::Combine(::testing::Values(mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::Dual),
                       ::testing::Values(mpic::Discretization::ZeroOrderHold, mpic::Discretization::ForwardEuler)),
    [](const auto& info) {
      return std::string(mpic::toString(std::get<0>(info.param))) + "_" + mpic::toString(std::get<1>(info.param));
    });

TEST(Mpic, BackendsAgreeOnRandomConstrainedInstances) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    mpic::MpicParameters p;
    p.Np = 5 + trial % 10;
    p.constraints.position_upper = V3::Constant(0.002);
    p.constraints.position_lower = V3::Constant(-0.002);
    p.constraints.velocity_upper = V3::Constant(0.01);
    p.constraints.velocity_lower = V3::Constant(-0.01);
    const V3 p0 = randomVec(rng, 0.0015), v0 = randomVec(rng, 0.005);
    Eigen::Vector3d first;
    std::mt19937 ref_rng(trial);
    for (auto backend : {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::Dual}) {
      p.solver.backend = backend;
      mpic::Mpic mpc(p);
      mpc.reset(p0, v0);
      auto in = mpc.makeInput();
      auto out = mpc.makeOutput();
      std::mt19937 r = ref_rng;
      randomReference(r, in);
      in.f_ext *= 5.0;
      mpc.update(in, out);
      ASSERT_TRUE(mpic::isSolved(out.status));
      if (backend == mpic::QpBackend::qpOASES)
        first = out.command.a;
      else
        EXPECT_LT((out.command.a - first).norm(), 1e-6 * (1.0 + first.norm())) << mpic::toString(backend);
    }
  }
}

TEST(Mpic, InfeasibleSetYieldsSoftSolutionNotGarbage) {
  // Start 5 mm beyond the bound with |v| <= 1 mm/s: no plan is feasible within Np steps.
  mpic::MpicParameters p;
  p.constraints.position_upper.x() = 0.0;
  p.constraints.velocity_lower.x() = -0.001;
  p.constraints.velocity_upper.x() = 0.001;
  for (auto backend : {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::Dual}) {
    p.solver.backend = backend;
    mpic::Mpic mpc(p);
    mpc.reset(V3(0.005, 0, 0));
    auto in = mpc.makeInput();
    auto out = mpc.makeOutput();
    in.holdReference(V3(0.005, 0, 0), V3::Zero(), V3::Zero());
    in.f_ext = V3(30, 0, 0);
    mpc.update(in, out);
    EXPECT_EQ(out.status, mpic::Status::SolvedSoft) << mpic::toString(backend);
    // The least excess the model allows at step 1: move back at the velocity limit.
    const double Ts = mpic::kDefaultPeriod;
    EXPECT_NEAR(out.command.v.x(), -0.001, 1e-9);
    EXPECT_NEAR(out.command.p.x(), 0.005 - 0.5 * Ts * 0.001, 1e-9);  // ZOH from rest to -1 mm/s
    EXPECT_NEAR(out.info.command_excess, out.command.p.x(), 1e-9);
  }
}

TEST(Mpic, HostileInputsGiveFiniteCommands) {
  mpic::MpicParameters p;
  p.constraints.position_upper.x() = 0.01;
  mpic::Mpic mpc(p);
  mpc.reset(V3::Zero());
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 1e300};
  for (double b : bad) {
    in.f_ext = V3(b, 0, 0);
    EXPECT_EQ(mpc.update(in, out), mpic::Status::InvalidInput);
    EXPECT_TRUE(out.command.p.allFinite() && out.command.v.allFinite() && out.command.a.allFinite());
    EXPECT_LE(out.command.p.x(), 0.01 + 1e-9);
  }
}

TEST(Mpic, UpdateBeforeResetCommandsNothing) {
  mpic::Mpic mpc(mpic::MpicParameters{});
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  EXPECT_EQ(mpc.update(in, out), mpic::Status::NotReset);
}

// The update checks its plan in one pass that skips a step's norm-polytope rows where the norm is far below their
// level. Its active-row count must be the rows' own, recounted here on the condensed QP (A Δu against the bounds of
// the same update), on the stream with a speed limit the y velocity reaches: the polytope rows then bind and the
// coupled QP decides some cycles. A row within rounding of the threshold may go either way (the band).
TEST(Mpic, ActiveRowsAreTheRowsOwnWhereThePolytopeBinds) {
  for (const double speed : {0.045, 0.25}) {
    mpic::MpicParameters p = mpic_test::streamParameters(10, true);
    p.constraints.speed_limit = speed;
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero());
    auto in = mpc.makeInput();
    auto out = mpc.makeOutput();
    int coupled = 0, with_active = 0;
    for (int k = 0; k < 1500; ++k) {
      mpic_test::streamInput(k, mpc.period(), in);
      const V3 a_prev = mpc.command().a;
      mpc.update(in, out);
      ASSERT_TRUE(mpic::isSolved(out.status)) << k;
      Eigen::VectorXd du(3 * mpc.horizon());
      for (int j = 0; j < mpc.horizon(); ++j)
        du.segment<3>(3 * j) = out.planned_a.col(j) - (j == 0 ? a_prev : V3(out.planned_a.col(j - 1)));
      const Eigen::VectorXd Ax = mpc.constraintMatrix() * du;
      const Eigen::ArrayXd gap =
          (Ax - mpc.constraintLower()).cwiseMin(mpc.constraintUpper() - Ax).array();  // per unit row
      const int surely = static_cast<int>((gap < 0.5e-9).count()), maybe = static_cast<int>((gap < 2e-9).count());
      ASSERT_GE(out.info.active_constraints, surely) << k;
      ASSERT_LE(out.info.active_constraints, maybe) << k;
      ASSERT_GT(gap.minCoeff(), -1e-8) << k;  // the plan meets every row
      coupled += !out.info.split_axes && !out.info.solver_skipped;
      with_active += out.info.active_constraints > 0;
    }
    if (speed < 0.1) EXPECT_GT(coupled, 20) << speed;  // the polytope rows bound the plan
    EXPECT_GT(with_active, 500) << speed;
  }
}

}  // namespace
