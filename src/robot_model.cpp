// The only translation unit that includes Pinocchio: its headers are heavy to compile.
#include "mpic/robot_model.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <random>

#include "mpic/errors.hpp"

namespace mpic {

namespace {

bool namedLikeGripper(std::string name) {
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
  return name.find("gripper") != std::string::npos || name.find("finger") != std::string::npos ||
         name.find("jaw") != std::string::npos;
}

/// The frame named `name`: its link (BODY) where a joint or fixed joint has the same name, as in the z1's URDF.
pinocchio::FrameIndex frameByName(const pinocchio::Model& model, const std::string& name) {
  pinocchio::FrameIndex found = model.frames.size();
  for (pinocchio::FrameIndex i = 0; i < model.frames.size(); ++i) {
    if (model.frames[i].name != name) continue;
    if (model.frames[i].type == pinocchio::BODY) return i;
    if (found == model.frames.size()) found = i;
  }
  return found;
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out.empty() ? "none" : out;
}

}  // namespace

struct RobotModel::Impl {
  std::string urdf_path;
  std::string tool_frame;
  pinocchio::Model model;
  // Pinocchio's workspace, built in place from the model and never copied: copying a Data copies Eigen
  // decompositions that were never computed (undefined behaviour UBSan reports).
  std::unique_ptr<pinocchio::Data> data;
  pinocchio::FrameIndex tool_id = 0;    // the TCP: the URDF frame, or a frame added by setToolOffset
  pinocchio::FrameIndex flange_id = 0;  // the URDF's tool frame
  int n = 0;
  std::vector<std::string> joint_names, locked;
  Eigen::VectorXd locked_q;
  // Per joint: its first configuration entry, and whether it is continuous (a cos/sin pair in Pinocchio's q).
  std::vector<int> idx_q;
  std::vector<bool> continuous;
  bool any_continuous = false;
  Eigen::Vector3d offset_p = Eigen::Vector3d::Zero();
  Eigen::Matrix3d offset_R = Eigen::Matrix3d::Identity();
  MatrixJ M;
  Matrix6J J;
  VectorJ nle, g, qdd, ctv;
  Eigen::VectorXd qx, vx, tx;  // dynamic-size vectors Pinocchio's API takes, sized once

