#include "mpic/joint_map.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <limits>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

Eigen::Vector3d rotationLog(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d rotationExp(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

JointMap::JointMap(RobotModel& model, const JointMapParameters& params, double period)
    : model_(model), params_(params), Ts_(period) {
  params_.validate();
  validatePeriod(period);
  J_.setZero();
  p_.setZero();
  R_.setIdentity();
  q_lower_.setConstant(-std::numeric_limits<double>::infinity());
  q_upper_.setConstant(std::numeric_limits<double>::infinity());
  qd_max_.setConstant(std::numeric_limits<double>::infinity());
}

void JointMap::setLimits(const Vector6d& q_lower, const Vector6d& q_upper, const Vector6d& qd_max) {
  for (int i = 0; i < 6; ++i) {
    if (std::isnan(q_lower[i]) || std::isnan(q_upper[i]) || !(q_lower[i] <= q_upper[i]))
      fail("joint position limits[" + std::to_string(i) + "]", q_lower[i], "must be <= the upper limit");
    if (!(qd_max[i] > 0.0)) fail("joint velocity limit[" + std::to_string(i) + "]", qd_max[i], "must be > 0 [rad/s]");
  }
  q_lower_ = q_lower;
  q_upper_ = q_upper;
  qd_max_ = qd_max;
  has_limits_ = true;
}

void JointMap::reset(const Vector6d& q) {
  cmd_ = JointCommand{};
  cmd_.q = q;
  model_.kinematics(q, p_, R_, J_);
  cmd_.R_c = R_;
  double w = 0.0;
  cmd_.info.damping = solve(J_, Vector6d::Zero(), cmd_.qd, w);
  cmd_.info.manipulability = w;
  cmd_.p_reach = p_;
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

double JointMap::solveBounded(const Matrix6d& J, const Vector6d& b, const Vector6d& lo, const Vector6d& hi, Vector6d& x,
                              double& manipulability, bool& active) const {
  const double lambda = solve(J, b, x, manipulability);
  active = false;
  if (((x - lo).minCoeff() >= 0.0 && (hi - x).minCoeff() >= 0.0) || !has_limits_) return lambda;
  // min ½ xᵀ H x − gᵀ x, lo <= x <= hi, H = JᵀJ + λ² I (strictly convex): primal active set from a feasible
  // start, at most one bound added or dropped per iteration.
  active = true;
  Matrix6d H = J.transpose() * J;
  H.diagonal().array() += std::max(lambda * lambda, 1e-10);
  const Vector6d g = J.transpose() * b;
  Vector6d xk = Vector6d::Zero().cwiseMax(lo).cwiseMin(hi);
  Eigen::Matrix<bool, 6, 1> fixed;
  for (int i = 0; i < 6; ++i) fixed[i] = xk[i] == lo[i] || xk[i] == hi[i];
  for (int it = 0; it < 30; ++it) {
    // Minimiser over the free variables with the fixed ones held.
    Matrix6d Hr = H;
    Vector6d rhs = g - H * xk.cwiseProduct(fixed.cast<double>());
    for (int i = 0; i < 6; ++i)
      if (fixed[i]) {
        Hr.row(i).setZero();
        Hr.col(i).setZero();
        Hr(i, i) = 1.0;
        rhs[i] = xk[i];
      }
    const Vector6d y = Hr.ldlt().solve(rhs);
    // Step from xk toward y until the first bound.
    double t = 1.0;
    int hit = -1;
    for (int i = 0; i < 6; ++i) {
      if (fixed[i]) continue;
      const double d = y[i] - xk[i];
      if (y[i] > hi[i] && d > 0.0 && (hi[i] - xk[i]) / d < t) t = (hi[i] - xk[i]) / d, hit = i;
      if (y[i] < lo[i] && d < 0.0 && (lo[i] - xk[i]) / d < t) t = (lo[i] - xk[i]) / d, hit = i;
    }
    xk += t * (y - xk);
    if (hit >= 0) {
      xk[hit] = y[hit] > hi[hit] ? hi[hit] : lo[hit];
      fixed[hit] = true;
      continue;
    }
    // Optimal on this face: drop the bound whose multiplier has the wrong sign, if any.
    const Vector6d grad = H * xk - g;
    int release = -1;
    double worst = 0.0;
    for (int i = 0; i < 6; ++i) {
      if (!fixed[i]) continue;
      const double wrong = xk[i] >= hi[i] ? grad[i] : -grad[i];  // at hi the gradient must be <= 0
      if (wrong > worst + 1e-14) worst = wrong, release = i;
    }
    if (release < 0) break;
    fixed[release] = false;
  }
  x = xk.allFinite() ? xk : Vector6d::Zero().cwiseMax(lo).cwiseMin(hi);
  return lambda;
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
  // Close the loop on FK(q_c): Newton steps onto the commanded pose, within the joint position limits and
  // at most one period of the joint velocity limit.
  double w = 0.0;
  bool active = false, limited = false;
  Vector6d err, dq;
  for (int it = 0; it < params_.correction_iterations; ++it) {
    model_.kinematics(cmd_.q, p_, R_, J_);
    err << p_c - p_, rotationLog(cmd_.R_c * R_.transpose());
    const Vector6d lo = (q_lower_ - cmd_.q).cwiseMax(-Ts_ * qd_max_).cwiseMin(Vector6d::Zero());
    const Vector6d hi = (q_upper_ - cmd_.q).cwiseMin(Ts_ * qd_max_).cwiseMax(Vector6d::Zero());
    solveBounded(J_, err, lo, hi, dq, w, active);
    limited = limited || active;
    cmd_.q += dq;
  }
  model_.kinematics(cmd_.q, p_, R_, J_);
  cmd_.twist << v_c, cmd_.w_c;
  {
    // q̇_c within the velocity limits and such that q_c + Ts q̇_c stays within the position limits.
    const Vector6d lo = ((q_lower_ - cmd_.q) / Ts_).cwiseMax(-qd_max_).cwiseMin(qd_max_);
    const Vector6d hi = ((q_upper_ - cmd_.q) / Ts_).cwiseMin(qd_max_).cwiseMax(lo);
    cmd_.info.damping = solveBounded(J_, cmd_.twist, lo, hi, cmd_.qd, w, active);
    limited = limited || active;
  }
  cmd_.info.limited = limited;
  cmd_.info.manipulability = w;
  cmd_.p_reach = p_;
  cmd_.v_reach = J_.topRows<3>() * cmd_.qd;
  cmd_.info.position_error = (p_c - p_).norm();
  cmd_.info.orientation_error = rotationLog(cmd_.R_c * R_.transpose()).norm();
  return cmd_;
}

}  // namespace mpic
