// Joint-level tracking: ADRC (Eq. 10-13; spec §7) — Han's tracking differentiator, a linear extended
// state observer and the model-feed-forward control law — and the computed-torque baseline (Eq. 2-3).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "mpic/fields.hpp"
#include "mpic/joint_tracker.hpp"
#include "mpic/robot_model.hpp"

namespace mpic {

/// Han's time-optimal synthesis function fhan(x1, x2, r, h) (spec §7): the acceleration, bounded by r,
/// that brings the discrete double integrator (x1, x2) with step h to the origin fastest.
double fhan(double x1, double x2, double r, double h);

/// ADRC settings, per joint where a vector. Defaults: the paper's r0, h0, ω0 (Sec. 5); ωc = ω0 / 3 (the
/// paper gives no kp, kd; bandwidth tuning kp = ωc², kd = 2 ωc puts the tracking loop well inside the
/// observer's bandwidth). Two departures from the paper, both on by default and both switchable: the TD
/// gets q̇_c fed forward (without it, it lags a ramp by 2 h0 q̇ — 0.2 s of motion with h0 = 0.1, spec §7),
/// and the TD's acceleration is fed forward in η, so the observer is left with the true disturbance only.
struct AdrcParameters {
#define MPIC_ADRC_FIELDS(F)                                                                                 \
  F(Eigen::VectorXd, r0, Eigen::VectorXd::Constant(1, 20.0), Range::above(0), "rad/s²",                     \
    "TD acceleration bound (one value for every joint, or one per joint)")                                  \
  F(double, h0, 0.1, Range::openClosed(0, 10), "s", "TD filter factor (linear-zone time constant)")         \
  F(bool, td_velocity_feedforward, true, Range{}, "", "TD on (R1 − q_c, R2 − q̇_c): removes its 2 h0 q̇ lag") \
  F(Eigen::VectorXd, omega0, Eigen::VectorXd::Constant(1, 90.0), Range::above(0), "rad/s",                  \
    "ESO bandwidth ω0: β = 3ω0, 3ω0², ω0³ (one value, or one per joint)")                                   \
  F(Eigen::VectorXd, omega_c, Eigen::VectorXd::Constant(1, 30.0), Range::above(0), "rad/s",                 \
    "tracking bandwidth: kp = ωc², kd = 2 ωc (one value, or one per joint)")                                \
  F(bool, acceleration_feedforward, true, Range{}, "", "add the TD's R̈1 to η (Eq. 12 has none: false)")     \
  F(bool, observer_bumpless_start, true, Range{}, "",                                                       \
    "reset with the applied torque starts x̂3 so the first torque equals it (false: x̂3 = 0, the paper's start)")
  MPIC_FIELDS(AdrcParameters, MPIC_ADRC_FIELDS)
  static constexpr const char* kDoc = "ADRC per joint (Eq. 10-13); defaults: the paper's r0, h0, ω0.";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
  /// The observer's and the tracking loop's discrete stability at `period`: period ω0 < 2, period ωc < 1.
  void validatePeriod(double period, const std::string& prefix = "") const;
};

/// Computed torque τ = M̂ (q̈_ref + kp e + kd ė) + Ĉ q̇ + Ĝ (Eq. 2-3), the comparison baseline.
struct ComputedTorqueParameters {
#define MPIC_COMPUTED_TORQUE_FIELDS(F)                                                      \
  F(Eigen::VectorXd, omega_c, Eigen::VectorXd::Constant(1, 30.0), Range::above(0), "rad/s", \
    "bandwidth: kp = ωc², kd = 2 ωc (one value, or one per joint)")
  MPIC_FIELDS(ComputedTorqueParameters, MPIC_COMPUTED_TORQUE_FIELDS)
  static constexpr const char* kDoc = "Computed torque (Eq. 2-3).";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
};

/// Han's tracking differentiator, per joint (Eq. 10).
class TrackingDifferentiator {
 public:
  TrackingDifferentiator(const VectorJ& r0, double h0, double period, bool velocity_feedforward);
  void reset(const VectorJ& R1, const VectorJ& R2);
  /// One period: advances (R1, R2) to now from the previous sample of q_c (and q̇_c with velocity
  /// feed-forward), then remembers this sample; returns R̈1 over the period. A step in q_c thus shows in
  /// R1 one period later, and a ramp q_c = v t is followed with the lag 2 h0 v + period · v without feed-forward.
  const VectorJ& update(const VectorJ& q_c, const VectorJ& qd_c);
  const VectorJ& position() const { return R1_; }
  const VectorJ& velocity() const { return R2_; }
  const VectorJ& acceleration() const { return acc_; }

