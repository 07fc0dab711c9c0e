// Cartesian → joint space (Eq. 9): the MPIC's translational command plus an orientation task, mapped
// to a joint command q_c, q̇_c with damped least squares and closed on FK(q_c) so q_c never drifts.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "mpic/fields.hpp"
#include "mpic/robot_model.hpp"

namespace mpic {

/// Rotational impedance M ω̇ + D (ω − ω_d) + K log(R_c R_dᵀ) = m_ext, diagonal, in base-frame axes.
/// The paper holds the orientation (its MPC is only translational); this gives the held orientation a
/// stiffness a person can feel and bounds the moment the tool can exert.
struct OrientationParameters {
#define MPIC_ORIENTATION_FIELDS(F)                                                                                     \
  F(Eigen::Vector3d, M, (Eigen::Vector3d(0.05, 0.05, 0.05)), Range::above(0), "kg m²", "rotational inertia per axis")  \
  F(Eigen::Vector3d, D, (Eigen::Vector3d(2.0, 2.0, 2.0)), Range::above(0), "N m s/rad", "rotational damping per axis") \
  F(Eigen::Vector3d, K, (Eigen::Vector3d(20.0, 20.0, 20.0)), Range::above(0), "N m/rad",                               \
    "rotational stiffness per axis")                                                                                   \
  F(bool, compliant, true, Range{}, "", "false: R_c = R_d exactly, the measured moment is ignored")
  MPIC_FIELDS(OrientationParameters, MPIC_ORIENTATION_FIELDS)
  static constexpr const char* kDoc = "Rotational impedance M ω̇ + D (ω − ω_d) + K log(R_c R_dᵀ) = m_ext, diagonal.";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
};

struct JointMapParameters {
#define MPIC_JOINT_MAP_FIELDS(F)                                                                               \
  F(OrientationParameters, orientation, {}, Range{}, "", "the orientation task")                               \
  F(double, damping_max, 0.05, Range::closed(0, 1), "m", "DLS damping λ reached at w = 0 (twist units)")       \
  F(double, manipulability_threshold, 1e-3, Range::atLeast(0), "m³", "w = |det J| below which damping starts") \
  F(int, correction_iterations, 1, Range::closed(0, 10), "", "Newton steps of FK(q_c) onto (p_c, R_c) per cycle")
  MPIC_FIELDS(JointMapParameters, MPIC_JOINT_MAP_FIELDS)
  static constexpr const char* kDoc = "Cartesian → joint map (Eq. 9) settings.";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
};

/// Diagnostics of one joint-map update.
struct JointMapInfo {
  double manipulability = 0.0;     //!< w = |det J(q_c)| [m³]
  double damping = 0.0;            //!< DLS damping λ applied this cycle (0 away from singularities) [m]
  double position_error = 0.0;     //!< ‖p_c − FK_p(q_c)‖ after the correction [m]
  double orientation_error = 0.0;  //!< ‖log(R_c FK_R(q_c)ᵀ)‖ after the correction [rad]
  bool limited = false;            //!< a joint position or velocity limit was active this cycle
};

struct JointCommand {
  Vector6d q = Vector6d::Zero();                      //!< commanded joint position q_c [rad]
  Vector6d qd = Vector6d::Zero();                     //!< commanded joint velocity q̇_c [rad/s]
  Vector6d twist = Vector6d::Zero();                  //!< [v_c; ω_c] that q̇_c realises [m/s; rad/s]
  Eigen::Matrix3d R_c = Eigen::Matrix3d::Identity();  //!< commanded tool orientation
  Eigen::Vector3d w_c = Eigen::Vector3d::Zero();      //!< commanded angular velocity [rad/s]
  Eigen::Vector3d p_reach = Eigen::Vector3d::Zero();  //!< FK_p(q_c): the position the joint command reaches [m]
  Eigen::Vector3d v_reach = Eigen::Vector3d::Zero();  //!< J_v q̇_c: the velocity it realises [m/s]
  JointMapInfo info;
};

/// SO(3) logarithm as a rotation vector [rad]; well defined at the identity and near π.
Eigen::Vector3d rotationLog(const Eigen::Matrix3d& R);
/// SO(3) exponential of a rotation vector [rad].
Eigen::Matrix3d rotationExp(const Eigen::Vector3d& w);

/// Eq. 9 with the loop closed: predict q_c ← q_c + Ts q̇_c (the paper's integrator), then correct with
/// Newton steps q_c ← q_c + J⁺ [p_c − FK_p(q_c); log(R_c FK_R(q_c)ᵀ)], then q̇_c = J⁺ [v_c; ω_c], all with
/// the damped pseudo-inverse J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹, λ² = λmax² (1 − (w/w0)²) for w < w0, else J⁻¹.
class JointMap {
 public:
  /// `model` must outlive the map; it is used for FK and J only.
  JointMap(RobotModel& model, const JointMapParameters& params, double period);
  /// Joint limits q_c and q̇_c must respect (default: none). The Newton step and q̇_c are then solved as
  /// box-constrained least squares, not clipped, so the joint command stays exactly consistent.
  void setLimits(const Vector6d& q_lower, const Vector6d& q_upper, const Vector6d& qd_max);
  /// From the measured joints: q_c = q, R_c = FK_R(q), zero velocities (no bump).
  void reset(const Vector6d& q);
  /// One cycle. p_c, v_c: the MPIC/IC command [m, m/s]; R_d, w_d: orientation reference [-, rad/s];
  /// moment: external moment at the TCP, base frame [N m]. Never throws, allocates nothing.
  const JointCommand& update(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c, const Eigen::Matrix3d& R_d,
                             const Eigen::Vector3d& w_d, const Eigen::Vector3d& moment);
  /// The damped least-squares solution of J x = b; returns λ and writes w = |det J|.
  double solve(const Matrix6d& J, const Vector6d& b, Vector6d& x, double& manipulability) const;
  /// As solve(), within lo <= x <= hi (primal active set on the damped normal equations); returns λ and
  /// sets `active` when a bound binds.
  double solveBounded(const Matrix6d& J, const Vector6d& b, const Vector6d& lo, const Vector6d& hi, Vector6d& x,
                      double& manipulability, bool& active) const;
  const JointCommand& command() const { return cmd_; }
  const JointMapParameters& parameters() const { return params_; }

 private:
  RobotModel& model_;
  JointMapParameters params_;
  double Ts_;
  JointCommand cmd_;
  Matrix6d J_;
  Vector6d q_lower_, q_upper_, qd_max_;
  bool has_limits_ = false;
  Eigen::Vector3d p_;
  Eigen::Matrix3d R_;
};

}  // namespace mpic
