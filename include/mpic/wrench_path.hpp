// The wrench path: from the wrist F/T sensor's reading to the force and moment at the TCP in base axes (bias, tool
// gravity, frames, a first-order filter), and the clamped feed-forward Jᵀw the joint tracker gets.
#pragma once

#include <Eigen/Core>
#include <string>

#include "mpic/fields.hpp"
#include "mpic/momentum_observer.hpp"
#include "mpic/robot_model.hpp"

namespace mpic {

/// Where the controller's external wrench comes from. Each goes through the same plausibility checks and fault
/// reaction (InputGuard::checkWrench; a repeated value counts as a stuck sensor only for the wrist sensor).
#define MPIC_WRENCH_SOURCE(E)                                                                                         \
  E(Sensor, "sensor", "a wrist F/T sensor at the flange: bias, tool weight and frames as configured")                 \
  E(Observer, "observer",                                                                                             \
    "the controller's momentum observer (wrench.observer) from q, q̇ and the link-side joint torque (or the torque " \
    "sent): no sensor needed; the tool's weight is in the model (its payload) and the observer takes its own bias, "  \
    "so neither the tool's weight nor wrench.bias is taken off")                                                      \
  E(Reported, "reported",                                                                                             \
    "a wrench the robot estimates itself (Franka's O_F_ext_hat_K): base axes, at the TCP, external only; the "        \
    "bias is still subtracted")
MPIC_ENUM(WrenchSource, MPIC_WRENCH_SOURCE)

/// The wrist F/T sensor's input path: bias, tool gravity, frames, filter, plausibility. The sensor sits at
/// the flange (the URDF's tool frame); the TCP is the model's tool offset from it. joint_feedforward: the
/// compliance is the MPIC's, so the tracker should follow q_c stiffly instead of leaving the push to its observer.
struct WrenchParameters {
#define MPIC_WRENCH_FIELDS(F)                                                                                         \
  F(WrenchSource, source, WrenchSource::Sensor, Range{}, "",                                                          \
    "sensor, observer or reported: where the wrench comes from")                                                      \
  F(MomentumObserverParameters, observer, {}, Range{}, "", "the momentum observer (source: observer)")                \
  F(bool, observer_measured_torque, true, Range{}, "",                                                                \
    "source observer: it takes the link-side joint torque measured (update's tau_measured; none is a rejected "       \
    "sample), its M without the model's rotor inertia, which is on the motor side of the torque sensor; false: the "  \
    "torque sent, its M with it")                                                                                     \
  F(bool, sensor_frame, true, Range{}, "",                                                                            \
    "source sensor: the wrench arrives in sensor axes (else base axes, at the TCP)")                                  \
  F(double, tool_mass, 0.0, Range::closedOpen(0, 100), "kg", "tool mass the controller believes")                     \
  F(Eigen::Vector3d, tool_com, Eigen::Vector3d::Zero(), Range::closed(-5, 5), "m",                                    \
    "tool centre of mass, sensor frame")                                                                              \
  F(Vector6d, bias, Vector6d::Zero(), Range::finite(), "N, N m", "sensor offset, subtracted first")                   \
  F(Eigen::Vector3d, gravity, (Eigen::Vector3d(0.0, 0.0, -9.81)), Range::finite(), "m/s²", "gravity, base frame")     \
  F(double, cutoff_frequency, 50.0, Range::atLeast(0), "Hz", "first-order low-pass on the wrench, 0 = off")           \
  F(double, force_limit, 500.0, Range::above(0), "N", "rated range: |f_i| beyond this is rejected")                   \
  F(double, moment_limit, 50.0, Range::above(0), "N m", "rated range: |m_i| beyond this is rejected")                 \
  F(double, force_slew_rate, 1e5, Range::above(0).orInf(), "N/s",                                                     \
    "|Δf_i| per second beyond this is rejected (200 N per 2 ms)")                                                     \
  F(double, moment_slew_rate, 2e4, Range::above(0).orInf(), "N m/s",                                                  \
    "|Δm_i| per second beyond this is rejected (40 N m per 2 ms)")                                                    \
  F(bool, joint_feedforward, true, Range{}, "", "feed the measured wrench forward to the joint tracker as Jᵀ w")      \
  F(double, feedforward_limit, 150.0, Range::above(0).orInf(), "N",                                                   \
    "the force fed forward is clamped to this norm, the moment to 0.1 m times it (a tool pinned between a bound and " \
    "a rigid surface would wind up)")
  MPIC_FIELDS(WrenchParameters, MPIC_WRENCH_FIELDS)
  static constexpr const char* kDoc = "F/T sensor input path: bias, tool gravity, frames, filter, plausibility.";
  void validate(const std::string& prefix = "") const;
};

/// From the validated reading to the processed wrench, every cycle: the bias and the tool's weight taken off,
/// sensor axes turned into base axes, the moment carried from the flange to the TCP, then the low-pass filter
/// (its first sample after a reset passes through). Allocation-free; the model is the controller's.
class WrenchPath {
 public:
  WrenchPath() = default;
  WrenchPath(const WrenchParameters& params, double period) : params_(params), period_(period) {}
  /// The filter restarts at the next sample.
  void reset();
  /// The wrench at the TCP in base axes for the reading `raw` (see WrenchParameters) with the flange's tool frame
  /// at orientation `R_tcp` (the TCP's, base frame); f, m are the filtered force [N] and moment [N m].
  void process(const Vector6d& raw, const Eigen::Matrix3d& R_tcp, const RobotModel& model);
  const Eigen::Vector3d& force() const { return filt_f_; }
  const Eigen::Vector3d& moment() const { return filt_m_; }
  /// Jᵀw of the wrench [f; m], its force clamped to feedforward_limit and its moment to 0.1 m times that [N m].
  VectorJ feedforwardTorque(const Matrix6J& J, const Eigen::Vector3d& f, const Eigen::Vector3d& m) const;
  const WrenchParameters& parameters() const { return params_; }

 private:
  WrenchParameters params_;
  double period_ = kDefaultPeriod;
  Eigen::Vector3d filt_f_ = Eigen::Vector3d::Zero(), filt_m_ = Eigen::Vector3d::Zero();
  bool started_ = false;
};

}  // namespace mpic