  Impl(const std::string& path, const std::string& frame, const std::vector<std::string>& lock_names)
      : urdf_path(path), tool_frame(frame) {
    if (!std::ifstream(path).good()) detail::fail("urdf_path", "'" + path + "'", "must name a readable URDF file");
    pinocchio::Model full;
    try {
      pinocchio::urdf::buildModel(path, full);
    } catch (const std::exception& e) {
      detail::fail("urdf_path", "'" + path + "'", std::string("must be a valid URDF (") + e.what() + ")");
    }
    if (!full.existFrame(frame)) {
      std::string names;
      for (const auto& f : full.frames)
        if (f.type == pinocchio::BODY || f.type == pinocchio::FIXED_JOINT || f.type == pinocchio::OP_FRAME)
          names += (names.empty() ? "" : ", ") + f.name;
      detail::fail("tool_frame", "'" + frame + "'", "must be a frame of the URDF: one of " + names);
    }
    for (const auto& name : lock_names)
      if (!full.existJointName(name)) {
        std::vector<std::string> all(full.names.begin() + 1, full.names.end());
        detail::fail("locked_joints", "'" + name + "'", "must be a joint of the URDF: one of " + joinNames(all));
      }
    // Lock what cannot serve the tool: joints off the chain from the base to the tool frame (they do not move
    // it), gripper joints on it (a tool frame on a jaw), and the joints the user names.
    const auto& chain = full.supports[full.frames[frameByName(full, frame)].parentJoint];
    std::vector<pinocchio::JointIndex> lock;
    Eigen::VectorXd reference = pinocchio::neutral(full);
    for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(full.njoints); ++j) {
      const std::string& name = full.names[j];
      const bool on_chain = std::find(chain.begin(), chain.end(), j) != chain.end();
      const bool named = std::find(lock_names.begin(), lock_names.end(), name) != lock_names.end();
      if (on_chain && !named && !namedLikeGripper(name)) continue;
      lock.push_back(j);
      locked.push_back(name);
      const auto& jm = full.joints[j];
      if (jm.nq() == 1 && jm.nv() == 1) {
        const double lo = full.lowerPositionLimit[jm.idx_q()], hi = full.upperPositionLimit[jm.idx_q()];
        reference[jm.idx_q()] = lo <= hi ? std::min(std::max(0.0, lo), hi) : 0.0;
      }
    }
    locked_q.resize(static_cast<Eigen::Index>(lock.size()));
    for (std::size_t i = 0; i < lock.size(); ++i) {
      const auto& jm = full.joints[lock[i]];
      locked_q[static_cast<Eigen::Index>(i)] = jm.nq() == 1 ? reference[jm.idx_q()] : 0.0;
    }
    std::vector<std::string> names;  // the joints left, base to tip
    n = 0;
    for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(full.njoints); ++j)
      if (std::find(lock.begin(), lock.end(), j) == lock.end()) {
        names.push_back(full.names[j]);
        n += full.joints[j].nv();
      }
    if (n < 6)
      detail::fail("urdf_path", "'" + path + "'",
                   "has " + std::to_string(n) + " joints that move tool_frame '" + frame + "' (" + joinNames(names) +
                       "; locked: " + joinNames(locked) +
                       "): 6 are needed to hold a pose (3 for position, 3 for orientation); choose a tool frame "
                       "past 6 joints or an arm that has them");
    if (n > kMaxJoints)
      detail::fail("urdf_path", "'" + path + "'",
                   "has " + std::to_string(n) + " joints that move tool_frame '" + frame + "': at most " +
                       std::to_string(kMaxJoints) + " are supported; lock the others (locked_joints)");
    try {
      model = lock.empty() ? full : pinocchio::buildReducedModel(full, lock, reference);
    } catch (const std::exception& e) {
      detail::fail("urdf_path", "'" + path + "'",
                   std::string("cannot be reduced to the joints that move the tool (Pinocchio: ") + e.what() + ")");
    }
    indexJoints(path, frame);
  }
  /// The reduced model's joints (1-DOF each, else MpicError naming the URDF), the tool frame and the workspace.
  void indexJoints(const std::string& path, const std::string& frame) {
    for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(model.njoints); ++j) {
      const auto& jm = model.joints[j];
      const bool cont = jm.nq() == 2 && jm.nv() == 1;
      if (jm.nv() != 1 || (jm.nq() != 1 && !cont))
        detail::fail("urdf_path", "'" + path + "'",
                     "joint '" + model.names[j] + "' (" + jm.shortname() +
                         ") is not revolute, continuous or prismatic: only 1-DOF joints are supported");
      joint_names.push_back(model.names[j]);
      idx_q.push_back(jm.idx_q());
      continuous.push_back(cont);
      any_continuous = any_continuous || cont;
    }
    tool_id = frameByName(model, frame);
    flange_id = tool_id;
    data = std::make_unique<pinocchio::Data>(model);
    M.setZero(n, n);
    J.setZero(6, n);
    nle.setZero(n);
    g.setZero(n);
    qdd.setZero(n);
    ctv.setZero(n);
    qx = pinocchio::neutral(model);
    vx.setZero(n);
    tx.setZero(n);
  }
  /// A copy of the model with a fresh workspace (the outputs are ours, the workspace holds nothing to keep).
  Impl(const Impl& o)
      : urdf_path(o.urdf_path),
        tool_frame(o.tool_frame),
        model(o.model),
        data(std::make_unique<pinocchio::Data>(o.model)),
        tool_id(o.tool_id),
        flange_id(o.flange_id),
        n(o.n),
        joint_names(o.joint_names),
        locked(o.locked),
        locked_q(o.locked_q),
        idx_q(o.idx_q),
        continuous(o.continuous),
        any_continuous(o.any_continuous),
        offset_p(o.offset_p),
        offset_R(o.offset_R),
        M(o.M),
        J(o.J),
        nle(o.nle),
        g(o.g),
        qdd(o.qdd),
        ctv(o.ctv),
        qx(o.qx),
        vx(o.vx),
        tx(o.tx) {}

  /// Pinocchio's configuration from the joint angles: the same numbers, except a cos/sin pair per continuous joint.
  void setConfiguration(const VectorJ& q) {
    if (!any_continuous) {
      qx = q;
      return;
    }
    for (int i = 0; i < n; ++i) {
      if (continuous[static_cast<std::size_t>(i)]) {
        qx[idx_q[static_cast<std::size_t>(i)]] = std::cos(q[i]);
        qx[idx_q[static_cast<std::size_t>(i)] + 1] = std::sin(q[i]);
      } else {
        qx[idx_q[static_cast<std::size_t>(i)]] = q[i];
      }
    }
  }
};

