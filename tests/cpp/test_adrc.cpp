// Tracking differentiator, extended state observer, ADRC vs computed torque (spec §7; Eq. 2-3, 10-13).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <iostream>
#include <mpic/adrc.hpp>
#include <mpic/errors.hpp>
#include <mpic/robot_model.hpp>
#include <random>

namespace {

using mpic::Vector6d;

struct StepRun {
  double arrival = -1.0;  // first time |R1 − L| <= tol L [s]
  double max_acc = 0.0;
  double max_R1 = 0.0;
  int sign_changes_after = 0;  // of R̈1, once arrived
  double max_acc_after = 0.0;
};

StepRun runStep(double L, double r0, double h0, double period, double duration, double tol = 1e-6) {
  mpic::TrackingDifferentiator td(Vector6d::Constant(r0), h0, period, false);
  const Vector6d target = Vector6d::Constant(L);
  StepRun run;
  double last_sign = 0.0;
  for (int k = 1; k * period <= duration; ++k) {
    const double acc = td.update(target, Vector6d::Zero())[0];
    const double R1 = td.position()[0];
    run.max_acc = std::max(run.max_acc, std::abs(acc));
    run.max_R1 = std::max(run.max_R1, R1);
    if (run.arrival < 0.0 && std::abs(R1 - L) <= tol * L) run.arrival = k * period;
    if (run.arrival > 0.0 && k * period > run.arrival + 0.02) {
      run.max_acc_after = std::max(run.max_acc_after, std::abs(acc));
      // Sign changes above rounding level (1e-9 r0) would be chatter.
      const double s = acc > 1e-9 * r0 ? 1.0 : (acc < -1e-9 * r0 ? -1.0 : 0.0);
      if (s != 0.0 && last_sign != 0.0 && s != last_sign) ++run.sign_changes_after;
      if (s != 0.0) last_sign = s;
    }
  }
  return run;
}

TEST(TrackingDifferentiator, StepWithH0EqualTcIsNearTimeOptimal) {
  const double period = 0.002, r0 = 20.0;
  for (double L : {0.05, 0.5, 2.0}) {
    const StepRun run = runStep(L, r0, period, period, 3.0);
    const double t_min = 2.0 * std::sqrt(L / r0);  // bang-bang double integrator, |ü| <= r0
    EXPECT_LE(run.max_acc, r0 * (1.0 + 1e-12)) << "L = " << L;
    ASSERT_GT(run.arrival, 0.0) << "L = " << L;
    EXPECT_LE(run.arrival, t_min + 6 * period) << "L = " << L;
    EXPECT_GE(run.arrival, t_min - period) << "faster than time-optimal is impossible, L = " << L;
    EXPECT_LE(run.max_R1, L * (1.0 + 1e-5)) << "overshoot, L = " << L;
    EXPECT_EQ(run.sign_changes_after, 0) << "chatter once settled, L = " << L;
    EXPECT_LE(run.max_acc_after, 1e-9 * r0) << "L = " << L;
  }
}

TEST(TrackingDifferentiator, LargerH0IsSlowerWithoutOvershoot) {
  const double period = 0.002, r0 = 20.0, L = 0.5;
  const StepRun fast = runStep(L, r0, period, period, 4.0, 1e-3);
  for (double h0 : {0.02, 0.1, 0.3}) {
    const StepRun slow = runStep(L, r0, h0, period, 6.0, 1e-3);
    ASSERT_GT(slow.arrival, 0.0) << "h0 = " << h0;
    EXPECT_GT(slow.arrival, fast.arrival) << "h0 = " << h0;
    EXPECT_LE(slow.max_acc, r0 * (1.0 + 1e-12));
    EXPECT_LE(slow.max_R1, L * (1.0 + 1e-5)) << "h0 = " << h0;
    EXPECT_EQ(slow.sign_changes_after, 0) << "h0 = " << h0;
  }
  // The spec's figure: r0 = 20, h0 = 0.1, a 0.5 rad step settles (to 0.1 %) in about 0.94 s.
  const StepRun paper = runStep(L, r0, 0.1, period, 4.0, 1e-3);
  EXPECT_NEAR(paper.arrival, 0.94, 0.02);
}

double rampLag(double h0, bool feedforward, double v = 0.02, double period = 0.002) {
  mpic::TrackingDifferentiator td(Vector6d::Constant(20.0), h0, period, feedforward);
  double lag = 0.0;
  for (int k = 0; k * period <= 10.0; ++k) {
    const double t = k * period;
    td.update(Vector6d::Constant(v * t), Vector6d::Constant(v));
    lag = v * t - td.position()[0];  // against the present q_c
  }
  return lag;
}

TEST(TrackingDifferentiator, RampLagIsTwoH0VAndFeedforwardRemovesIt) {
  const double v = 0.02;
  for (double h0 : {0.05, 0.1, 0.2}) {
    EXPECT_NEAR(rampLag(h0, false, v), 2.0 * h0 * v, 0.01 * 2.0 * h0 * v) << "h0 = " << h0;  // spec §7
    EXPECT_LT(std::abs(rampLag(h0, true, v)), 1e-12) << "h0 = " << h0;
  }
}

TEST(TrackingDifferentiator, FeedforwardStillSmoothsASteps) {
  const double period = 0.002, r0 = 20.0, L = 0.5;
  mpic::TrackingDifferentiator td(Vector6d::Constant(r0), period, period, true);
  double max_acc = 0.0;
  for (int k = 0; k < 1000; ++k)
    max_acc = std::max(max_acc, std::abs(td.update(Vector6d::Constant(L), Vector6d::Zero())[0]));
  EXPECT_LE(max_acc, r0 * (1.0 + 1e-12));
  EXPECT_NEAR(td.position()[0], L, 1e-9);
}

TEST(ExtendedStateObserver, DiscreteStableForPaperValues) {
  mpic::ExtendedStateObserver eso(Vector6d::Constant(90.0), 0.002);
  for (int i = 0; i < 6; ++i) {
    EXPECT_LT(eso.spectralRadius(i), 1.0);
    EXPECT_NEAR(eso.spectralRadius(i), 1.0 - 0.002 * 90.0, 1e-3);  // triple eigenvalue 1 − period ω0
  }
  mpic::ExtendedStateObserver too_fast(Vector6d::Constant(1100.0), 0.002);
  EXPECT_GT(too_fast.spectralRadius(0), 1.0);
  mpic::AdrcParameters p;
  p.omega0 = Eigen::VectorXd::Constant(6, 90.0);
  p.omega0[3] = 1100.0;
  EXPECT_NO_THROW(p.validate());  // a valid bandwidth on its own, unstable at this period
  EXPECT_THROW(p.validatePeriod(0.002), mpic::MpicError);
}

// Double integrator q̈ = u + d under an observer-based loop; d constant, then slowly varying.
TEST(ExtendedStateObserver, ConvergesToDisturbanceOnDoubleIntegrator) {
  const double period = 0.002, w0 = 90.0;
  for (int variant = 0; variant < 2; ++variant) {
    mpic::ExtendedStateObserver eso(Vector6d::Constant(w0), period);
    double q = 0.1, qd = 0.0, worst = 0.0, bound = 0.0;
    for (int k = 0; k * period < 8.0; ++k) {
      const double t = k * period;
      const double d = variant == 0 ? 3.0 : 3.0 * std::sin(0.5 * t);
      const double ddot_max = variant == 0 ? 0.0 : 1.5;
      const Vector6d x3 = eso.disturbance();
      const double u = -100.0 * eso.position()[0] - 20.0 * eso.velocity()[0] - x3[0];
      if (t > 2.0) {
        worst = std::max(worst, std::abs(x3[0] - d));
        // Ramp-following error of a triple-pole observer: β2 ḋ / β3 = 3 ḋ / ω0, plus a step's worth.
        bound = 3.0 * ddot_max / w0 * 1.2 + 1e-6;
      }
      eso.update(Vector6d::Constant(q), Vector6d::Constant(u));
      // Exact integration of the plant over one period with u + d held.
      const double a = u + d;
      q += period * qd + 0.5 * period * period * a;
      qd += period * a;
    }
    EXPECT_LT(worst, bound) << (variant == 0 ? "constant" : "slowly varying") << " disturbance";
  }
}

// One joint: a link under gravity with viscous and Coulomb friction; the observer's model knows only
// the inertia, so x̂3 must converge to everything else.
TEST(ExtendedStateObserver, ConvergesToTrueDisturbanceOfASimulatedJoint) {
  const double period = 0.002, dt = 0.0005, I = 0.8, mgl = 4.0, b = 1.5, tc = 0.7;
  mpic::ExtendedStateObserver eso(Vector6d::Constant(90.0), period);
  double q = 0.0, qd = 0.0, worst = 0.0;
  for (int k = 0; k * period < 6.0; ++k) {
    const double t = k * period;
    const double q_ref = 0.4 * std::sin(0.3 * t);
    const double eta = 400.0 * (q_ref - eso.position()[0]) - 40.0 * eso.velocity()[0] - eso.disturbance()[0];
    const double tau = I * eta;
    const double d_true = -(mgl * std::sin(q) + b * qd + tc * std::tanh(qd / 0.01)) / I;
    if (t > 1.0) worst = std::max(worst, std::abs(eso.disturbance()[0] - d_true));
    eso.update(Vector6d::Constant(q), Vector6d::Constant(tau / I));
    for (int s = 0; s < 4; ++s) {  // plant at 2 kHz, torque held
      const double qdd = (tau - mgl * std::sin(q) - b * qd - tc * std::tanh(qd / 0.01)) / I;
      qd += dt * qdd;
      q += dt * qd;
    }
  }
  // d varies by |ḋ| ~ (mgl |q̇| + ...)/I; the estimate follows within a few % of its 5 rad/s² range.
  EXPECT_LT(worst, 0.25);
}

// ---- closed loop on a rigid-body plant that is not the controller's model -----------------------------

struct Plant {
  mpic::RobotModel model;
  Vector6d q, qd;
  // Unmodelled friction, of the order of a UR5's (smaller on the wrist joints) [N m s/rad], [N m].
  Vector6d viscous = (Vector6d() << 2.0, 2.0, 1.5, 0.5, 0.5, 0.5).finished();
  Vector6d coulomb = (Vector6d() << 1.5, 1.5, 1.0, 0.3, 0.3, 0.3).finished();
  explicit Plant(const mpic::RobotModel& m, const Vector6d& q0) : model(m), q(q0), qd(Vector6d::Zero()) {}
  void step(const Vector6d& tau, double dt) {
    Vector6d friction;
    for (int i = 0; i < 6; ++i) friction[i] = viscous[i] * qd[i] + coulomb[i] * std::tanh(qd[i] / 0.01);
    qd += dt * model.forwardDynamics(q, qd, tau - friction);
    q += dt * qd;
  }
};

template <typename Tracker>
double trackingRmse(Tracker& tracker, const mpic::RobotModel& truth, double* max_tau_ratio, const Vector6d& limit) {
  const double period = 0.002, dt = 0.001, T = 4.0;
  const Vector6d q0 = (Vector6d() << 0.2, -1.2, 1.5, -1.9, -1.57, 0.3).finished();
  const Vector6d amp = (Vector6d() << 0.3, 0.2, 0.25, 0.3, 0.3, 0.4).finished();
  const double w = 2.0 * M_PI * 0.4;
  Plant plant(truth, q0);
  tracker.reset(plant.q, plant.qd);
  mpic::JointTrackerInput in;
  mpic::JointTrackerOutput out;
  double sq = 0.0;
  int n = 0;
  *max_tau_ratio = 0.0;
  for (int k = 0; k * period < T; ++k) {
    const double t = k * period;
    const double s = 1.0 - std::exp(-t / 0.3);  // smooth start from rest
    in.q = plant.q;
    in.qd = plant.qd;
    in.q_c = q0 + amp * (s * std::sin(w * t));
    in.qd_c = amp * (s * w * std::cos(w * t) + std::exp(-t / 0.3) / 0.3 * std::sin(w * t));
    tracker.update(in, out);
    *max_tau_ratio = std::max(*max_tau_ratio, out.tau.cwiseAbs().cwiseQuotient(limit).maxCoeff());
    for (int i = 0; i < 2; ++i) plant.step(out.tau, dt);
    if (t > 1.0) {
      const Vector6d q_c_next = q0 + amp * ((1.0 - std::exp(-(t + period) / 0.3)) * std::sin(w * (t + period)));
      sq += (plant.q - q_c_next).squaredNorm();
      n += 6;
    }
  }
  return std::sqrt(sq / n);
}

TEST(ClosedLoop, AdrcTracksMarkedlyBetterThanComputedTorqueUnderModelError) {
  mpic::RobotModel controller_model(MPIC_UR5_URDF, "tool0");
  mpic::RobotModel truth(MPIC_UR5_URDF, "tool0");
  truth.addToolPayload(1.2, Eigen::Vector3d(0.0, 0.02, 0.15));  // welding rod the controller thinks is 0 kg
  controller_model.addToolPayload(0.4, Eigen::Vector3d(0.0, 0.0, 0.1));
  const Vector6d limit = controller_model.effortLimit();
  mpic::Adrc adrc(controller_model, mpic::AdrcParameters{}, 0.002, limit);
  mpic::ComputedTorque ct(controller_model, mpic::ComputedTorqueParameters{}, 0.002, limit);
  double sat_adrc = 0.0, sat_ct = 0.0;
  const double rmse_adrc = trackingRmse(adrc, truth, &sat_adrc, limit);
  const double rmse_ct = trackingRmse(ct, truth, &sat_ct, limit);
  std::cout << "[closed loop] joint RMSE: ADRC " << rmse_adrc << " rad, computed torque " << rmse_ct << " rad (ratio "
            << rmse_ct / rmse_adrc << ")\n";
  RecordProperty("rmse_adrc_rad", std::to_string(rmse_adrc));
  RecordProperty("rmse_computed_torque_rad", std::to_string(rmse_ct));
  EXPECT_LT(rmse_adrc, 0.2 * rmse_ct);
  EXPECT_LT(rmse_adrc, 4e-3);  // measured 2.9e-3: Coulomb reversals on the light wrist joints dominate
  EXPECT_LE(sat_adrc, 1.0);
  EXPECT_LE(sat_ct, 1.0);
}

TEST(Adrc, ResetIsBumpless) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  const Vector6d limit = model.effortLimit();
  mpic::Adrc adrc(model, mpic::AdrcParameters{}, 0.002, limit);
  const Vector6d q = (Vector6d() << 0.1, -1.0, 1.2, -1.5, -1.5, 0.2).finished();
  const Vector6d qd = Vector6d::Zero();
  mpic::JointTrackerInput in;
  in.q = q;
  in.qd = qd;
  in.q_c = q;
  in.qd_c = qd;
  mpic::JointTrackerOutput out;
  adrc.reset(q, qd);
  adrc.update(in, out);
  EXPECT_LT((out.tau - model.gravity(q)).norm(), 1e-9);
  const Vector6d applied = model.gravity(q) + Vector6d::Constant(3.0);
  adrc.reset(q, qd, applied);
  adrc.update(in, out);
  EXPECT_LT((out.tau - applied).norm(), 1e-9);
  // The paper's start: the observer at rest whatever is applied, so the first torque is the model's.
  mpic::AdrcParameters at_rest;
  at_rest.observer_bumpless_start = false;
  mpic::Adrc paper(model, at_rest, 0.002, limit);
  paper.reset(q, qd, applied);
  paper.update(in, out);
  EXPECT_LT((out.tau - model.gravity(q)).norm(), 1e-9);
}

