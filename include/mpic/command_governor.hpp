// The command governor: the corrections of the Cartesian command after its law — pulled back when it leads the TCP
// too far, pulled to what the joint limits let the arm reach, given way to the force in an active hold, restarted
// from the arm after a passive one — each as far as the bounds allow (its position excess never grows).
#pragma once

#include <Eigen/Core>

#include "mpic/cartesian_stage.hpp"
#include "mpic/limit_composer.hpp"
#include "mpic/safety_parameters.hpp"

namespace mpic {

class CommandGovernor {
 public:
  CommandGovernor() = default;
  /// `limits` (the bounds) and `law` (whose state follows each correction) must outlive the governor.
  CommandGovernor(const SafetyParameters& safety, double period, const LimitComposer& limits, CartesianStage& law)
      : safety_(safety), period_(period), limits_(&limits), law_(&law) {}

  /// How far along the segment from `from` to `to` the position excess over the current bounds does not grow,
  /// in [0, 1] (a convex set: bisection).
  double reachableFraction(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const;
  /// Moves `command` (and the law's state) toward (p, v) as far as its position excess does not grow; the
  /// velocity within the configured speed limit.
  void pull(CartesianCommand& command, const Eigen::Vector3d& p, const Eigen::Vector3d& v) const;
  /// A command that leads the TCP `p_tcp` by more than safety.max_tracking_error is pulled toward it.
  void pullLead(CartesianCommand& command, const Eigen::Vector3d& p_tcp) const;
  /// The active hold's command gives way to the force f_ext at safety.hold_yield_stiffness (while `trusted`; back
  /// to no offset otherwise), smoothly: within the speed limit the command leaves, the acceleration limit and the
  /// bounds (the law's state is left as it is).
  void yieldHold(CartesianCommand& command, const Eigen::Vector3d& f_ext, bool trusted);
  /// The hold gives way no more: the offset is dropped.
  void releaseHold();
  /// The controlled stop restarted from the arm: `last` pulled to the TCP p_tcp as far as the bounds allow, at
  /// the arm's velocity v_tcp where it got there (at rest where a bound stopped it); the law's state with it.
  CartesianCommand anchor(const CartesianCommand& last, const Eigen::Vector3d& p_tcp, const Eigen::Vector3d& v_tcp);

 private:
  SafetyParameters safety_;
  double period_ = kDefaultPeriod;
  const LimitComposer* limits_ = nullptr;
  CartesianStage* law_ = nullptr;
  Eigen::Vector3d hold_offset_ = Eigen::Vector3d::Zero();  // how far the active hold has given way to the force
  Eigen::Vector3d hold_rate_ = Eigen::Vector3d::Zero();    // and how fast it does
};

}  // namespace mpic
