// The only translation unit that includes Pinocchio: its headers are heavy to compile.
#include "mpic/robot_model.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <random>

#include "mpic/errors.hpp"

namespace mpic {

struct RobotModel::Impl {
  std::string urdf_path;
  std::string tool_frame;
  pinocchio::Model model;
  // Pinocchio's workspace, built in place from the model and never copied: copying a Data copies Eigen
  // decompositions that were never computed (undefined behaviour UBSan reports).
  std::unique_ptr<pinocchio::Data> data;
  pinocchio::FrameIndex tool_id = 0;    // the TCP: the URDF frame, or a frame added by setToolOffset
  pinocchio::FrameIndex flange_id = 0;  // the URDF's tool frame
  Eigen::Vector3d offset_p = Eigen::Vector3d::Zero();
  Eigen::Matrix3d offset_R = Eigen::Matrix3d::Identity();
  Matrix6d M = Matrix6d::Zero();
  Matrix6d J = Matrix6d::Zero();
  Vector6d nle = Vector6d::Zero();
  Vector6d g = Vector6d::Zero();
  Vector6d qdd = Vector6d::Zero();
  Eigen::VectorXd qx, vx, tx;  // dynamic-size views Pinocchio's API takes, sized once

  Impl(const std::string& path, const std::string& frame) : urdf_path(path), tool_frame(frame) {
    if (!std::ifstream(path).good()) detail::fail("urdf_path", "'" + path + "'", "must name a readable URDF file");
    try {
      pinocchio::urdf::buildModel(path, model);
    } catch (const std::exception& e) {
      detail::fail("urdf_path", "'" + path + "'", std::string("must be a valid URDF (") + e.what() + ")");
    }
    if (model.nq != kDof || model.nv != kDof)
      detail::fail("urdf_path", "'" + path + "'",
                   "must describe 6 revolute or prismatic joints (has nq = " + std::to_string(model.nq) +
                       ", nv = " + std::to_string(model.nv) + ")");
    if (!model.existFrame(frame)) {
      std::string names;
      for (const auto& f : model.frames)
        if (f.type == pinocchio::BODY || f.type == pinocchio::FIXED_JOINT || f.type == pinocchio::OP_FRAME)
          names += (names.empty() ? "" : ", ") + f.name;
      detail::fail("tool_frame", "'" + frame + "'", "must be a frame of the URDF: one of " + names);
    }
    tool_id = model.getFrameId(frame);
    // Every joint must move the tool: a joint off the chain to it (a gripper jaw) would be taken for an arm
    // joint, and the arm would then have fewer than 6 that position the tool.
    const auto& chain = model.supports[model.frames[tool_id].parentJoint];
    const int on_chain = static_cast<int>(chain.size()) - 1;  // without the universe
    if (on_chain != kDof) {
      std::string off;
      for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(model.njoints); ++j)
        if (std::find(chain.begin(), chain.end(), j) == chain.end()) off += (off.empty() ? "" : ", ") + model.names[j];
      detail::fail("urdf_path", "'" + path + "'",
                   "must have 6 joints on the chain from the base to tool_frame '" + frame + "' (has " +
                       std::to_string(on_chain) + (off.empty() ? "" : "; not on it: " + off) +
                       "); fewer than 6 actuated joints cannot hold a pose, and extra joints (a gripper) "
                       "must be locked in the URDF");
    }
    std::string grippers;  // joints that move a gripper, by name: on the chain to a jaw, but not arm joints
    int arm_joints = kDof;
    for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(model.njoints); ++j) {
      std::string name = model.names[j];
      std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
      if (name.find("gripper") != std::string::npos || name.find("finger") != std::string::npos ||
          name.find("jaw") != std::string::npos) {
        grippers += (grippers.empty() ? "'" : ", '") + model.names[j] + "'";
        --arm_joints;
      }
    }
    if (!grippers.empty())
      detail::fail("urdf_path", "'" + path + "'",
                   "joint " + grippers + " moves a gripper, not the arm: the arm has " + std::to_string(arm_joints) +
                       " joints, and 6 are needed to hold a pose (lock the gripper in the URDF)");
    flange_id = tool_id;
    data = std::make_unique<pinocchio::Data>(model);
    qx.setZero(kDof);
    vx.setZero(kDof);
    tx.setZero(kDof);
  }
  /// A copy of the model with a fresh workspace (the outputs are ours, the workspace holds nothing to keep).
  Impl(const Impl& o)
      : urdf_path(o.urdf_path),
        tool_frame(o.tool_frame),
        model(o.model),
        data(std::make_unique<pinocchio::Data>(o.model)),
        tool_id(o.tool_id),
        flange_id(o.flange_id),
        offset_p(o.offset_p),
        offset_R(o.offset_R),
        M(o.M),
        J(o.J),
        nle(o.nle),
        g(o.g),
        qdd(o.qdd),
        qx(o.qx),
        vx(o.vx),
        tx(o.tx) {}
};

