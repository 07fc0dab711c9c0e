// Limits that move: per-cycle bound levels and half-spaces (with previews over the horizon) and impedance
// gains changed while the command runs.
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/errors.hpp>
#include <mpic/mpic.hpp>
#include <random>

namespace {

using V3 = Eigen::Vector3d;
constexpr double kTol = 1e-9;

const mpic::QpBackend kBackends[] = {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::ProxQP};

// A wall x <= w(t) that moves toward the arm (and back) at random speeds up to the speed limit, with random
// accelerations up to `accel_share` of the acceleration limit; a 30 N push holds the arm against it.
struct Wall {
  double w, v = 0.0, target = 0.0;
  std::mt19937 rng;
  Wall(double w0, unsigned seed) : w(w0), rng(seed) {}
  void step(double Ts, double v_max, double a_max) {
    if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.01)
      target = std::uniform_real_distribution<double>(-v_max, 0.5 * v_max)(rng);
    v += std::clamp(target - v, -a_max * Ts, a_max * Ts);
    w += Ts * v;
  }
};

}  // namespace

// A wall whose motion is known over the horizon (a preview, one column per step), moving toward the pushed arm at
// up to the speed limit: the command never crosses it, on every backend, in every cycle. "The speed limit" along
// the wall's normal (an axis) is the inscribed polytope's extent there, offset · v_max: the command may not be
// faster in that direction, so no wall faster than that can be followed. The wall accelerates at up to 0.9 of the
// command's own limit there: it moves by the semi-implicit Euler rule, the command by the zero-order hold, and at
// exactly the same acceleration the two part by a Ts²/2 per step.
TEST(MovingBounds, AWallWithAPreviewHoldsInEveryCycle) {
  for (auto backend : kBackends) {
    for (unsigned seed = 1; seed <= 4; ++seed) {
      mpic::MpicParameters p;
      p.solver.backend = backend;
      p.constraints.position_upper.x() = 0.05;  // configured level; moved by the input
      mpic::Mpic mpc(p);
      const int Np = p.Np;
      const double offset = mpic::NormPolytope(p.constraints.norm_facets).offset;
      const double Ts = mpc.period(), v_max = offset * p.constraints.speed_limit;
      const double a_max = 0.9 * offset * p.constraints.acceleration_limit;
      mpc.reset(V3::Zero());
      auto in = mpc.makeInput();
      auto out = mpc.makeOutput();
      in.limits.assign(p.constraints, Np);
      in.holdReference(V3(0.1, 0, 0), V3::Zero(), V3::Zero());
      in.f_ext = V3(30.0, 0.0, 0.0);
      Wall wall(0.02, seed);
      // The preview: the wall's own future, drawn ahead (a ring of Np future positions).
      std::vector<double> future;
      for (int k = 0; k < Np; ++k) {
        wall.step(Ts, v_max, a_max);
        future.push_back(wall.w);
      }
      double worst = 0.0, closest = 1.0;
      int soft = 0;
      for (int cycle = 0; cycle < 3000; ++cycle) {
        for (int k = 0; k < Np; ++k) in.limits.position_upper(0, k) = future[k];
        mpc.update(in, out);
        ASSERT_TRUE(mpic::isSolved(out.status)) << mpic::toString(out.status);
        soft += out.status == mpic::Status::SolvedSoft;
        worst = std::max(worst, out.command.p.x() - future[0]);
        closest = std::min(closest, future[0] - out.command.p.x());
        EXPECT_NEAR(out.info.command_excess, std::max(0.0, out.command.p.x() - future[0]), 1e-12);
        future.erase(future.begin());
        wall.step(Ts, v_max, a_max);
        future.push_back(wall.w);
      }
      EXPECT_LE(worst, kTol) << mpic::toString(backend) << " seed " << seed;
      EXPECT_LT(closest, 1e-6) << "the push must hold the arm at the wall";
      // The plan's terminal row follows the wall's speed at the end of the preview; when the wall accelerates there,
      // the two discretizations can make the last step infeasible by micrometres: a soft solve, rare, which keeps
      // the command inside (checked above).
      EXPECT_LE(soft, 5) << mpic::toString(backend) << " seed " << seed;
    }
  }
}