RobotModel::RobotModel(const std::string& urdf_path, const std::string& tool_frame,
                       const std::vector<std::string>& locked_joints)
    : impl_(std::make_unique<Impl>(urdf_path, tool_frame, locked_joints)) {}
RobotModel::~RobotModel() = default;
RobotModel::RobotModel(const RobotModel& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}

const std::string& RobotModel::urdfPath() const {
  return impl_->urdf_path;
}
const std::string& RobotModel::toolFrame() const {
  return impl_->tool_frame;
}
int RobotModel::dof() const {
  return impl_->n;
}
const std::vector<std::string>& RobotModel::jointNames() const {
  return impl_->joint_names;
}
const std::vector<std::string>& RobotModel::lockedJoints() const {
  return impl_->locked;
}
const Eigen::VectorXd& RobotModel::lockedPositions() const {
  return impl_->locked_q;
}
std::vector<bool> RobotModel::continuousJoints() const {
  return impl_->continuous;
}
VectorJ RobotModel::positionLower() const {
  VectorJ out(impl_->n);
  for (int i = 0; i < impl_->n; ++i)
    out[i] = impl_->continuous[static_cast<std::size_t>(i)]
                 ? -std::numeric_limits<double>::infinity()
                 : impl_->model.lowerPositionLimit[impl_->idx_q[static_cast<std::size_t>(i)]];
  return out;
}
VectorJ RobotModel::positionUpper() const {
  VectorJ out(impl_->n);
  for (int i = 0; i < impl_->n; ++i)
    out[i] = impl_->continuous[static_cast<std::size_t>(i)]
                 ? std::numeric_limits<double>::infinity()
                 : impl_->model.upperPositionLimit[impl_->idx_q[static_cast<std::size_t>(i)]];
  return out;
}
VectorJ RobotModel::effortLimit() const {
  return impl_->model.effortLimit;
}
VectorJ RobotModel::velocityLimit() const {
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

void RobotModel::setRotorInertia(const Eigen::VectorXd& inertia) {
  auto& m = impl_->model;
  if (inertia.size() != m.nv)
    detail::fail("rotor_inertia", std::to_string(inertia.size()) + " values",
                 "must have one per joint (" + std::to_string(m.nv) + ")");
  for (Eigen::Index i = 0; i < inertia.size(); ++i)
    if (!(std::isfinite(inertia[i]) && inertia[i] >= 0.0))
      detail::fail("rotor_inertia[" + std::to_string(i) + "]", inertia[i], "must be finite and >= 0 [kg m²]");
  m.armature = inertia;
  impl_->data = std::make_unique<pinocchio::Data>(m);
}

Eigen::VectorXd RobotModel::rotorInertia() const {
  return impl_->model.armature;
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

void RobotModel::kinematics(const VectorJ& q, Eigen::Vector3d& position, Eigen::Matrix3d& rotation,
                            Matrix6J& jacobian) {
  auto& s = *impl_;
  s.setConfiguration(q);
  jacobian.setZero(6, s.n);
  pinocchio::computeJointJacobians(s.model, *s.data, s.qx);
  // The tool's frame only: every frame of the URDF (dozens for a UR arm) cost a third of the call.
  pinocchio::updateFramePlacement(s.model, *s.data, s.tool_id);
  pinocchio::getFrameJacobian(s.model, *s.data, s.tool_id, pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
  const auto& placement = s.data->oMf[s.tool_id];
  position = placement.translation();
  rotation = placement.rotation();
}

const MatrixJ& RobotModel::massMatrix(const VectorJ& q) {
  auto& s = *impl_;
  s.setConfiguration(q);
  pinocchio::crba(s.model, *s.data, s.qx);
  s.M = s.data->M.selfadjointView<Eigen::Upper>();
  return s.M;
}

const VectorJ& RobotModel::nonlinearEffects(const VectorJ& q, const VectorJ& v) {
  auto& s = *impl_;
  s.setConfiguration(q);
  s.vx = v;
  s.nle = pinocchio::nonLinearEffects(s.model, *s.data, s.qx, s.vx);
  return s.nle;
}

const VectorJ& RobotModel::coriolisTransposeTimes(const VectorJ& q, const VectorJ& v) {
  auto& s = *impl_;
  s.setConfiguration(q);
  s.vx = v;
  pinocchio::computeCoriolisMatrix(s.model, *s.data, s.qx, s.vx);
  s.ctv.noalias() = s.data->C.transpose() * s.vx;
  return s.ctv;
}

const VectorJ& RobotModel::gravity(const VectorJ& q) {
  auto& s = *impl_;
  s.setConfiguration(q);
  s.g = pinocchio::computeGeneralizedGravity(s.model, *s.data, s.qx);
  return s.g;
}

const Matrix6J& RobotModel::jacobian(const VectorJ& q) {
  auto& s = *impl_;
  s.setConfiguration(q);
  pinocchio::computeJointJacobians(s.model, *s.data, s.qx);
  pinocchio::updateFramePlacement(s.model, *s.data, s.tool_id);
  s.J.setZero();  // getFrameJacobian only writes the columns of the supporting joints
  pinocchio::getFrameJacobian(s.model, *s.data, s.tool_id, pinocchio::LOCAL_WORLD_ALIGNED, s.J);
  return s.J;
}

void RobotModel::forwardKinematics(const VectorJ& q, Eigen::Vector3d& position, Eigen::Matrix3d& rotation) {
  auto& s = *impl_;
  s.setConfiguration(q);
  pinocchio::forwardKinematics(s.model, *s.data, s.qx);
  const auto& placement = pinocchio::updateFramePlacement(s.model, *s.data, s.tool_id);
  position = placement.translation();
  rotation = placement.rotation();
}

const VectorJ& RobotModel::forwardDynamics(const VectorJ& q, const VectorJ& v, const VectorJ& tau) {
  auto& s = *impl_;
  s.setConfiguration(q);
  s.vx = v;
  s.tx = tau;
  s.qdd = pinocchio::aba(s.model, *s.data, s.qx, s.vx, s.tx);
  return s.qdd;
}

}  // namespace mpic

namespace mpic {

void RobotModel::reachSphere(Eigen::Vector3d& center, double& radius) {
  auto& s = *impl_;
  s.setConfiguration(VectorJ::Zero(s.n));
  pinocchio::computeJointJacobians(s.model, *s.data, s.qx);
  pinocchio::updateFramePlacements(s.model, *s.data);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J2 = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, s.n);
  pinocchio::getJointJacobian(s.model, *s.data, 2, pinocchio::LOCAL_WORLD_ALIGNED, J2);
  const Eigen::Vector3d a = s.data->oMi[1].translation();
  Eigen::Vector3d axis = J2.block<3, 1>(3, 0);
  const Eigen::Vector3d p2 = s.data->oMi[2].translation();
  center = axis.norm() > 0.5 ? Eigen::Vector3d(a + axis.normalized().dot(p2 - a) * axis.normalized()) : a;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  VectorJ q(s.n);
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  radius = 0.0;
  const VectorJ q_lo = positionLower(), q_hi = positionUpper();
  for (int n = 0; n < 20000; ++n) {
    for (int i = 0; i < s.n; ++i) {
      const double lo = std::isfinite(q_lo[i]) ? q_lo[i] : -M_PI;
      const double hi = std::isfinite(q_hi[i]) ? q_hi[i] : M_PI;
      q[i] = lo + (std::min(hi, lo + 2.0 * M_PI) - lo) * unit(rng);
    }
    forwardKinematics(q, p, R);
    radius = std::max(radius, (p - center).norm());
  }
}

}  // namespace mpic
