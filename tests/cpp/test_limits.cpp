// Limits that move: per-cycle bound levels and half-spaces (with previews over the horizon). (Impedance changes,
// PFL and SSM: test_limits_changes.cpp.)
#include <gtest/gtest.h>

#include <cmath>
#include <mpic/errors.hpp>
#include <mpic/mpic.hpp>
#include <random>

namespace {

using V3 = Eigen::Vector3d;
constexpr double kTol = 1e-9;

const mpic::QpBackend kBackends[] = {mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog, mpic::QpBackend::Dual};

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

/// The same values in the other form: an empty field as the configured values, one column as Np equal ones.
mpic::ConstraintValues inTheOtherForm(const mpic::ConstraintValues& v, const mpic::MpicParameters& p) {
  const auto other = [&](const Eigen::MatrixXd& m, const Eigen::MatrixXd& configured) -> Eigen::MatrixXd {
    if (m.cols() == 0) return configured;
    return m.replicate(1, p.Np);
  };
  const mpic::ConstraintParameters& c = p.constraints;
  Eigen::MatrixXd hd(static_cast<Eigen::Index>(c.halfspaces.size()), 1);
  Eigen::MatrixXd vd(static_cast<Eigen::Index>(c.velocity_halfspaces.size()), 1);
  for (std::size_t h = 0; h < c.halfspaces.size(); ++h) hd(static_cast<Eigen::Index>(h), 0) = c.halfspaces[h].d;
  for (std::size_t h = 0; h < c.velocity_halfspaces.size(); ++h)
    vd(static_cast<Eigen::Index>(h), 0) = c.velocity_halfspaces[h].d;
  mpic::ConstraintValues o = v;
  o.position_lower = other(v.position_lower, c.position_lower);
  o.position_upper = other(v.position_upper, c.position_upper);
  o.velocity_lower = other(v.velocity_lower, c.velocity_lower);
  o.velocity_upper = other(v.velocity_upper, c.velocity_upper);
  o.halfspace_offsets = other(v.halfspace_offsets, hd);
  o.velocity_halfspace_offsets = other(v.velocity_halfspace_offsets, vd);
  return o;
}

/// `p` with the accepted values as its configuration (every value one column: the same at every step), so that a
/// fresh Mpic builds its rows from them instead of applying them.
mpic::MpicParameters configuredWith(mpic::MpicParameters pf, const mpic::ConstraintValues& accepted) {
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
  return pf;
}

/// `a` (values applied field by field), `b` (the same values in the other form) and `fresh` (configured with them)
/// pose the same QP in cycle k and give the same command.
void expectTheSameProblem(const mpic::Mpic& a, const mpic::Mpic& b, const mpic::Mpic& fresh, const mpic::MpicOutput& oa,
                          const mpic::MpicOutput& ob, const mpic::MpicOutput& out_fresh, int k) {
  const int Np = a.horizon();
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
}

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
      ASSERT_TRUE(mpic::isSolved(out.status)) << mpic::toString(out.status);
      EXPECT_LE(out.command.a.norm(), a_max * (1 + 1e-9));
      const double e = out.info.command_excess;
      if (e > kTol) {
        ++outside;
        EXPECT_EQ(out.status, mpic::Status::SolvedSoft);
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
  Eigen::MatrixXd conf_hn(3, 2), conf_vn(3, 1);  // the configured normals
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
    ib.limits = k % 2 ? inTheOtherForm(v, p) : v;
    ia.f_ext = ib.f_ext = V3(45.0 * std::sin(0.013 * k), 40.0 * std::cos(0.007 * k), 20.0 * std::sin(0.02 * k));
    // The fresh Mpic holds the accepted values as its configuration (every value here is one column: the same at
    // every step), so its rows are built from them, not applied.
    const mpic::MpicParameters pf = configuredWith(p, accepted);
    mpic::Mpic fresh(pf);
    fresh.reset(a.command().p, a.command().v, a.command().a);
    auto in_fresh = ia;
    in_fresh.limits.clear();
    auto out_fresh = fresh.makeOutput();
    fresh.update(in_fresh, out_fresh);
    ASSERT_EQ(a.update(ia, oa), b.update(ib, ob)) << k;
    expectTheSameProblem(a, b, fresh, oa, ob, out_fresh, k);
    if (::testing::Test::HasFatalFailure()) return;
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