// The same wall without a preview (one column: its level now, for every step): it gains on the command by about
// its own speed times the period each time it starts inward; that is reported (solved_soft), the command
// stays within the acceleration and speed limits, and the excess is the least the limits allow.
TEST(MovingBounds, AWallWithoutAPreviewIsFollowedWithinTheLimitsAndSaysSo) {
  mpic::MpicParameters p;
  p.constraints.position_upper.x() = 0.05;
  mpic::Mpic mpc(p);
  const double offset = mpic::NormPolytope(p.constraints.norm_facets).offset;
  const double Ts = mpc.period(), v_max = p.constraints.speed_limit, a_max = p.constraints.acceleration_limit;
  mpc.reset(V3::Zero());
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  in.limits.assign(p.constraints, 1);
  in.holdReference(V3(0.1, 0, 0), V3::Zero(), V3::Zero());
  in.f_ext = V3(30.0, 0.0, 0.0);
  Wall wall(0.02, 7);
  double worst = 0.0;
  int soft = 0;
  V3 v_prev = V3::Zero();
  for (int cycle = 0; cycle < 3000; ++cycle) {
    wall.step(Ts, offset * v_max, offset * a_max);
    in.limits.position_upper(0, 0) = wall.w;
    mpc.update(in, out);
    ASSERT_TRUE(mpic::isSolved(out.status));
    const double excess = out.command.p.x() - wall.w;
    if (excess > kTol) {
      ++soft;
      EXPECT_EQ(out.status, mpic::Status::SolvedSoft);
    }
    worst = std::max(worst, excess);
    EXPECT_LE(out.command.a.norm(), a_max * (1 + 1e-9));
    EXPECT_LE(out.command.v.norm(), v_max * (1 + 1e-9));
    EXPECT_LE((out.command.v - v_prev).norm(), a_max * Ts * (1 + 1e-9));
    v_prev = out.command.v;
  }
  EXPECT_GT(soft, 0);
  EXPECT_LE(worst, 2.0 * v_max * Ts) << "more than the wall gains in a period or two";
}

// A bound that jumps inward by 5 mm (faster than any arm follows): solved_soft while outside, braking and
// returning within the acceleration limit, inside again in about the time the limits give.
TEST(MovingBounds, ABoundThatJumpsInwardIsMetWithinTheAccelerationLimit) {
  for (auto backend : kBackends) {
    mpic::MpicParameters p;
    p.solver.backend = backend;
    p.constraints.position_upper.x() = 0.01;
    mpic::Mpic mpc(p);
    const double Ts = mpc.period(), a_max = p.constraints.acceleration_limit;
    mpc.reset(V3(0.01, 0, 0));
    auto in = mpc.makeInput();
    auto out = mpc.makeOutput();
    in.holdReference(V3(0.01, 0, 0), V3::Zero(), V3::Zero());
    in.limits.assign(p.constraints);
    in.limits.position_upper(0, 0) = 0.005;
    int outside = 0;
    double prev_excess = mpic::kInf;
    for (int k = 0; k < 500; ++k) {
      mpc.update(in, out);
      // ProxQP warm-started across the jump can run out of iterations (its known weakness, issue 9): the
      // fallback then holds the command where it is for that cycle, which the checks below still cover.
      if (backend != mpic::QpBackend::ProxQP) ASSERT_TRUE(mpic::isSolved(out.status)) << mpic::toString(out.status);
      EXPECT_LE(out.command.a.norm(), a_max * (1 + 1e-9));
      const double e = out.info.command_excess;
      if (e > kTol) {
        ++outside;
        if (backend != mpic::QpBackend::ProxQP) EXPECT_EQ(out.status, mpic::Status::SolvedSoft);
        EXPECT_LE(e, prev_excess + 1e-12) << "the excess never grows";
      }
      prev_excess = e;
    }
    EXPECT_LE(out.info.command_excess, kTol);
    // Accelerating all the way across 5 mm at 10 m/s² takes √(2 d / a) = 32 ms (the command may cross the bound
    // at speed and brake inside); the impedance's own approach is slower.
    EXPECT_GE(outside * Ts, std::sqrt(2.0 * 0.005 / a_max) - Ts);
    EXPECT_LE(outside * Ts, 0.5) << mpic::toString(backend);
  }
}

