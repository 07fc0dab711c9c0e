// Rigid-body model of the arm (Pinocchio behind a pimpl, so only src/robot_model.cpp compiles it).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace mpic {

using Vector6d = Eigen::Matrix<double, 6, 1>;  // twists and wrenches [linear; angular]
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// The most joints an arm may have. Joint-space vectors and matrices hold their entries in place (no heap), sized
/// n at configuration: every per-cycle computation, temporaries included, allocates nothing whatever n is.
constexpr int kMaxJoints = 8;
using VectorJ = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1>;  //!< n joint values
using MatrixJ = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;
using Matrix6J = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, kMaxJoints>;  //!< a 6 × n Jacobian

namespace detail {
/// A per-joint parameter for n joints: one value (every joint) or n; otherwise MpicError naming `field`.
VectorJ perJoint(const Eigen::VectorXd& value, int n, const std::string& field);
}  // namespace detail

/// The controller's model of a serial arm with n = 6 .. kMaxJoints joints: M(q), C(q,q̇)q̇, G(q), the tool-frame
/// Jacobian in the base frame and forward kinematics (Eq. 1). The joint coordinates are one angle (or length) per
/// joint, also for continuous joints (Pinocchio's cos/sin pair is internal). Sizes are fixed at construction; the
/// per-cycle calls allocate nothing.
class RobotModel {
 public:
  /// Loads `urdf_path` and locates `tool_frame`. Joints that do not move the tool frame (a gripper's jaws, a
  /// second arm), joints on its chain named like a gripper ("gripper", "finger", "jaw") and the joints named in
  /// `locked_joints` are locked (Pinocchio's reduced model) at 0, or at the limit nearest 0 where 0 is outside
  /// them. Throws MpicError for a missing file, frame or locked joint, for fewer than 6 or more than kMaxJoints
  /// joints left, and for a joint with more than one DOF.
  RobotModel(const std::string& urdf_path, const std::string& tool_frame,
             const std::vector<std::string>& locked_joints = {});
  ~RobotModel();
  RobotModel(const RobotModel&);
  RobotModel& operator=(const RobotModel&) = delete;

  const std::string& urdfPath() const;
  const std::string& toolFrame() const;
  int dof() const;                                       //!< n, the joints the controller drives
  const std::vector<std::string>& jointNames() const;    //!< their URDF names, base to tip
  const std::vector<std::string>& lockedJoints() const;  //!< the URDF joints locked out of the model
  const Eigen::VectorXd& lockedPositions() const;        //!< where each is locked [rad or m]
  std::vector<bool> continuousJoints() const;            //!< per joint: unlimited revolute
  VectorJ positionLower() const;  //!< joint position limits from the URDF [rad]; −inf for continuous joints
  VectorJ positionUpper() const;  //!< [rad]; +inf for continuous joints
  VectorJ effortLimit() const;    //!< joint torque limits from the URDF [N m]
  VectorJ velocityLimit() const;  //!< [rad/s]

  /// Adds a point mass [kg] at `com` [m] (flange frame: the URDF's `tool_frame`) to the link carrying the
  /// tool, e.g. a welding rod. Configuration time only.
  void addToolPayload(double mass, const Eigen::Vector3d& com);
  /// The motors' reflected rotor inertia per joint [kg m²] (Pinocchio's armature): added to the diagonal of M(q),
  /// and so to what the trackers and the observer believe. Zero unless set (a URDF has none). Configuration time.
  void setRotorInertia(const Eigen::VectorXd& inertia);
  Eigen::VectorXd rotorInertia() const;
  /// Moves the tool centre point (TCP) to `position` [m] / `rotation` in the flange frame, e.g. the tip of a
  /// welding rod; FK and the Jacobian then refer to the TCP. A wrist F/T sensor sits at the flange.
  /// Configuration time only; a second call replaces the first.
  void setToolOffset(const Eigen::Vector3d& position, const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity());
  const Eigen::Vector3d& toolOffsetPosition() const;  //!< TCP in the flange frame [m]
  const Eigen::Matrix3d& toolOffsetRotation() const;  //!< TCP axes in the flange frame

  // Real-time queries. Each computes into internal storage and returns a reference to it.
  // A q or v of the wrong size is a programming error (Eigen asserts in debug builds).
  const MatrixJ& massMatrix(const VectorJ& q);                          //!< M(q) [kg m²]
  const VectorJ& nonlinearEffects(const VectorJ& q, const VectorJ& v);  //!< C(q,q̇)q̇ + G(q) [N m]
  const VectorJ& gravity(const VectorJ& q);                             //!< G(q) [N m]
  /// C(q, q̇)ᵀ q̇ with Pinocchio's Coriolis matrix (Ṁ = C + Cᵀ): the momentum observer's term [N m].
  const VectorJ& coriolisTransposeTimes(const VectorJ& q, const VectorJ& v);
  /// 6 × n Jacobian of the tool frame, rows [linear; angular] in base-frame axes (LOCAL_WORLD_ALIGNED).
  const Matrix6J& jacobian(const VectorJ& q);
  /// Tool frame pose in the base frame: position [m] and rotation.
  void forwardKinematics(const VectorJ& q, Eigen::Vector3d& position, Eigen::Matrix3d& rotation);
  /// FK and the Jacobian of the TCP in one pass (cheaper than the two calls).
  void kinematics(const VectorJ& q, Eigen::Vector3d& position, Eigen::Matrix3d& rotation, Matrix6J& jacobian);
  /// A sphere holding every TCP position the arm reaches: centre on the first joint's axis level with the second
  /// joint (q = 0), radius the largest TCP distance from it over 20 000 seeded random configurations within the
  /// limits (deterministic; a sampled reach, so slightly inside the true one). Configuration time only.
  void reachSphere(Eigen::Vector3d& center, double& radius);
  /// Forward dynamics q̈ = M⁻¹(τ − C q̇ − G), for simulation and tests [rad/s²].
  const VectorJ& forwardDynamics(const VectorJ& q, const VectorJ& v, const VectorJ& tau);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mpic