RobotModel::RobotModel(const std::string& urdf_path, const std::string& tool_frame)
    : impl_(std::make_unique<Impl>(urdf_path, tool_frame)) {}
RobotModel::~RobotModel() = default;
RobotModel::RobotModel(const RobotModel& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}

const std::string& RobotModel::urdfPath() const {
  return impl_->urdf_path;
}
const std::string& RobotModel::toolFrame() const {
  return impl_->tool_frame;
}
Vector6d RobotModel::positionLower() const {
  return impl_->model.lowerPositionLimit;
}
Vector6d RobotModel::positionUpper() const {
  return impl_->model.upperPositionLimit;
}
Vector6d RobotModel::effortLimit() const {
  return impl_->model.effortLimit;
}
Vector6d RobotModel::velocityLimit() const {
  return impl_->model.velocityLimit;
}

void RobotModel::addToolPayload(double mass, const Eigen::Vector3d& com) {
  if (!(std::isfinite(mass) && mass >= 0.0)) detail::fail("payload.mass", mass, "must be finite and >= 0 [kg]");
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(com[i])) detail::fail("payload.com[" + std::to_string(i) + "]", com[i], "must be finite [m]");
  auto& m = impl_->model;
  const auto& frame = m.frames[impl_->flange_id];
  const pinocchio::SE3 placement = frame.placement * pinocchio::SE3(Eigen::Matrix3d::Identity(), com);
  const pinocchio::Inertia point(mass, placement.translation(), Eigen::Matrix3d::Zero());
  m.inertias[frame.parentJoint] += point;
  impl_->data = std::make_unique<pinocchio::Data>(m);
}

void RobotModel::setToolOffset(const Eigen::Vector3d& position, const Eigen::Matrix3d& rotation) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(position[i]))
      detail::fail("tool_offset.position[" + std::to_string(i) + "]", position[i], "must be finite [m]");
  if (!rotation.allFinite() || (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() > 1e-9 ||
      rotation.determinant() < 0.0)
    detail::fail("tool_offset.rotation", rotation.determinant(), "must be a rotation matrix (orthonormal, det +1)");
  auto& s = *impl_;
  const auto& flange = s.model.frames[s.flange_id];
  const pinocchio::SE3 placement = flange.placement * pinocchio::SE3(rotation, position);
  if (s.tool_id == s.flange_id) {
    s.tool_id =
        s.model.addFrame(pinocchio::Frame("mpic_tcp", flange.parentJoint, s.flange_id, placement, pinocchio::OP_FRAME));
  } else {
    s.model.frames[s.tool_id].placement = placement;
  }
  s.offset_p = position;
  s.offset_R = rotation;
  s.data = std::make_unique<pinocchio::Data>(s.model);
}

const Eigen::Vector3d& RobotModel::toolOffsetPosition() const {
  return impl_->offset_p;
}
const Eigen::Matrix3d& RobotModel::toolOffsetRotation() const {
  return impl_->offset_R;
}