// A half-space whose normal turns while the arm is pushed against it (a wall that rotates about the start):
// the command stays on the right side in every cycle, and the backends agree.
TEST(MovingBounds, AHalfSpaceThatTurnsHoldsAndTheBackendsAgree) {
  std::vector<std::vector<V3>> commands;
  for (auto backend : kBackends) {
    mpic::MpicParameters p;
    p.solver.backend = backend;
    p.constraints.halfspaces = {{V3(1, 0, 0), 0.01}};
    mpic::Mpic mpc(p);
    mpc.reset(V3::Zero());
    auto in = mpc.makeInput();
    auto out = mpc.makeOutput();
    in.limits.assign(p.constraints);
    in.holdReference(V3::Zero(), V3::Zero(), V3::Zero());
    std::vector<V3> cmd;
    double worst = 0.0;
    for (int k = 0; k < 2000; ++k) {
      const double th = 0.5 * std::sin(2.0 * k * mpc.period());  // ±29°, slow enough to be followed
      const V3 n(std::cos(th), std::sin(th), 0.0);
      in.limits.halfspace_normals.col(0) = 2.0 * n;  // any length: d scales with it
      in.limits.halfspace_offsets(0, 0) = 2.0 * 0.01;
      in.f_ext = 30.0 * V3(1.0, 0.3, 0.0).normalized();
      mpc.update(in, out);
      ASSERT_TRUE(mpic::isSolved(out.status));
      worst = std::max(worst, n.dot(out.command.p) - 0.01);
      EXPECT_NEAR(out.info.command_excess, std::max(0.0, n.dot(out.command.p) - 0.01), 1e-12);
      cmd.push_back(out.command.p);
    }
    // The turning wall sweeps the pushed command with it: a rotation rate the preview does not show, so a
    // small excess is allowed only where the wall turns into the command.
    EXPECT_LE(worst, 2e-6) << mpic::toString(backend);
    commands.push_back(cmd);
  }
  for (std::size_t b = 1; b < commands.size(); ++b)
    for (std::size_t k = 0; k < commands[0].size(); ++k)
      ASSERT_NEAR((commands[b][k] - commands[0][k]).norm(), 0.0, 1e-7) << "backend " << b << " cycle " << k;
}

// Values left empty, or given equal to the configured ones, change nothing; a rejected field keeps the last
// accepted values and says so.
TEST(MovingBounds, EmptyOrConfiguredValuesChangeNothingAndBadValuesAreRejected) {
  mpic::MpicParameters p;
  p.constraints.position_upper = V3(0.01, 0.02, mpic::kInf);
  p.constraints.halfspaces = {{V3(1, 1, 0), 0.02}};
  p.constraints.velocity_halfspaces = {{V3(0, 1, 0), 0.05}};
  mpic::Mpic a(p), b(p);
  a.reset(V3::Zero());
  b.reset(V3::Zero());
  auto ia = a.makeInput(), ib = b.makeInput();
  auto oa = a.makeOutput(), ob = b.makeOutput();
  ib.limits.assign(p.constraints, p.Np);
  for (int k = 0; k < 400; ++k) {
    ia.f_ext = ib.f_ext = V3(40.0 * std::sin(0.01 * k), 35.0, 0.0);
    a.update(ia, oa);
    b.update(ib, ob);
    ASSERT_EQ(oa.status, ob.status);
    ASSERT_EQ(oa.command.p, ob.command.p);
  }
  // Rejected: a NaN level, a wrong shape, a zero normal. Each keeps the last accepted values.
  ib.limits.position_upper(0, 3) = std::nan("");
  EXPECT_EQ(b.update(ib, ob), mpic::Status::InvalidInput);
  EXPECT_EQ(b.constraintsAt(4).position_upper.x(), 0.01);
  ib.limits.position_upper.setConstant(0.0);
  ib.limits.position_upper.conservativeResize(3, 2);
  EXPECT_EQ(b.update(ib, ob), mpic::Status::InvalidInput);
  EXPECT_EQ(b.constraintsAt(1).position_upper.x(), 0.01);
  ib.limits.position_upper.resize(3, 0);
  ib.limits.halfspace_normals.setZero();
  EXPECT_EQ(b.update(ib, ob), mpic::Status::InvalidInput);
  EXPECT_EQ(b.constraintsAt(1).halfspaces[0].n, V3(1, 1, 0));
  ib.limits.clear();
  EXPECT_TRUE(mpic::isSolved(b.update(ib, ob)));
  EXPECT_NE(ob.status, mpic::Status::InvalidInput);
  // A level set to inf frees that side this cycle; the command then follows the push past the old level.
  ib.limits.assign(p.constraints);
  ib.limits.position_upper(0, 0) = mpic::kInf;
  ib.limits.halfspace_offsets(0, 0) = mpic::kInf;
  ib.f_ext = V3(40.0, 0.0, 0.0);
  for (int k = 0; k < 300; ++k) b.update(ib, ob);
  EXPECT_GT(ob.command.p.x(), 0.02);
  EXPECT_LE(ob.info.command_excess, kTol);
}

