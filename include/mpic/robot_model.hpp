// Rigid-body model of the arm (Pinocchio behind a pimpl, so only src/robot_model.cpp compiles it).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

namespace mpic {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// The controller's model of a 6-DOF arm: M(q), C(q,q̇)q̇, G(q), the tool-frame Jacobian in the base
/// frame and forward kinematics (Eq. 1). Sizes are fixed; the per-cycle calls allocate nothing.
class RobotModel {
 public:
  static constexpr int kDof = 6;

  /// Loads `urdf_path` and locates `tool_frame`. `package_dirs` (':'-separated) resolve package:// paths
  /// for meshes; dynamics never need them. Throws MpicError for a missing file or frame, or a model
  /// whose DOF count is not 6 revolute/prismatic joints.
  RobotModel(const std::string& urdf_path, const std::string& tool_frame);
  ~RobotModel();
  RobotModel(const RobotModel&);
  RobotModel& operator=(const RobotModel&) = delete;

  const std::string& urdfPath() const;
  const std::string& toolFrame() const;
  int dof() const { return kDof; }
  Vector6d positionLower() const;  //!< joint position limits from the URDF [rad]
  Vector6d positionUpper() const;  //!< [rad]
  Vector6d effortLimit() const;    //!< joint torque limits from the URDF [N m]
  Vector6d velocityLimit() const;  //!< [rad/s]

  /// Adds a point mass [kg] at `com` [m] (flange frame: the URDF's `tool_frame`) to the link carrying the
  /// tool, e.g. a welding rod. Configuration time only.
  void addToolPayload(double mass, const Eigen::Vector3d& com);
  /// Moves the tool centre point (TCP) to `position` [m] / `rotation` in the flange frame, e.g. the tip of a
  /// welding rod; FK and the Jacobian then refer to the TCP. A wrist F/T sensor sits at the flange.
  /// Configuration time only; a second call replaces the first.
  void setToolOffset(const Eigen::Vector3d& position, const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity());
  const Eigen::Vector3d& toolOffsetPosition() const;  //!< TCP in the flange frame [m]
  const Eigen::Matrix3d& toolOffsetRotation() const;  //!< TCP axes in the flange frame

  // Real-time queries. Each computes into internal storage and returns a reference to it.
  const Matrix6d& massMatrix(const Vector6d& q);                           //!< M(q) [kg m²]
  const Vector6d& nonlinearEffects(const Vector6d& q, const Vector6d& v);  //!< C(q,q̇)q̇ + G(q) [N m]
  const Vector6d& gravity(const Vector6d& q);                              //!< G(q) [N m]
  /// 6×6 Jacobian of the tool frame, rows [linear; angular] in base-frame axes (LOCAL_WORLD_ALIGNED).
  const Matrix6d& jacobian(const Vector6d& q);
  /// Tool frame pose in the base frame: position [m] and rotation.
  void forwardKinematics(const Vector6d& q, Eigen::Vector3d& position, Eigen::Matrix3d& rotation);
  /// FK and the Jacobian of the TCP in one pass (cheaper than the two calls).
  void kinematics(const Vector6d& q, Eigen::Vector3d& position, Eigen::Matrix3d& rotation, Matrix6d& jacobian);
  /// A sphere holding every TCP position the arm reaches: centre on the first joint's axis level with the second
  /// joint (q = 0), radius the largest TCP distance from it over 20 000 seeded random configurations within the
  /// limits (deterministic; a sampled reach, so slightly inside the true one). Configuration time only.
  void reachSphere(Eigen::Vector3d& center, double& radius);
  /// Forward dynamics q̈ = M⁻¹(τ − C q̇ − G), for simulation and tests [rad/s²].
  const Vector6d& forwardDynamics(const Vector6d& q, const Vector6d& v, const Vector6d& tau);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mpic