TEST(Adrc, SaturatesAndFeedsTheAppliedTorqueToTheObserver) {
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  const Vector6d limit = Vector6d::Constant(5.0);
  mpic::Adrc adrc(model, mpic::AdrcParameters{}, 0.002, limit);
  const Vector6d q = (Vector6d() << 0.1, -1.0, 1.2, -1.5, -1.5, 0.2).finished();
  adrc.reset(q, Vector6d::Zero());
  mpic::JointTrackerInput in;
  in.q = q;
  in.q_c = q + Vector6d::Constant(1.0);  // far away: the law asks for far more than 5 N m
  mpic::JointTrackerOutput out;
  for (int k = 0; k < 500; ++k) {
    adrc.update(in, out);
    ASSERT_TRUE(out.tau.allFinite());
    ASSERT_LE(out.tau.cwiseAbs().maxCoeff(), 5.0);
    ASSERT_TRUE(out.saturated);
  }
  // The arm does not move (q held): with the applied torque fed in, x̂3 settles at what holds it there,
  // M̂⁻¹(n − τ_applied), instead of winding up.
  const Vector6d expected = model.massMatrix(q).llt().solve(model.nonlinearEffects(q, Vector6d::Zero()) - out.tau);
  EXPECT_LT((out.eso_disturbance - expected).cwiseAbs().maxCoeff(), 1e-3 * (1.0 + expected.cwiseAbs().maxCoeff()));
}