// applyTo for the first steps only (a controller's view of step 1) takes and checks only their columns: a NaN
// further down the preview leaves step 1 usable there, and is rejected for the whole preview.
TEST(MovingBounds, ApplyingTheFirstStepsChecksOnlyTheirColumns) {
  mpic::ConstraintParameters conf;
  conf.position_upper = V3(0.01, 0.02, mpic::kInf);
  conf.halfspaces = {{V3(1, 1, 0), 0.02}};
  const int Np = 10;
  mpic::ConstraintValues v;
  v.assign(conf, Np);
  for (int k = 0; k < Np; ++k) {
    v.position_upper(0, k) = 0.001 * (k + 1);
    v.halfspace_offsets(0, k) = 0.002 * (k + 1);
  }
  v.position_upper(1, 5) = std::nan("");
  v.halfspace_offsets(0, 7) = -mpic::kInf;  // an upper level of −inf admits nothing
  std::vector<mpic::ConstraintParameters> steps(Np, conf);
  ASSERT_TRUE(v.applyTo(conf, Np, steps.data(), 1));
  EXPECT_DOUBLE_EQ(steps[0].position_upper.x(), 0.001);
  EXPECT_DOUBLE_EQ(steps[0].halfspaces[0].d, 0.002);
  EXPECT_TRUE(v.applyTo(conf, Np, steps.data(), 5));
  EXPECT_DOUBLE_EQ(steps[4].position_upper.x(), 0.005);
  // Step 6 takes the NaN: the levels are rejected and keep what they had; so are the offsets once step 8 is taken.
  EXPECT_FALSE(v.applyTo(conf, Np, steps.data(), 6));
  EXPECT_EQ(steps[5].position_upper.x(), 0.01);
  EXPECT_DOUBLE_EQ(steps[5].halfspaces[0].d, 0.012);
  EXPECT_FALSE(v.applyTo(conf, Np, steps.data(), Np));
  EXPECT_EQ(steps[7].halfspaces[0].d, 0.02);
  // One column serves every step: it is checked whichever count.
  v.position_upper.resize(3, 1);
  v.position_upper.col(0) = V3(std::nan(""), 0.0, 0.0);
  EXPECT_FALSE(v.applyTo(conf, Np, steps.data(), 1));
}

