// The input guard: every reading and reference checked before any stage uses it (finite, in range, plausible
// steps, not frozen), a rejected one replaced by a prediction (the last value, q integrated from q̇, q̇ dead-
// reckoned from the model), and how long each input has gone without an accepted sample.
#pragma once

#include <Eigen/Core>
#include <algorithm>

#include "mpic/controller_io.hpp"
#include "mpic/robot_model.hpp"
#include "mpic/safety_parameters.hpp"
#include "mpic/wrench_path.hpp"

namespace mpic {

/// Checks each cycle's inputs against the sensor model of SafetyParameters and WrenchParameters, keeps the last
/// accepted values (or their predictions) for the stages, and counts the cycles since each was last accepted.
/// Allocation-free; the model (URDF limits, dead reckoning) must outlive the guard.
class InputGuard {
 public:
  InputGuard() = default;
  InputGuard(RobotModel& model, const SafetyParameters& safety, const WrenchParameters& wrench, double period);
  /// Accepts (t, q, q̇) as the last readings and R_tcp (FK(q)) as the orientation to hold; no wrench yet (zero),
  /// no sample rejected.
  void reset(double t, const VectorJ& q, const VectorJ& qd, const Eigen::Matrix3d& R_tcp);
  /// Every input of one cycle, in order: time, joints, wrench, reference; InputFlag bits of the rejected ones. The
  /// reference's preview is copied into `in` (p_d, v_d, a_d) where accepted. `faulted`: a fault is latched (the
  /// joint checks change, see checkJoints); `tau_driving`: the torque that drives the dead reckoning of q̇.
  unsigned check(double t, const VectorJ& q, const VectorJ& qd, const Vector6d& wrench, const ControllerReference& ref,
                 bool faulted, const VectorJ& tau_driving, MpicInput& in);

  /// A time that is not finite, runs backwards or leaps ahead (> 100 periods and > 1 s) is rejected and not kept;
  /// one consistent with the previous raw stamp is taken as a re-synchronised clock.
  unsigned checkTime(double t);
  /// q and q̇ (a wrong length counts as NaN): finite, within the URDF limits plus joint_input_margin, a step from
  /// the prediction the velocity limit explains, q̇ within joint_velocity_factor of its limit (any finite q̇ once
  /// faulted), not frozen. A rejected q is predicted from q̇ (or its dead reckoning from the model driven by
  /// `tau_driving`); once faulted a reading within joint_resync_error of the prediction is believed again.
  unsigned checkJoints(const VectorJ& q, const VectorJ& qd, bool faulted, const VectorJ& tau_driving);
  /// Finite, within the rated range, a step within the slew rates, not stuck.
  unsigned checkWrench(const Vector6d& wrench);
  /// The preview (sizes as configured, finite, sane) into `in`, and the orientation (a rotation, a sane w_d).
  unsigned checkReference(const ControllerReference& ref, MpicInput& in);

  const VectorJ& q() const { return last_q_; }    //!< the last accepted q, or its prediction [rad]
  const VectorJ& qd() const { return last_qd_; }  //!< the last accepted q̇ [rad/s]
  /// The q̇ to damp with: the live one while it is accepted, else its dead reckoning [rad/s].
  const VectorJ& qdForDamping() const { return stale_qd_ > 0 ? pred_qd_ : last_qd_; }
  const Vector6d& wrench() const { return last_wrench_; }   //!< the last accepted wrench
  const Eigen::Matrix3d& R_d() const { return last_R_d_; }  //!< the last accepted orientation
  const Eigen::Vector3d& w_d() const { return last_w_d_; }  //!< and angular velocity [rad/s]
  int staleJointPositions() const { return stale_q_; }      //!< cycles since q was last accepted
  int staleJointVelocities() const { return stale_qd_; }    //!< cycles since q̇ was last accepted
  int staleWrench() const { return stale_w_; }              //!< cycles since the wrench was last accepted
  int staleCycles() const { return std::max({stale_q_, stale_qd_, stale_w_}); }
  bool wrenchTrusted() const { return stale_w_ == 0; }
  int liveCycles() const { return live_cycles_; }           //!< cycles in a row with q and q̇ accepted
  const VectorJ& velocityLimit() const { return qd_max_; }  //!< URDF q̇ limits (+inf where none) [rad/s]

 private:
  RobotModel* model_ = nullptr;
  SafetyParameters safety_;
  WrenchParameters wrench_;
  double period_ = kDefaultPeriod;
  VectorJ q_lower_, q_upper_, qd_max_;  // URDF limits
  VectorJ last_q_, last_qd_;
  VectorJ pred_qd_;  // q̇ dead-reckoned from the model while its readings are rejected
  VectorJ raw_q_, raw_qd_;
  Vector6d raw_wrench_ = Vector6d::Zero(), last_wrench_ = Vector6d::Zero();  // as received / last accepted
  Eigen::Matrix3d last_R_d_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d last_w_d_ = Eigen::Vector3d::Zero();
  int stale_q_ = 0, stale_qd_ = 0, stale_w_ = 0, live_cycles_ = 0;
  double last_t_ = 0.0, raw_t_ = 0.0;  // the last accepted stamp, the last as received
};

}  // namespace mpic
