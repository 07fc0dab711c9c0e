// Cartesian → joint space (Eq. 9): the MPIC's translational command plus an orientation task, mapped
// to a joint command q_c, q̇_c with damped least squares and closed on FK(q_c) so q_c never drifts.
#pragma once

#include <Eigen/Cholesky>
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

/// The posture of a redundant arm (n > 6): a joint-space impedance D_n q̇ + K_n (q − q_rest) = 0 toward a rest
/// posture, with a push out of the joint limits' margins, realised in the dynamically consistent null space of
/// the tool task (inertia-weighted pseudo-inverse), so it never moves the TCP. Unused for n = 6.
struct PostureParameters {
#define MPIC_POSTURE_FIELDS(F)                                                                                        \
  F(Eigen::VectorXd, rest, {}, Range::finite(), "rad", "rest posture, one value per joint; empty: the pose at reset") \
  F(Eigen::VectorXd, stiffness, Eigen::VectorXd::Constant(1, 10.0), Range::atLeast(0), "N m/rad",                     \
    "K_n toward the rest posture (one value, or one per joint); 0: no posture task")                                  \
  F(Eigen::VectorXd, damping, Eigen::VectorXd::Constant(1, 5.0), Range::above(0), "N m s/rad",                        \
    "D_n (one value, or one per joint): the posture converges at the rate K_n / D_n")                                 \
  F(double, limit_margin, 0.15, Range::atLeast(0), "rad", "joint-limit avoidance acts this close to a limit")         \
  F(double, limit_gain, 2.0, Range::atLeast(0), "1/s", "rate at which it pushes a joint out of that margin")          \
  F(double, max_velocity, 0.3, Range::above(0), "rad/s", "bound on each joint's null-space velocity")                 \
  F(double, max_acceleration, 1.0, Range::above(0), "rad/s²",                                                         \
    "bound on its rate of change: the posture starts and stops smoothly, so the joints follow it closely")
  MPIC_FIELDS(PostureParameters, MPIC_POSTURE_FIELDS)
  static constexpr const char* kDoc = "Null-space posture of a redundant arm (n > 6).";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
};

struct JointMapParameters {
#define MPIC_JOINT_MAP_FIELDS(F)                                                                         \
  F(OrientationParameters, orientation, {}, Range{}, "", "the orientation task")                         \
  F(PostureParameters, posture, {}, Range{}, "", "null-space posture (arms with more than 6 joints)")    \
  F(double, damping_max, 0.05, Range::closed(0, 1), "m", "DLS damping λ reached at w = 0 (twist units)") \
  F(double, manipulability_threshold, 1e-3, Range::atLeast(0), "m³",                                     \
    "w = |det J| (√det J Jᵀ for n > 6) below which damping starts")                                      \
  F(int, correction_iterations, 1, Range::closed(0, 10), "", "Newton steps of FK(q_c) onto (p_c, R_c) per cycle")
  MPIC_FIELDS(JointMapParameters, MPIC_JOINT_MAP_FIELDS)
  static constexpr const char* kDoc = "Cartesian → joint map (Eq. 9) settings.";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
};

/// Diagnostics of one joint-map update.
struct JointMapInfo {
  double manipulability = 0.0;     //!< w = |det J(q_c)|, √det(J Jᵀ) for n > 6 [m³]
  double damping = 0.0;            //!< DLS damping λ applied this cycle (0 away from singularities) [m]
  double position_error = 0.0;     //!< ‖p_c − FK_p(q_c)‖ after the correction [m]
  double orientation_error = 0.0;  //!< ‖log(R_c FK_R(q_c)ᵀ)‖ after the correction [rad]
  bool limited = false;            //!< a joint position or velocity limit was active this cycle
  double posture_error = 0.0;      //!< ‖q_c − q_rest‖ (n > 6) [rad]
  double nullspace_speed = 0.0;    //!< ‖q̇_c − q̇_task‖: the joint speed the posture task adds (n > 6) [rad/s]
};

struct JointCommand {
  VectorJ q;                                          //!< commanded joint position q_c [rad]
  VectorJ qd;                                         //!< commanded joint velocity q̇_c [rad/s]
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
/// With n > 6 joints J⁺ is the inertia-weighted (dynamically consistent) one, J⁺ = W⁻¹Jᵀ (J W⁻¹Jᵀ + λ² I)⁻¹ with
/// W = M(q_c) / mean(diag M), and q̇_c = J⁺ [v_c; ω_c] + (I − J⁺J) q̇_0 adds the posture task's q̇_0 in its null space.
class JointMap {
 public:
  /// `model` must outlive the map; it is used for FK and J only.
  JointMap(RobotModel& model, const JointMapParameters& params, double period);
  /// Joint limits q_c and q̇_c must respect (default: none). The Newton step and q̇_c are then solved as
  /// box-constrained least squares, not clipped, so the joint command stays exactly consistent.
  void setLimits(const VectorJ& q_lower, const VectorJ& q_upper, const VectorJ& qd_max);
  /// From the measured joints: q_c = q, R_c = FK_R(q), zero velocities (no bump); the rest posture, where
  /// posture.rest is empty, becomes q.
  void reset(const VectorJ& q);
  /// One cycle. p_c, v_c: the MPIC/IC command [m, m/s]; R_d, w_d: orientation reference [-, rad/s];
  /// moment: external moment at the TCP, base frame [N m]. Never throws, allocates nothing.
  const JointCommand& update(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c, const Eigen::Matrix3d& R_d,
                             const Eigen::Vector3d& w_d, const Eigen::Vector3d& moment);
  /// The damped least-squares solution of J x = b; returns λ and writes w = |det J|. For n > 6: the solution
  /// nearest x0 in the metric W (x0 in J's null space is kept, the rest is the weighted minimum-norm solution).
  double solve(const Matrix6J& J, const Vector6d& b, VectorJ& x, double& manipulability) const;
  double solve(const Matrix6J& J, const Vector6d& b, const VectorJ& x0, VectorJ& x, double& manipulability) const;
  /// As solve(), within lo <= x <= hi (primal active set on the damped normal equations); returns λ and
  /// sets `active` when a bound binds.
  double solveBounded(const Matrix6J& J, const Vector6d& b, const VectorJ& x0, const VectorJ& lo, const VectorJ& hi,
                      VectorJ& x, double& manipulability, bool& active) const;
  /// The metric W of the redundant solve (n > 6): M(q) / mean(diag M); identity before the first update.
  const MatrixJ& metric() const { return W_; }
  /// The posture task's joint velocity q̇_0 at q (before its projection into the null space, and before the
  /// acceleration bound the update applies) [rad/s].
  VectorJ postureVelocity(const VectorJ& q) const;
  const VectorJ& restPosture() const { return rest_; }
  const JointCommand& command() const { return cmd_; }
  const JointMapParameters& parameters() const { return params_; }

 private:
  RobotModel& model_;
  JointMapParameters params_;
  double Ts_;
  JointCommand cmd_;
  int n_;
  bool redundant_;
  Matrix6J J_;
  MatrixJ W_;
  Eigen::LLT<MatrixJ> W_llt_;
  VectorJ q_lower_, q_upper_, qd_max_, rest_, posture_rate_, posture_qd_;
  bool has_limits_ = false;
  Eigen::Vector3d p_;
  Eigen::Matrix3d R_;
};

}  // namespace mpic
