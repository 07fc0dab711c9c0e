// The external wrench without a wrist sensor: a generalized-momentum observer (De Luca and Mattone, ICRA 2005;
// Haddadin, De Luca and Albu-Schäffer, IEEE T-RO 33(6), 2017) on the controller's model, from the joint torque, q
// and q̇, mapped to the TCP by a damped pseudo-inverse of Jᵀ.
#pragma once

#include <Eigen/Core>
#include <string>

#include "mpic/fields.hpp"
#include "mpic/robot_model.hpp"

namespace mpic {

/// Sign convention: τ_ext is the torque the environment applies to the arm, so a force f pushing the TCP gives
/// τ_ext = J_vᵀ f and the estimated wrench is that f (base axes, at the TCP), as a wrist sensor's after the wrench
/// path. The torque `tau` the observer is given is the one acting on the links: the commanded torque (plus the
/// gravity a robot adds itself), or a link-side joint-torque reading.
struct MomentumObserverParameters {
#define MPIC_MOMENTUM_OBSERVER_FIELDS(F)                                                                             \
  F(Eigen::VectorXd, gain, Eigen::VectorXd::Constant(1, 150.0), Range::above(0), "1/s",                              \
    "K_O: ṙ = K_O (τ_ext − r), the estimate's bandwidth per joint (90 % rise 2.3 / K_O; one value or one per "  \
    "joint)")                                                                                                        \
  F(double, manipulability_threshold, 1e-3, Range::above(0), "m³",                                                   \
    "below this √det(J Jᵀ) the pseudo-inverse is damped and the wrench flagged near a singularity")                  \
  F(double, max_damping, 0.05, Range::atLeast(0), "m", "λmax of the damped pseudo-inverse (at zero manipulability)") \
  F(double, bias_time, 0.2, Range::atLeast(0), "s",                                                                  \
    "after a reset, the mean of r over this long at rest is taken as the model's bias and subtracted; 0: none")      \
  F(double, rest_speed, 0.01, Range::above(0), "rad/s",                                                              \
    "the arm is at rest for the bias while every |q̇| is below this")                                                 \
  F(double, bias_deadline, 0.5, Range::above(0), "s",                                                                \
    "the bias is taken within this long after a reset or not at all (a motion restarts its window until then)")
  MPIC_FIELDS(MomentumObserverParameters, MPIC_MOMENTUM_OBSERVER_FIELDS)
  static constexpr const char* kDoc = "Generalized-momentum observer: the external wrench from the joints.";
  void validate(const std::string& prefix = "") const;
};

/// r = K_O (M(q) q̇ − p₀ − ∫ (τ + C(q, q̇)ᵀ q̇ − g(q) + r) dt), integrated by forward Euler at the period: in continuous
/// time ṙ = K_O (τ_ext − r), a first-order estimate of the external joint torque, exact at steady state and free of
/// q̈. Allocation-free after construction; the model must outlive the observer.
class MomentumObserver {
 public:
  MomentumObserver() = default;
  /// Throws MpicError for an invalid parameter or a gain at which the Euler step is unstable (K_O · period >= 1).
  MomentumObserver(RobotModel& model, const MomentumObserverParameters& params, double period);
  /// From the state (q, q̇): r = 0, and the bias window starts again.
  void reset(const VectorJ& q, const VectorJ& qd);
  /// One period: the torque `tau` acted on the links over the last period [N m], (q, q̇) is the state now.
  void update(const VectorJ& q, const VectorJ& qd, const VectorJ& tau);
  /// The external joint torque, bias removed [N m].
  const VectorJ& externalTorque() const { return tau_ext_; }
  /// The external wrench [f; m] at the TCP, base axes, from the external torque by the damped pseudo-inverse of Jᵀ at
  /// the Jacobian J (the model's, at q) [N, N m]; near_singularity: damped.
  Vector6d wrench(const Matrix6J& J, bool* near_singularity = nullptr) const;
  /// Whether the bias is still being taken (the estimate is then r itself): at most bias_deadline after a reset.
  bool biasing() const { return bias_left_ > 0; }
  const VectorJ& bias() const { return bias_; }
  const MomentumObserverParameters& parameters() const { return params_; }

 private:
  RobotModel* model_ = nullptr;
  MomentumObserverParameters params_;
  double period_ = kDefaultPeriod;
  void restartBias();

  VectorJ gain_, p0_, integral_, r_, tau_ext_, bias_, bias_sum_;
  int settle_cycles_ = 0, bias_cycles_ = 0;  // r settling after a reset, then the bias window [cycles]
  int settle_left_ = 0, bias_left_ = 0, bias_count_ = 0;
  int deadline_cycles_ = 0, deadline_left_ = 0;  // the bias_deadline [cycles], what is left of it
};

}  // namespace mpic
