#include "mpic/joint_map.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

void OrientationParameters::validate(const std::string& prefix) const {
  detail::requirePositive(prefix + ".M", M, "[kg m²]");
  detail::requirePositive(prefix + ".D", D, "[N m s/rad]");
  detail::requirePositive(prefix + ".K", K, "[N m/rad]");
}

void JointMapParameters::validate(const std::string& prefix) const {
  orientation.validate(prefix + ".orientation");
  if (!(std::isfinite(damping_max) && damping_max >= 0.0 && damping_max <= 1.0))
    fail(prefix + ".damping_max", damping_max, "must be in [0, 1] [m]");
  if (!(std::isfinite(manipulability_threshold) && manipulability_threshold >= 0.0))
    fail(prefix + ".manipulability_threshold", manipulability_threshold, "must be finite and >= 0 [m³]");
  if (correction_iterations < 0 || correction_iterations > 10)
    fail(prefix + ".correction_iterations", correction_iterations, "must be in 0…10");
}

Eigen::Vector3d rotationLog(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d rotationExp(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

JointMap::JointMap(RobotModel& model, const JointMapParameters& params, double Ts)
    : model_(model), params_(params), Ts_(Ts) {
  params_.validate();
  if (!(std::isfinite(Ts) && Ts > 0.0)) fail("Ts", Ts, "must be finite and > 0 [s]");
  J_.setZero();
  p_.setZero();
  R_.setIdentity();
}

void JointMap::reset(const Vector6d& q) {
  cmd_ = JointCommand{};
  cmd_.q = q;
  model_.kinematics(q, p_, R_, J_);
  cmd_.R_c = R_;
  double w = 0.0;
  cmd_.info.damping = solve(J_, Vector6d::Zero(), cmd_.qd, w);
  cmd_.info.manipulability = w;
}

double JointMap::solve(const Matrix6d& J, const Vector6d& b, Vector6d& x, double& manipulability) const {
  const Eigen::PartialPivLU<Matrix6d> lu(J);
  manipulability = std::abs(lu.determinant());
  const double w0 = params_.manipulability_threshold;
  if (manipulability >= w0 && manipulability > 0.0) {
    x = lu.solve(b);
    if (x.allFinite()) return 0.0;
  }
  // Damped least squares; λ grows smoothly from 0 at w = w0 to λmax at w = 0 (Nakamura & Hanafusa).
  const double ratio = w0 > 0.0 ? std::min(1.0, manipulability / w0) : 0.0;
  double lambda2 = params_.damping_max * params_.damping_max * (1.0 - ratio * ratio);
  if (lambda2 <= 0.0) lambda2 = 1e-12;  // w = w0 with a singular J: keep the solve defined
  Matrix6d JJt = J * J.transpose();
  JJt.diagonal().array() += lambda2;
  x = J.transpose() * JJt.ldlt().solve(b);
  if (!x.allFinite()) x.setZero();
  return std::sqrt(lambda2);
}

const JointCommand& JointMap::update(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c, const Eigen::Matrix3d& R_d,
                                     const Eigen::Vector3d& w_d, const Eigen::Vector3d& moment) {
  // Orientation task: rotational impedance about R_d, semi-implicit Euler on SO(3).
  const auto& op = params_.orientation;
  if (op.compliant) {
    const Eigen::Vector3d e = rotationLog(cmd_.R_c * R_d.transpose());
    const Eigen::Vector3d wdot =
        (moment - op.D.cwiseProduct(cmd_.w_c - w_d) - op.K.cwiseProduct(e)).cwiseQuotient(op.M);
    cmd_.w_c += Ts_ * wdot;
    cmd_.R_c = rotationExp(Ts_ * cmd_.w_c) * cmd_.R_c;
  } else {
    cmd_.R_c = R_d;
    cmd_.w_c = w_d;
  }
  // Eq. 9: q_c(t + Ts) = q_c(t) + Ts q̇_c.
  cmd_.q += Ts_ * cmd_.qd;
  // Close the loop on FK(q_c): Newton steps onto the commanded pose.
  double w = 0.0;
  Vector6d err, dq;
  for (int it = 0; it < params_.correction_iterations; ++it) {
    model_.kinematics(cmd_.q, p_, R_, J_);
    err << p_c - p_, rotationLog(cmd_.R_c * R_.transpose());
    solve(J_, err, dq, w);
    cmd_.q += dq;
  }
  model_.kinematics(cmd_.q, p_, R_, J_);
  cmd_.twist << v_c, cmd_.w_c;
  cmd_.info.damping = solve(J_, cmd_.twist, cmd_.qd, w);
  cmd_.info.manipulability = w;
  cmd_.info.position_error = (p_c - p_).norm();
  cmd_.info.orientation_error = rotationLog(cmd_.R_c * R_.transpose()).norm();
  return cmd_;
}

}  // namespace mpic