// Only the fields that changed are applied again, and only their rows rewritten. An Mpic given a random sequence of
// values (fields changed, cleared or made NaN at random, the rest passed again as they were) poses, cycle by cycle,
// (1) the same QP as a fresh Mpic started from its state and given, once, the values it should hold (each field's
// last accepted one): the same bound levels at every step, the same rows and bounds, bit for bit; and (2) the same QP
// and command as one given the same values whose every level and offset changes its form each cycle (empty and the
// configured values, one column and Np equal columns: the same meaning), so that every field is applied again.
TEST(MovingBounds, OnlyTheChangedFieldsAreAppliedAgain) {
  mpic::MpicParameters p;
  p.constraints.position_lower = V3(-0.02, -0.03, -mpic::kInf);
  p.constraints.position_upper = V3(0.01, 0.02, mpic::kInf);
  p.constraints.velocity_lower = V3(-0.2, -0.2, -0.2);
  p.constraints.velocity_upper = V3(0.2, 0.2, 0.2);
  p.constraints.halfspaces = {{V3(1, 1, 0), 0.02}, {V3(0, 1, 1), 0.03}};
  p.constraints.velocity_halfspaces = {{V3(1, 0, 1), 0.1}};
  const int Np = p.Np;
  mpic::Mpic a(p), b(p);
  a.reset(V3::Zero());
  b.reset(V3::Zero());
  auto ia = a.makeInput(), ib = b.makeInput();
  auto oa = a.makeOutput(), ob = b.makeOutput();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  mpic::ConstraintValues v;  // this cycle's values, in their plain form (a field empty, or one column)
  v.clear();
  const auto level = [&](double lo, double hi) {
    return V3(lo + (hi - lo) * u(rng), lo + (hi - lo) * u(rng), lo + (hi - lo) * u(rng));
  };
  // The same meaning in the other form: an empty field as the configured values, one column as Np equal ones.
  const auto other = [&](const Eigen::MatrixXd& m, const Eigen::MatrixXd& configured) -> Eigen::MatrixXd {
    if (m.cols() == 0) return configured;
    return m.replicate(1, Np);
  };
  Eigen::MatrixXd conf_hd(2, 1), conf_vd(1, 1), conf_hn(3, 2), conf_vn(3, 1);
  conf_hd << 0.02, 0.03;
  conf_vd << 0.1;
  conf_hn << 1, 0, 1, 1, 0, 1;
  conf_vn << 1, 0, 1;
  mpic::ConstraintValues accepted;  // each field's last accepted value
  accepted.clear();
  int applied_changes = 0, rejected = 0, active = 0;
  for (int k = 0; k < 600; ++k) {
    const auto change = [&](auto& field, auto& kept, auto make) {
      const double r = u(rng);
      if (r < 0.05) {
        field = make();
        kept = field;
        ++applied_changes;
      } else if (r < 0.07) {
        field.resize(field.rows(), 0);
        kept = field;
      } else if (r < 0.075 && field.size() > 0) {
        field(0, 0) = std::nan("");
        ++rejected;
      }
    };
    // z has no position row (its configured bounds are infinite): its value stays so, as a fresh Mpic would have one.
    change(v.position_lower, accepted.position_lower,
           [&] { return Eigen::Matrix3Xd(level(-0.03, -0.005).cwiseProduct(V3(1, 1, mpic::kInf))); });
    change(v.position_upper, accepted.position_upper,
           [&] { return Eigen::Matrix3Xd(level(0.005, 0.03).cwiseProduct(V3(1, 1, mpic::kInf))); });
    change(v.velocity_lower, accepted.velocity_lower, [&] { return Eigen::Matrix3Xd(level(-0.3, -0.05)); });
    change(v.velocity_upper, accepted.velocity_upper, [&] { return Eigen::Matrix3Xd(level(0.05, 0.3)); });
    change(v.halfspace_normals, accepted.halfspace_normals,
           [&] { return Eigen::Matrix3Xd(Eigen::Matrix<double, 3, 2>::Random() + conf_hn); });
    change(v.halfspace_offsets, accepted.halfspace_offsets,
           [&] { return Eigen::MatrixXd(Eigen::Vector2d(0.01 + 0.02 * u(rng), 0.01 + 0.03 * u(rng))); });
    change(v.velocity_halfspace_normals, accepted.velocity_halfspace_normals,
           [&] { return Eigen::Matrix3Xd(Eigen::Vector3d::Random() + conf_vn); });
    change(v.velocity_halfspace_offsets, accepted.velocity_halfspace_offsets,
           [&] { return Eigen::MatrixXd(Eigen::Matrix<double, 1, 1>(0.05 + 0.1 * u(rng))); });
    ia.limits = v;
    ib.limits = v;
    if (k % 2) {
      ib.limits.position_lower = other(v.position_lower, p.constraints.position_lower);
      ib.limits.position_upper = other(v.position_upper, p.constraints.position_upper);
      ib.limits.velocity_lower = other(v.velocity_lower, p.constraints.velocity_lower);
      ib.limits.velocity_upper = other(v.velocity_upper, p.constraints.velocity_upper);
      ib.limits.halfspace_offsets = other(v.halfspace_offsets, conf_hd);
      ib.limits.velocity_halfspace_offsets = other(v.velocity_halfspace_offsets, conf_vd);
    }
    ia.f_ext = ib.f_ext = V3(45.0 * std::sin(0.013 * k), 40.0 * std::cos(0.007 * k), 20.0 * std::sin(0.02 * k));
    // The fresh Mpic holds the accepted values as its configuration (every value here is one column: the same at
    // every step), so its rows are built from them, not applied.
    mpic::MpicParameters pf = p;
    mpic::ConstraintParameters& c = pf.constraints;
    const auto take = [](const Eigen::Matrix3Xd& m, Eigen::Vector3d& to) {
      if (m.cols()) to = m.col(0);
    };
    take(accepted.position_lower, c.position_lower);
    take(accepted.position_upper, c.position_upper);
    take(accepted.velocity_lower, c.velocity_lower);
    take(accepted.velocity_upper, c.velocity_upper);
    for (int h = 0; h < 2; ++h) {
      if (accepted.halfspace_normals.cols()) c.halfspaces[h].n = accepted.halfspace_normals.col(h);
      if (accepted.halfspace_offsets.cols()) c.halfspaces[h].d = accepted.halfspace_offsets(h, 0);
    }
    if (accepted.velocity_halfspace_normals.cols())
      c.velocity_halfspaces[0].n = accepted.velocity_halfspace_normals.col(0);
    if (accepted.velocity_halfspace_offsets.cols())
      c.velocity_halfspaces[0].d = accepted.velocity_halfspace_offsets(0, 0);
    mpic::Mpic fresh(pf);
    fresh.reset(a.command().p, a.command().v, a.command().a);
    auto in_fresh = ia;
    in_fresh.limits.clear();
    auto out_fresh = fresh.makeOutput();
    fresh.update(in_fresh, out_fresh);
    ASSERT_EQ(a.update(ia, oa), b.update(ib, ob)) << k;
    ASSERT_EQ(a.constraintMatrix(), fresh.constraintMatrix()) << k;
    ASSERT_EQ(a.constraintLower(), fresh.constraintLower()) << k;
    ASSERT_EQ(a.constraintUpper(), fresh.constraintUpper()) << k;
    // The same QP from another start (the fresh one is cold): the same command and plan excess, to rounding.
    ASSERT_LE((oa.command.p - out_fresh.command.p).norm(), 1e-12) << k;
    ASSERT_NEAR(oa.info.plan_excess, out_fresh.info.plan_excess, 1e-12) << k;
    ASSERT_EQ(oa.command.p, ob.command.p) << k;
    ASSERT_EQ(oa.command.v, ob.command.v) << k;
    ASSERT_EQ(a.constraintMatrix(), b.constraintMatrix()) << k;
    ASSERT_EQ(a.constraintLower(), b.constraintLower()) << k;
    ASSERT_EQ(a.constraintUpper(), b.constraintUpper()) << k;
    for (int s = 1; s <= Np; ++s) {
      // Field-wise equality of every step's constraints (fields.hpp): levels, half-spaces, the rest as configured.
      const auto &ca = a.constraintsAt(s), &cb = b.constraintsAt(s), &cf = fresh.constraintsAt(s);
      ASSERT_TRUE(ca == cf) << k << " " << s << ": " << mpic::toString(ca) << " against " << mpic::toString(cf);
      ASSERT_TRUE(ca == cb) << k << " " << s << ": " << mpic::toString(ca) << " against " << mpic::toString(cb);
    }
    active += oa.info.active_constraints > 0;
  }
  // The premises: values changed and were rejected, and rows were active.
  EXPECT_GT(applied_changes, 100);
  EXPECT_GT(rejected, 5);
  EXPECT_GT(active, 100);
}