 private:
  VectorJ r0_;
  double h0_, period_;
  bool ff_;
  VectorJ R1_, R2_, acc_, q_c_prev_, qd_c_prev_;
  bool have_prev_ = false;
};

/// Linear extended state observer per joint (Eq. 11): x̂1 ≈ q, x̂2 ≈ q̇, x̂3 ≈ d (total disturbance).
class ExtendedStateObserver {
 public:
  ExtendedStateObserver(const VectorJ& omega0, double period);
  void reset(const VectorJ& x1, const VectorJ& x2, const VectorJ& x3);
  /// One Euler step with the measurement q and the model acceleration f + b τ of the applied τ [rad/s²].
  void update(const VectorJ& q, const VectorJ& model_acceleration);
  const VectorJ& position() const { return x1_; }
  const VectorJ& velocity() const { return x2_; }
  const VectorJ& disturbance() const { return x3_; }
  /// Spectral radius of the discrete estimation-error dynamics of joint i (< 1: stable).
  double spectralRadius(int joint) const;

 private:
  VectorJ b1_, b2_, b3_;
  double period_;
  VectorJ x1_, x2_, x3_;
};

/// ADRC per joint (Eq. 10-13) on the controller's rigid-body model.
class Adrc final : public JointTracker {
 public:
  /// `model` must outlive the tracker. `torque_limit` [N m] per joint (> 0).
  Adrc(RobotModel& model, const AdrcParameters& params, double period, const VectorJ& torque_limit);
  /// From the measured state: TD at (q, q̇), ESO at (q, q̇). With `tau_applied` (the torque the arm gets now)
  /// x̂3 is set so the first torque equals it; without, x̂3 = 0 and the first torque is Ĝ + Ĉ q̇ (no bump
  /// for an arm under gravity compensation).
  void reset(const VectorJ& q, const VectorJ& qd) override;
  void reset(const VectorJ& q, const VectorJ& qd, const VectorJ& tau_applied) override;
  /// The TD and the ESO from the measured state and the applied torque (reset(q, q̇, τ)).
  void restartObserver(const VectorJ& q, const VectorJ& qd, const VectorJ& tau_applied) override {
    reset(q, qd, tau_applied);
  }
  void update(const JointTrackerInput& in, JointTrackerOutput& out) override;
  const AdrcParameters& parameters() const { return params_; }
  const TrackingDifferentiator& td() const { return td_; }
  const ExtendedStateObserver& eso() const { return eso_; }

 private:
  RobotModel& model_;
  AdrcParameters params_;
  double period_;
  VectorJ limit_, kp_, kd_;
  TrackingDifferentiator td_;
  ExtendedStateObserver eso_;
  MatrixJ M_;
  VectorJ n_, eta_, tau_;
};

/// Computed-torque control (Eq. 2-3) behind the same interface as Adrc; q̈_ref is the difference of q̇_c.
class ComputedTorque final : public JointTracker {
 public:
  ComputedTorque(RobotModel& model, const ComputedTorqueParameters& params, double period, const VectorJ& torque_limit);
  void reset(const VectorJ& q, const VectorJ& qd) override;
  /// No observer: as reset(q, q̇).
  void reset(const VectorJ& q, const VectorJ& qd, const VectorJ& /*tau_applied*/) override { reset(q, qd); }
  void update(const JointTrackerInput& in, JointTrackerOutput& out) override;

 private:
  RobotModel& model_;
  ComputedTorqueParameters params_;
  double period_;
  VectorJ limit_, kp_, kd_, qd_c_prev_;
  bool have_prev_ = false;
};

/// The tracker `type` on `model` (which must outlive it), configured from its parameters; throws MpicError.
std::unique_ptr<JointTracker> makeJointTracker(JointTrackerType type, RobotModel& model, const AdrcParameters& adrc,
                                               const ComputedTorqueParameters& computed_torque, double period,
                                               const VectorJ& torque_limit);

namespace detail {
/// Clamps each entry to ±limit; NaN becomes 0. Returns true when anything was clamped.
bool saturate(const VectorJ& in, const VectorJ& limit, VectorJ& out);
/// Clamps each entry to [lower, upper]; NaN becomes 0 (then clamped). Returns true when anything was clamped.
bool saturateBetween(const VectorJ& in, const VectorJ& lower, const VectorJ& upper, VectorJ& out);
}  // namespace detail

}  // namespace mpic