TEST(Adrc, RejectionScalesTheObservedDisturbanceItCancels) {
  // With a share of its disturbance cancelled, the torque differs from the full one by exactly the share left, M̂ x̂3;
  // the observer, fed the torque applied, still learns the whole disturbance.
  mpic::RobotModel model(MPIC_UR5_URDF, "tool0");
  const Vector6d limit = model.effortLimit();
  const Vector6d q = (Vector6d() << 0.1, -1.0, 1.2, -1.5, -1.5, 0.2).finished();
  const Vector6d push = (Vector6d() << 8.0, -5.0, 3.0, 1.0, -1.0, 0.5).finished();  // held still against it
  mpic::Adrc adrc(model, mpic::AdrcParameters{}, 0.002, limit);
  adrc.reset(q, Vector6d::Zero(), model.gravity(q) - push);
  mpic::JointTrackerInput in;
  in.q = q;
  in.q_c = q;
  mpic::JointTrackerOutput full, part;
  for (int k = 0; k < 50; ++k) adrc.update(in, full);
  ASSERT_GT(full.eso_disturbance_torque.norm(), 1.0);
  mpic::Adrc twin = adrc;
  twin.update(in, full);
  in.rejection = 0.25;
  adrc.update(in, part);
  const Vector6d left = 0.75 * full.eso_disturbance_torque;
  EXPECT_LT((part.tau_unsaturated - full.tau_unsaturated - left).cwiseAbs().maxCoeff(), 1e-6 * left.norm());
  in.rejection = std::nan("");  // not a share: the whole, never a NaN torque
  adrc.update(in, part);
  EXPECT_TRUE(part.tau.allFinite());
}

}  // namespace