// The update skips values equal to the last ones it applied (a controller passes every field every cycle). One entry
// changed in place is applied, and so is the change back; a rejected value is rejected in every cycle it comes, and
// the one accepted before it stays.
TEST(MovingBounds, RepeatedValuesAreSkippedAndAnyChangeIsApplied) {
  mpic::MpicParameters p;
  p.constraints.position_upper = V3(0.01, 0.02, mpic::kInf);
  p.constraints.halfspaces = {{V3(1, 1, 0), 0.02}};
  mpic::Mpic mpc(p);
  mpc.reset(V3::Zero());
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  in.limits.assign(p.constraints, p.Np);
  for (int k = 0; k < 5; ++k) mpc.update(in, out);
  in.limits.position_upper(0, 3) = 0.008;
  in.limits.halfspace_offsets(0, 6) = 0.015;
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(mpic::isSolved(mpc.update(in, out)));
    EXPECT_EQ(mpc.constraintsAt(4).position_upper.x(), 0.008);
    EXPECT_EQ(mpc.constraintsAt(7).halfspaces[0].d, 0.015);
    EXPECT_EQ(mpc.constraintsAt(5).position_upper.x(), 0.01);
  }
  in.limits.position_upper(0, 3) = 0.01;
  EXPECT_TRUE(mpic::isSolved(mpc.update(in, out)));
  EXPECT_EQ(mpc.constraintsAt(4).position_upper.x(), 0.01);
  EXPECT_EQ(mpc.constraintsAt(7).halfspaces[0].d, 0.015);
  in.limits.position_upper(1, 2) = std::nan("");
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(mpc.update(in, out), mpic::Status::InvalidInput) << k;
    EXPECT_EQ(mpc.constraintsAt(3).position_upper.y(), 0.02);
  }
  in.limits.position_upper(1, 2) = 0.012;
  EXPECT_TRUE(mpic::isSolved(mpc.update(in, out)));
  EXPECT_NE(out.status, mpic::Status::InvalidInput);
  EXPECT_EQ(mpc.constraintsAt(3).position_upper.y(), 0.012);
  // One column for every step, then Np columns of the same values: the same steps either way.
  in.limits.assign(p.constraints, 1);
  in.limits.position_upper(0, 0) = 0.007;
  mpc.update(in, out);
  for (int k = 1; k <= p.Np; ++k) EXPECT_EQ(mpc.constraintsAt(k).position_upper.x(), 0.007) << k;
  in.limits.assign(p.constraints, p.Np);
  mpc.update(in, out);
  for (int k = 1; k <= p.Np; ++k) EXPECT_EQ(mpc.constraintsAt(k).position_upper.x(), 0.01) << k;
}

