// The per-cycle MPIC update allocates nothing: this binary links a build of the core with
// EIGEN_RUNTIME_NO_MALLOC and assertions on, so Eigen aborts on an allocation while it is forbidden.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mpic/contact_estimator.hpp>
#include <mpic/controller.hpp>
#include <mpic/momentum_observer.hpp>
#include <mpic/mpic.hpp>
#include <mpic/robot_model.hpp>
#include <new>
#include <string>
#include <vector>

#include "chain_urdf.hpp"

// Eigen's guard sees only Eigen's own allocations. Every C++ `new` in the process (qpOASES' included, which it
// uses for its matrices and workspaces) comes through this replacement, which counts while `g_counting` is set.
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_news{0};
}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  return operator new(size);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

namespace {

// Counts the C++ allocations made while it lives.
struct CountNew {
  long start;
  CountNew() : start(g_news.load()) { g_counting = true; }
  ~CountNew() { g_counting = false; }
  long count() const { return g_news.load() - start; }
};

struct NoMalloc {
  NoMalloc() { Eigen::internal::set_is_malloc_allowed(false); }
  ~NoMalloc() { Eigen::internal::set_is_malloc_allowed(true); }
};

TEST(NoMalloc, GuardIsActive) {
  NoMalloc guard;
  EXPECT_DEATH(
      {
        Eigen::VectorXd v(100);
        (void)v;
      },
      "");
}

class MpicNoMalloc : public ::testing::TestWithParam<mpic::QpBackend> {};

// The bounds the pushes below run into: x <= 5 mm, |v| <= 0.02 m/s.
mpic::MpicParameters pushedIntoBounds() {
  mpic::MpicParameters p;
  p.constraints.position_upper.x() = 0.005;
  p.constraints.velocity_upper = Eigen::Vector3d::Constant(0.02);
  p.constraints.velocity_lower = Eigen::Vector3d::Constant(-0.02);
  return p;
}

TEST_P(MpicNoMalloc, UpdateAllocatesNothing) {
  mpic::MpicParameters p = pushedIntoBounds();
  p.solver.backend = GetParam();
  mpic::Mpic mpc(p);
  mpc.reset(Eigen::Vector3d::Zero());
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  in.holdReference(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  int statuses[8] = {0};
  long news = -1;
  {
    NoMalloc guard;
    CountNew counter;
    for (int k = 0; k < 1500; ++k) {  // free, pushed into the bounds, pushed away
      in.f_ext = Eigen::Vector3d(k < 300 ? 0.0 : (k < 1000 ? 40.0 : -40.0), 0.0, 0.0);
      mpc.update(in, out);
      ++statuses[static_cast<int>(out.status)];
    }
    // The soft path too: jump the command past the bound.
    mpc.reset(Eigen::Vector3d(0.02, 0, 0));
    in.f_ext.setZero();
    mpc.update(in, out);
    ++statuses[static_cast<int>(out.status)];
    news = counter.count();
  }
  // qpOASES allocates inside its own solves (its hot start takes temporaries from new[]: about 19 per solve here),
  // which mpic cannot avoid from outside; eiquadprog does not. Reported, not hidden (README, "Real time").
  if (GetParam() == mpic::QpBackend::qpOASES) {
    std::printf("[qpOASES] %ld C++ allocations inside the solves\n", news);
  } else {
    EXPECT_EQ(news, 0) << "C++ allocations inside the backend";
  }
  EXPECT_GT(statuses[static_cast<int>(mpic::Status::Solved)], 100);
  EXPECT_GT(statuses[static_cast<int>(mpic::Status::SolvedUnconstrained)], 100);
  EXPECT_EQ(out.status, mpic::Status::SolvedSoft);
}

// The split axes' structured interior point, first and after two backend iterations, on the same push (and its
// infeasible jump, which goes back to the backend).
TEST(MpicNoMalloc, InteriorPointAllocatesNothing) {
  for (const int after : {0, 2}) {
    mpic::MpicParameters p = pushedIntoBounds();
    p.solver.interior_point_horizon = 1;
    p.solver.interior_point_after = after;
    mpic::Mpic mpc(p);
    mpc.reset(Eigen::Vector3d::Zero());
    auto in = mpc.makeInput();
    auto out = mpc.makeOutput();
    in.holdReference(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    int interior = 0;
    long news = -1;
    {
      NoMalloc guard;
      CountNew counter;
      for (int k = 0; k < 1500; ++k) {
        in.f_ext = Eigen::Vector3d(k < 300 ? 0.0 : (k < 1000 ? 40.0 : -40.0), 0.0, 0.0);
        mpc.update(in, out);
        interior += out.info.interior_point_axes;
      }
      mpc.reset(Eigen::Vector3d(0.02, 0, 0));
      in.f_ext.setZero();
      mpc.update(in, out);
      news = counter.count();
    }
    EXPECT_EQ(news, 0) << after;
    EXPECT_GT(interior, after == 0 ? 100 : 10) << after;  // after two iterations: the hard cycles only
    EXPECT_EQ(out.status, mpic::Status::SolvedSoft) << after;
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, MpicNoMalloc,
                         ::testing::Values(mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog,
                                           mpic::QpBackend::Dual),
                         [](const auto& info) { return std::string(mpic::toString(info.param)); });

TEST(RobotModelNoMalloc, QueriesAllocateNothing) {
  mpic::RobotModel robot(MPIC_UR5_URDF, "tool0");
  mpic::Vector6d q = mpic::Vector6d::Constant(0.3), v = mpic::Vector6d::Constant(0.1);
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  NoMalloc guard;
  robot.massMatrix(q);
  robot.nonlinearEffects(q, v);
  robot.gravity(q);
  robot.jacobian(q);
  robot.forwardKinematics(q, p, R);
  robot.forwardDynamics(q, v, v);
  robot.coriolisTransposeTimes(q, v);
}

TEST(MomentumObserverNoMalloc, UpdateAndWrenchAllocateNothing) {
  mpic::RobotModel robot(MPIC_UR5_URDF, "tool0");
  mpic::MomentumObserver observer(robot, mpic::MomentumObserverParameters{}, 0.002);
  mpic::Vector6d q = mpic::Vector6d::Constant(0.3), v = mpic::Vector6d::Zero();
  observer.reset(q, v);
  const mpic::VectorJ tau = robot.gravity(q);
  const mpic::Matrix6J J = robot.jacobian(q);
  const CountNew news;
  NoMalloc guard;
  bool singular = false;
  double sum = 0.0;
  for (int k = 0; k < 300; ++k) {  // through the bias window and after it
    observer.update(q, v, tau);
    sum += observer.wrench(J, &singular).norm();
  }
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_EQ(news.count(), 0);
}

}  // namespace

namespace {

// The whole controller cycle — sensor path, MPIC, joint map, ADRC or computed torque — allocates nothing.
class ControllerNoMalloc : public ::testing::TestWithParam<int> {};

TEST_P(ControllerNoMalloc, UpdateAllocatesNothing) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  model.setToolOffset(Eigen::Vector3d(0.0, 0.0, 0.15));
  mpic::ControllerParameters p;
  p.cartesian_law = GetParam() == 2 ? mpic::CartesianLaw::ClampedImpedance : mpic::CartesianLaw::Mpic;
  p.joint_tracker = GetParam() == 1 ? mpic::JointTrackerType::ComputedTorque : mpic::JointTrackerType::Adrc;
  p.wrench.tool_mass = 0.5;
  const bool franka = GetParam() == 3;  // the observer as the source, gravity left to the robot, the rate limit
  if (franka) {
    p.wrench.source = mpic::WrenchSource::Observer;
    p.robot_adds_gravity = true;
    p.torque_rate_limit = 1000.0;
  }
  mpic::Controller c(model, p);
  const mpic::Vector6d q0 = (mpic::Vector6d() << 0.3, -1.2, 1.6, -1.9, -1.57, 0.0).finished();
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  model.forwardKinematics(q0, p0, R0);
  p.mpic.constraints.position_upper.x() = p0.x() + 0.005;
  c.configure(model, p);
  auto ref = c.makeReference();
  ref.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R0;
  auto out = c.makeOutput();
  // With the observer the wrench argument is ignored: the measured joint torque carries the push and the hostile
  // samples (a NaN in it is a rejected wrench sample).
  mpic::VectorJ tau(6);
  const auto update = [&](double t, const mpic::Vector6d& q, const mpic::Vector6d& qd, const mpic::Vector6d& w) {
    if (!franka) return c.update(t, q, qd, w, ref, out);
    tau = model.gravity(q);
    tau[0] += w[0] + w[2];
    return c.update(t, q, qd, w, tau, ref, out);
  };
  c.reset(0.0, q0, mpic::Vector6d::Zero());
  mpic::Vector6d w = mpic::Vector6d::Zero();
  int ok = 0;
  {
    NoMalloc guard;
    for (int k = 1; k < 1500; ++k) {
      w[0] = k < 300 ? 0.0 : (k < 1000 ? 40.0 : -40.0);
      w[2] = k == 700 ? std::nan("") : 0.0;  // a hostile sample on the way
      mpic::Vector6d q = q0;
      q[1] += 1e-4 * k;
      update(k * 0.002, q, mpic::Vector6d::Zero(), w);
      ok += out.tau.allFinite();
    }
    // A dead F/T sensor: the fault latches, the command brakes and the arm is held.
    w.setConstant(std::nan(""));
    for (int k = 1500; k < 1800; ++k) update(k * 0.002, q0, mpic::Vector6d::Zero(), w);
    // A joint encoder that freezes, then comes back: the passive hold, then the active one from the measured state.
    c.reset(1800 * 0.002, q0, mpic::Vector6d::Zero());
    w.setZero();
    mpic::Vector6d qd = mpic::Vector6d::Constant(0.01);
    for (int k = 1801; k < 2100; ++k) {
      mpic::Vector6d q = q0 + 0.002 * (std::min(k, 1850) - 1800) * qd;  // frozen from 1850 to 1900
      if (k > 1900) q = q0 + 0.002 * (k - 1850) * qd;
      update(k * 0.002, q, qd, w);
      ok += out.tau.allFinite();
    }
  }
  EXPECT_EQ(ok, 1499 + 299);
  EXPECT_EQ(out.status, mpic::ControllerStatus::Fault);
  EXPECT_EQ(out.fault_reason, mpic::FaultReason::JointPosition);
}

INSTANTIATE_TEST_SUITE_P(Variants, ControllerNoMalloc, ::testing::Values(0, 1, 2, 3));

}  // namespace

namespace {

// Limits that move: per-cycle levels with a preview, a half-space that turns (its rows of A rewritten, the backend
// refactoring), an impedance ramp (the Hessian rebuilt every cycle of it).
class MovingLimitsNoMalloc : public ::testing::TestWithParam<mpic::QpBackend> {};

TEST_P(MovingLimitsNoMalloc, UpdateAllocatesNothing) {
  mpic::MpicParameters p;
  p.solver.backend = GetParam();
  p.constraints.position_upper.x() = 0.01;
  p.constraints.halfspaces = {{Eigen::Vector3d(0, 1, 0), 0.01}};
  mpic::Mpic mpc(p);
  mpc.reset(Eigen::Vector3d::Zero());
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  in.limits.assign(p.constraints, p.Np);
  mpic::ImpedanceParameters soft = p.impedance;
  soft.K = Eigen::Vector3d(50, 50, 50);
  int solved = 0;
  long news = -1;
  {
    NoMalloc guard;
    CountNew counter;
    for (int k = 0; k < 1500; ++k) {
      for (int j = 0; j < p.Np; ++j) in.limits.position_upper(0, j) = 0.01 - 1e-5 * (k + j);
      const double th = 0.3 * std::sin(0.004 * k);
      in.limits.halfspace_normals.col(0) = Eigen::Vector3d(std::sin(th), std::cos(th), 0.0);
      in.f_ext = Eigen::Vector3d(30.0, 30.0, 0.0);
      if (k == 500) mpc.setImpedance(soft, 0.2);
      if (k == 1000) mpc.setImpedance(p.impedance, p.R, 0.0);
      mpc.update(in, out);
      solved += mpic::isSolved(out.status);
    }
    news = counter.count();
  }
  EXPECT_EQ(solved, 1500);
  // qpOASES allocates inside its own solves (its hot start takes temporaries from new[]: about 19 per solve here),
  // which mpic cannot avoid from outside; eiquadprog does not. Reported, not hidden (README, "Real time").
  if (GetParam() == mpic::QpBackend::qpOASES) {
    std::printf("[qpOASES] %ld C++ allocations inside the solves\n", news);
  } else {
    EXPECT_EQ(news, 0) << "C++ allocations inside the backend";
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, MovingLimitsNoMalloc,
                         ::testing::Values(mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog,
                                           mpic::QpBackend::Dual),
                         [](const auto& info) { return std::string(mpic::toString(info.param)); });

// The force in the prediction: an environment model that moves every cycle (the Hessian rebuilt), the contact-force
// rows binding, and the contact estimator in front of it.
class ContactNoMalloc : public ::testing::TestWithParam<mpic::QpBackend> {};

TEST_P(ContactNoMalloc, UpdateAllocatesNothing) {
  mpic::MpicParameters p;
  p.solver.backend = GetParam();
  p.constraints.force_limit = Eigen::Vector3d(30.0, mpic::kInf, mpic::kInf);
  mpic::Mpic mpc(p);
  mpc.reset(Eigen::Vector3d::Zero());
  auto in = mpc.makeInput();
  auto out = mpc.makeOutput();
  in.holdReference(Eigen::Vector3d(0.1, 0.0, 0.0), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  mpic::ContactEstimator est(mpic::ContactParameters{}, mpc.period(), 50.0);
  int solved = 0;
  long news = -1;
  {
    NoMalloc guard;
    CountNew counter;
    for (int k = 0; k < 1000; ++k) {
      const double x = mpc.command().p.x();  // a 5 kN/m spring at x = 0
      in.f_ext = Eigen::Vector3d(x > 0.0 ? -5000.0 * x : 0.0, 0.0, 0.0);
      est.update(mpc.command().p, mpc.command().v, in.f_ext, in.environment);
      if (k % 2 == 0) in.environment.stiffness.x() = 4000.0 + 2000.0 * std::sin(0.01 * k);  // moving: rebuilds
      mpc.update(in, out);
      solved += mpic::isSolved(out.status);
    }
    news = counter.count();
  }
  EXPECT_GT(solved, 900);
  if (GetParam() == mpic::QpBackend::qpOASES) {
    std::printf("[qpOASES] %ld C++ allocations inside the solves\n", news);
  } else {
    EXPECT_EQ(news, 0) << "C++ allocations inside the backend";
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, ContactNoMalloc,
                         ::testing::Values(mpic::QpBackend::qpOASES, mpic::QpBackend::Eiquadprog,
                                           mpic::QpBackend::Dual),
                         [](const auto& info) { return std::string(mpic::toString(info.param)); });

// The controller with every per-cycle source on: the caller's moving wall, PFL along a direction and in every
// direction, SSM with a person walking in (keep-out normals renewed), an impedance ramp.
TEST(ControllerLimitsNoMalloc, UpdateAllocatesNothing) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  model.setToolOffset(Eigen::Vector3d(0.0, 0.0, 0.15));
  const mpic::Vector6d q0 = (mpic::Vector6d() << 0.3, -1.2, 1.6, -1.9, -1.57, 0.0).finished();
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  model.forwardKinematics(q0, p0, R0);
  for (int variant = 0; variant < 2; ++variant) {
    mpic::ControllerParameters p;
    p.mpic.constraints.position_upper.x() = p0.x() + 0.01;
    p.pfl.enabled = true;
    p.pfl.direction = variant == 0 ? Eigen::Vector3d(1, 0, 0) : Eigen::Vector3d::Zero();
    p.ssm.points = 2;
    mpic::Controller c(model, p);
    auto ref = c.makeReference();
    ref.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    ref.R_d = R0;
    ref.limits.position_upper.setConstant(3, p.mpic.Np, mpic::kInf);
    ref.human_velocities.setZero(3, 2);
    auto out = c.makeOutput();
    c.reset(0.0, q0, mpic::Vector6d::Zero());
    mpic::ImpedanceParameters soft = p.mpic.impedance;
    soft.K = Eigen::Vector3d(50, 50, 50);
    int ok = 0;
    {
      NoMalloc guard;
      for (int k = 1; k < 1500; ++k) {
        for (int j = 0; j < p.mpic.Np; ++j) ref.limits.position_upper(0, j) = p0.x() + 0.01 - 1e-5 * (k + j);
        ref.human_points.col(0) = p0 + Eigen::Vector3d(1.5 - 0.0008 * k, 0.3 * std::sin(0.01 * k), 0.0);
        ref.human_velocities.col(0) = Eigen::Vector3d(-0.4, 0.0, 0.0);
        ref.human_points.col(1).setConstant(mpic::kInf);  // nobody at the second slot
        if (k == 700) c.setImpedance(soft, 0.2);
        mpic::Vector6d w = mpic::Vector6d::Zero();
        w[0] = k > 300 ? 30.0 : 0.0;
        c.update(k * 0.002, q0, mpic::Vector6d::Zero(), w, ref, out);
        ok += out.tau.allFinite() && std::isfinite(out.pfl_speed_limit) && std::isfinite(out.ssm_speed_limit);
      }
    }
    EXPECT_EQ(ok, 1499) << variant;
  }
}

// The energy tank binding: a reference that runs on past a bound (it waits, then catches up) and a stiffness raised
// while the command is displaced (the ramp stretches).
TEST(EnergyTankNoMalloc, UpdateAllocatesNothing) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  model.setToolOffset(Eigen::Vector3d(0.0, 0.0, 0.15));
  const mpic::Vector6d q0 = (mpic::Vector6d() << 0.3, -1.2, 1.6, -1.9, -1.57, 0.0).finished();
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  model.forwardKinematics(q0, p0, R0);
  mpic::ControllerParameters p;
  p.mpic.constraints.position_upper.x() = p0.x() + 0.005;
  p.tank.initial = 0.06;
  p.tank.minimum = 0.05;
  mpic::Controller c(model, p);
  auto ref = c.makeReference();
  ref.R_d = R0;
  auto out = c.makeOutput();
  c.reset(0.0, q0, mpic::Vector6d::Zero());
  mpic::ImpedanceParameters stiff = p.mpic.impedance;
  stiff.K *= 4.0;
  double ramp_pace = 1.0, reference_pace = 1.0;
  {
    NoMalloc guard;
    for (int k = 1; k < 1500; ++k) {
      const double x = std::min(k, 700) * 0.002 * 0.05;  // out to 70 mm past the start at 0.05 m/s, then held
      for (int j = 0; j < p.mpic.Np; ++j) {
        ref.p_d.col(j) = p0 + Eigen::Vector3d(x + (k < 700 ? j * 0.002 * 0.05 : 0.0), 0.0, 0.0);
        ref.v_d.col(j) = Eigen::Vector3d(k < 700 ? 0.05 : 0.0, 0.0, 0.0);
        ref.a_d.col(j).setZero();
      }
      if (k == 800) c.setImpedance(stiff, 0.1);
      mpic::Vector6d w = mpic::Vector6d::Zero();
      w[0] = k > 1000 ? -20.0 : 0.0;
      c.update(k * 0.002, q0, mpic::Vector6d::Zero(), w, ref, out);
      ramp_pace = std::min(ramp_pace, out.tank.ramp_pace);
      reference_pace = std::min(reference_pace, out.tank.reference_pace);
    }
  }
  EXPECT_LT(reference_pace, 1.0);
  EXPECT_LT(ramp_pace, 1.0);
  EXPECT_GT(out.tank.ramp_delay, 0.0);
  EXPECT_GT(out.tank.reference_delay, 0.0);
  EXPECT_TRUE(out.tau.allFinite());
}

}  // namespace

namespace {

// The whole cycle allocates nothing for every n the arms give: 6 (UR5), 7 (Panda, fingers locked; the posture task
// in the null space) and 6 with continuous joints (Kinova).
struct ArmCase {
  const char* name;
  const char* urdf;
  const char* tool;
  std::vector<double> q;
};

class ArmNoMalloc : public ::testing::TestWithParam<ArmCase> {};

TEST_P(ArmNoMalloc, UpdateAllocatesNothing) {
  const ArmCase& arm = GetParam();
  mpic::RobotModel model(std::string(MPIC_ROBOTS_DIR) + "/" + arm.urdf, arm.tool);
  model.setToolOffset(Eigen::Vector3d(0.0, 0.0, 0.15));
  const int n = model.dof();
  mpic::VectorJ q0(n);
  for (int i = 0; i < n; ++i) q0[i] = arm.q[static_cast<std::size_t>(i)];
  mpic::ControllerParameters p;
  p.safety.reach_margin = -1.0;
  mpic::Controller c(model, p);
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  model.forwardKinematics(q0, p0, R0);
  auto ref = c.makeReference();
  ref.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R0;
  auto out = c.makeOutput();
  c.reset(0.0, q0, mpic::VectorJ::Zero(n));
  mpic::Vector6d w = mpic::Vector6d::Zero();
  int ok = 0;
  {
    NoMalloc guard;
    for (int k = 1; k < 800; ++k) {
      w[1] = k < 200 ? 0.0 : 20.0;
      mpic::VectorJ q = q0;
      q[1] += 1e-5 * k;
      c.update(k * 0.002, q, mpic::VectorJ::Zero(n), w, ref, out);
      ok += out.tau.allFinite() && out.tau.size() == n;
    }
  }
  EXPECT_EQ(ok, 799);
}

// n = kMaxJoints = 8, the largest arm: a synthetic chain (no URDF of example-robot-data has 8 joints).
TEST(ChainNoMalloc, EightJointsAllocateNothing) {
  mpic::RobotModel model(mpic_test::chainUrdf(::testing::TempDir() + "/chain8.urdf", 8), "tool");
  mpic::VectorJ q0(8);
  q0 << 0.1, 0.6, -0.2, 0.9, 0.3, 0.7, -0.4, 0.5;
  mpic::ControllerParameters p;
  mpic::Controller c(model, p);
  Eigen::Vector3d p0;
  Eigen::Matrix3d R0;
  model.forwardKinematics(q0, p0, R0);
  auto ref = c.makeReference();
  ref.holdReference(p0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ref.R_d = R0;
  auto out = c.makeOutput();
  c.reset(0.0, q0, mpic::VectorJ::Zero(8));
  mpic::Vector6d w = mpic::Vector6d::Zero();
  int ok = 0;
  {
    NoMalloc guard;
    for (int k = 1; k < 500; ++k) {
      w[1] = k < 100 ? 0.0 : 5.0;
      c.update(k * 0.002, q0, mpic::VectorJ::Zero(8), w, ref, out);
      ok += out.tau.allFinite() && out.tau.size() == 8;
    }
  }
  EXPECT_EQ(ok, 499);
}

INSTANTIATE_TEST_SUITE_P(
    Arms, ArmNoMalloc,
    ::testing::Values(
        ArmCase{"ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", {0.3, -1.2, 1.6, -1.9, -1.57, 0.0}},
        ArmCase{"panda", "panda_description/urdf/panda.urdf", "panda_hand_tcp", {0.0, 0.3, 0.0, -2.2, 0.0, 2.5, 0.785}},
        ArmCase{"kinova",
                "kinova_description/robots/kinova.urdf",
                "j2s6s200_end_effector",
                {-1.216, 4.461, 0.8, 0.576, 0.692, -2.678}}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
