// The joint tracker's interface: what every tracker (ADRC, computed torque) sees and gives each cycle, and the
// calls the controller makes on it. Chosen at configuration (makeJointTracker in adrc.hpp).
#pragma once

#include <Eigen/Core>

#include "mpic/fields.hpp"
#include "mpic/robot_model.hpp"

namespace mpic {

#define MPIC_JOINT_TRACKER(E)                                 \
  E(Adrc, "adrc", "TD + ESO + model feed-forward (Sec. 2.3)") \
  E(ComputedTorque, "computed_torque", "Eq. 2-3, no observer")
MPIC_ENUM(JointTrackerType, MPIC_JOINT_TRACKER)

/// What a joint tracker sees each cycle: n values each (q̇, q̇_c and τ_ext may be left empty: zero).
struct JointTrackerInput {
  VectorJ q{};          //!< measured joint position [rad]
  VectorJ qd{};         //!< measured joint velocity [rad/s]
  VectorJ q_c{};        //!< commanded joint position [rad]
  VectorJ qd_c{};       //!< commanded joint velocity [rad/s]
  VectorJ tau_ext{};    //!< known external joint torque, e.g. Jᵀ w from the F/T sensor [N m]
  VectorJ tau_lower{};  //!< this cycle's torque bounds (a rate limit) [N m]; empty: ± the tracker's torque limits
  VectorJ tau_upper{};
  double rejection = 1.0;  //!< the share of its observed disturbance a tracker with an observer cancels, in [0, 1]
};

struct JointTrackerOutput {
  VectorJ tau{};                     //!< applied torque, within the limits [N m]
  VectorJ tau_unsaturated{};         //!< the law's torque before saturation [N m]
  VectorJ td_position{};             //!< TD R1 (or q_c for computed torque) [rad]
  VectorJ td_velocity{};             //!< TD R2 [rad/s]
  VectorJ td_acceleration{};         //!< TD R̈1 [rad/s²]
  VectorJ eso_position{};            //!< x̂1 [rad]
  VectorJ eso_velocity{};            //!< x̂2 [rad/s]
  VectorJ eso_disturbance{};         //!< x̂3, total disturbance as an acceleration [rad/s²]
  VectorJ eso_disturbance_torque{};  //!< M̂ x̂3: the disturbance as a joint torque [N m]
  bool saturated = false;            //!< some joint hit its torque limit
};

/// A joint tracker: follows (q_c, q̇_c) with a torque within its limits. update allocates nothing and never throws.
class JointTracker {
 public:
  virtual ~JointTracker() = default;
  /// Bumpless start from the measured state (q, q̇).
  virtual void reset(const VectorJ& q, const VectorJ& qd) = 0;
  /// As above, with the torque the arm gets now: a tracker with an observer starts it so that its first torque
  /// equals this one; one without ignores it.
  virtual void reset(const VectorJ& q, const VectorJ& qd, const VectorJ& tau_applied) = 0;
  /// A tracker with an observer restarts it (as reset with the applied torque) when the law above it changes and
  /// what it learnt no longer applies (a fault hold feeds forward less of the wrench); one without keeps its state.
  virtual void restartObserver(const VectorJ& /*q*/, const VectorJ& /*qd*/, const VectorJ& /*tau_applied*/) {}
  virtual void update(const JointTrackerInput& in, JointTrackerOutput& out) = 0;
};

}  // namespace mpic