// Values given for a while and then no more: every step and row is back at the configured levels (and stays
// there: an update without values after one without values leaves them as they are).
TEST(MovingBounds, ClearedValuesRevertToTheConfiguredOnes) {
  mpic::MpicParameters p;
  p.constraints.position_upper = V3(0.01, 0.02, mpic::kInf);
  p.constraints.halfspaces = {{V3(1, 1, 0), 0.02}};
  mpic::Mpic a(p), b(p);
  a.reset(V3::Zero());
  b.reset(V3::Zero());
  auto ia = a.makeInput(), ib = b.makeInput();
  auto oa = a.makeOutput(), ob = b.makeOutput();
  ib.limits.assign(p.constraints);
  ib.limits.position_upper(0, 0) = 0.004;
  ib.limits.halfspace_offsets(0, 0) = 0.006;
  ia.f_ext = ib.f_ext = V3(40.0, 30.0, 0.0);
  for (int k = 0; k < 100; ++k) b.update(ib, ob);
  EXPECT_LE(ob.command.p.x(), 0.004 + kTol);
  ib.limits.clear();
  for (int k = 0; k < 300; ++k) {
    if (k == 1) {  // from the same state: the same commands
      a.reset(ob.command.p, ob.command.v, ob.command.a);
      b.reset(ob.command.p, ob.command.v, ob.command.a);
    }
    a.update(ia, oa);
    b.update(ib, ob);
    if (k == 0) continue;
    ASSERT_EQ(oa.status, ob.status) << k;
    ASSERT_LT((oa.command.p - ob.command.p).norm(), 1e-12) << k;
  }
  EXPECT_EQ(b.constraintsAt(1).position_upper, p.constraints.position_upper);
  EXPECT_EQ(b.constraintsAt(1).halfspaces[0].d, 0.02);
  EXPECT_GT(ob.command.p.x(), 0.005);  // the configured bound, not the given one
}

// After an impedance change (no ramp) the MPIC computes exactly what one configured with the new gains does
// from the same state: the rebuilt Hessian, residual map and factor are those of a fresh build.
// The dual backend takes the ramp's Hessian with a square root of its inverse from the structure (T⁻¹ L̄⁻ᵀ, no
// factor): with a diagonal R (the axes' problems too) and a full one (L_R⁻ᵀ mixes the axes).
TEST(ImpedanceChange, ARebuiltProblemEqualsAFreshOne) {
  for (auto backend :
       {mpic::QpBackend::Dual, mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::ProxQP})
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
// solved soft after the ramp, the ramped MPIC equals a fresh one configured with the gains it ramped to. For the
// active-set backends. ProxQP is left out: on this soft problem it ends at max_iterations or calls it infeasible in
// most cycles, ramped or fresh alike (4 of the 5 ramp cycles, and after it in turns), and the fallback it then
// takes shifts each MPIC's own previous plan, which differ (a_c up to 16 m/s² apart): not a fault of the ramp.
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

#include <mpic/controller.hpp>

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