void RobotModel::kinematics(const Vector6d& q, Eigen::Vector3d& position, Eigen::Matrix3d& rotation,
                            Matrix6d& jacobian) {
  auto& s = *impl_;
  s.qx = q;
  pinocchio::computeJointJacobians(s.model, *s.data, s.qx);
  pinocchio::updateFramePlacements(s.model, *s.data);
  jacobian.setZero();
  pinocchio::getFrameJacobian(s.model, *s.data, s.tool_id, pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
  const auto& placement = s.data->oMf[s.tool_id];
  position = placement.translation();
  rotation = placement.rotation();
}

const Matrix6d& RobotModel::massMatrix(const Vector6d& q) {
  auto& s = *impl_;
  s.qx = q;
  pinocchio::crba(s.model, *s.data, s.qx);
  s.M = s.data->M.selfadjointView<Eigen::Upper>();
  return s.M;
}

const Vector6d& RobotModel::nonlinearEffects(const Vector6d& q, const Vector6d& v) {
  auto& s = *impl_;
  s.qx = q;
  s.vx = v;
  s.nle = pinocchio::nonLinearEffects(s.model, *s.data, s.qx, s.vx);
  return s.nle;
}

const Vector6d& RobotModel::gravity(const Vector6d& q) {
  auto& s = *impl_;
  s.qx = q;
  s.g = pinocchio::computeGeneralizedGravity(s.model, *s.data, s.qx);
  return s.g;
}

const Matrix6d& RobotModel::jacobian(const Vector6d& q) {
  auto& s = *impl_;
  s.qx = q;
  pinocchio::computeJointJacobians(s.model, *s.data, s.qx);
  pinocchio::updateFramePlacements(s.model, *s.data);
  s.J.setZero();  // getFrameJacobian only writes the columns of the supporting joints
  pinocchio::getFrameJacobian(s.model, *s.data, s.tool_id, pinocchio::LOCAL_WORLD_ALIGNED, s.J);
  return s.J;
}

void RobotModel::forwardKinematics(const Vector6d& q, Eigen::Vector3d& position, Eigen::Matrix3d& rotation) {
  auto& s = *impl_;
  s.qx = q;
  pinocchio::framesForwardKinematics(s.model, *s.data, s.qx);
  const auto& placement = s.data->oMf[s.tool_id];
  position = placement.translation();
  rotation = placement.rotation();
}

const Vector6d& RobotModel::forwardDynamics(const Vector6d& q, const Vector6d& v, const Vector6d& tau) {
  auto& s = *impl_;
  s.qx = q;
  s.vx = v;
  s.tx = tau;
  s.qdd = pinocchio::aba(s.model, *s.data, s.qx, s.vx, s.tx);
  return s.qdd;
}

}  // namespace mpic

namespace mpic {

void RobotModel::reachSphere(Eigen::Vector3d& center, double& radius) {
  auto& s = *impl_;
  const Eigen::VectorXd q0 = Eigen::VectorXd::Zero(kDof);
  pinocchio::computeJointJacobians(s.model, *s.data, q0);
  pinocchio::updateFramePlacements(s.model, *s.data);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J2 = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, kDof);
  pinocchio::getJointJacobian(s.model, *s.data, 2, pinocchio::LOCAL_WORLD_ALIGNED, J2);
  const Eigen::Vector3d a = s.data->oMi[1].translation();
  Eigen::Vector3d axis = J2.block<3, 1>(3, 0);
  const Eigen::Vector3d p2 = s.data->oMi[2].translation();
  center = axis.norm() > 0.5 ? Eigen::Vector3d(a + axis.normalized().dot(p2 - a) * axis.normalized()) : a;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Vector6d q;
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  radius = 0.0;
  for (int n = 0; n < 20000; ++n) {
    for (int i = 0; i < kDof; ++i) {
      const double lo = std::isfinite(s.model.lowerPositionLimit[i]) ? s.model.lowerPositionLimit[i] : -M_PI;
      const double hi = std::isfinite(s.model.upperPositionLimit[i]) ? s.model.upperPositionLimit[i] : M_PI;
      q[i] = lo + (std::min(hi, lo + 2.0 * M_PI) - lo) * unit(rng);
    }
    forwardKinematics(q, p, R);
    radius = std::max(radius, (p - center).norm());
  }
}

}  // namespace mpic
