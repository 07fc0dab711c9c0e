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
    : model_(model), params_(params), Ts_(period), n_(model.dof()), redundant_(model.dof() > 6) {
  params_.validate();
  validatePeriod(period);
  const auto& pp = params_.posture;
  if (pp.rest.size() != 0 && pp.rest.size() != n_)
    fail("joint_map.posture.rest", std::to_string(pp.rest.size()) + " values",
         "must have one per joint (" + std::to_string(n_) + ") or none (the pose at reset)");
  posture_rate_ = detail::perJoint(pp.stiffness, n_, "joint_map.posture.stiffness")
                      .cwiseQuotient(detail::perJoint(pp.damping, n_, "joint_map.posture.damping"));
  rest_.setZero(n_);
  posture_qd_.setZero(n_);
  for (int i = 0; i < n_ && pp.rest.size() == n_; ++i) rest_[i] = pp.rest[i];
  J_.setZero(6, n_);
  W_.setIdentity(n_, n_);
  W_llt_.compute(W_);
  cmd_.q.setZero(n_);
  cmd_.qd.setZero(n_);
  p_.setZero();
  R_.setIdentity();
  q_lower_.setConstant(n_, -std::numeric_limits<double>::infinity());
  q_upper_.setConstant(n_, std::numeric_limits<double>::infinity());
  qd_max_.setConstant(n_, std::numeric_limits<double>::infinity());
}

void JointMap::setLimits(const VectorJ& q_lower, const VectorJ& q_upper, const VectorJ& qd_max) {
  if (q_lower.size() != n_ || q_upper.size() != n_ || qd_max.size() != n_)
    fail("joint limits", std::to_string(q_lower.size()) + " values",
         "must have one per joint (" + std::to_string(n_) + ")");
  for (int i = 0; i < n_; ++i) {
    if (std::isnan(q_lower[i]) || std::isnan(q_upper[i]) || !(q_lower[i] <= q_upper[i]))
      fail("joint position limits[" + std::to_string(i) + "]", q_lower[i], "must be <= the upper limit");
    if (!(qd_max[i] > 0.0)) fail("joint velocity limit[" + std::to_string(i) + "]", qd_max[i], "must be > 0 [rad/s]");
  }
  q_lower_ = q_lower;
  q_upper_ = q_upper;
  qd_max_ = qd_max;
  has_limits_ = true;
}

void JointMap::reset(const VectorJ& q) {
  cmd_ = JointCommand{};
  cmd_.q = q;
  cmd_.qd.setZero(n_);
  if (params_.posture.rest.size() == 0) rest_ = q;
  posture_qd_.setZero(n_);
  model_.kinematics(q, p_, R_, J_);
  cmd_.R_c = R_;
  W_.setIdentity(n_, n_);
  W_llt_.compute(W_);
  double w = 0.0;
  cmd_.info.damping = solve(J_, Vector6d::Zero(), cmd_.qd, w);
  cmd_.info.manipulability = w;
  cmd_.p_reach = p_;
}

VectorJ JointMap::postureVelocity(const VectorJ& q) const {
  const auto& pp = params_.posture;
  VectorJ v = -posture_rate_.cwiseProduct(q - rest_);
  for (int i = 0; i < n_; ++i) {
    // Out of the margins of the position limits, at limit_gain per radian inside them.
    const double lo = q[i] - q_lower_[i], hi = q_upper_[i] - q[i];
    if (lo < pp.limit_margin) v[i] += pp.limit_gain * (pp.limit_margin - lo);
    if (hi < pp.limit_margin) v[i] -= pp.limit_gain * (pp.limit_margin - hi);
    v[i] = std::min(std::max(v[i], -pp.max_velocity), pp.max_velocity);
  }
  return v.allFinite() ? v : VectorJ::Zero(n_);
}

double JointMap::solve(const Matrix6J& J, const Vector6d& b, VectorJ& x, double& manipulability) const {
  return solve(J, b, VectorJ::Zero(n_), x, manipulability);
}

double JointMap::solve(const Matrix6J& J, const Vector6d& b, const VectorJ& x0, VectorJ& x,
                       double& manipulability) const {
  const double w0 = params_.manipulability_threshold;
  double lambda2 = 0.0;
  if (!redundant_) {
    const Eigen::PartialPivLU<Matrix6d> lu(J);
    manipulability = std::abs(lu.determinant());
    if (manipulability >= w0 && manipulability > 0.0) {
      x = lu.solve(b);
      if (x.allFinite()) return 0.0;
    }
  } else {
    const Matrix6d JJt = J * J.transpose();
    manipulability = std::sqrt(std::max(0.0, JJt.determinant()));
  }
  // Damped least squares; λ grows smoothly from 0 at w = w0 to λmax at w = 0 (Nakamura & Hanafusa).
  if (manipulability < w0 || !(manipulability > 0.0) || !redundant_) {
    const double ratio = w0 > 0.0 ? std::min(1.0, manipulability / w0) : 0.0;
    lambda2 = params_.damping_max * params_.damping_max * (1.0 - ratio * ratio);
    if (lambda2 <= 0.0) lambda2 = 1e-12;  // w = w0 with a singular J: keep the solve defined
  }
  if (!redundant_) {
    Matrix6d JJt = J * J.transpose();
    JJt.diagonal().array() += lambda2;
    x = J.transpose() * JJt.ldlt().solve(b);
  } else {
    // x = x0 + W⁻¹Jᵀ (J W⁻¹Jᵀ + λ² I)⁻¹ (b − J x0): nearest x0 in the metric W.
    const Matrix6J WiJt = W_llt_.solve(J.transpose()).transpose();  // (W⁻¹ Jᵀ)ᵀ, 6 × n
    Matrix6d A = J * WiJt.transpose();
    A.diagonal().array() += lambda2;
    const Vector6d r = b - J * x0;
    x = x0 + WiJt.transpose() * A.ldlt().solve(r);
  }
  if (!x.allFinite()) x.setZero(n_);
  return std::sqrt(lambda2);
}

double JointMap::solveBounded(const Matrix6J& J, const Vector6d& b, const VectorJ& x0, const VectorJ& lo,
                              const VectorJ& hi, VectorJ& x, double& manipulability, bool& active) const {
  const double lambda = solve(J, b, x0, x, manipulability);
  active = false;
  if (((x - lo).minCoeff() >= 0.0 && (hi - x).minCoeff() >= 0.0) || !has_limits_) return lambda;
  // min ½ xᵀ H x − gᵀ x, lo <= x <= hi, H = JᵀJ + μ W, g = Jᵀb + μ W x0 (strictly convex; W = I, x0 = 0 for
  // n = 6): primal active set from a feasible start, at most one bound added or dropped per iteration.
  active = true;
  const double mu = redundant_ ? std::max(lambda * lambda, 1e-8) : std::max(lambda * lambda, 1e-10);
  MatrixJ H = J.transpose() * J;
  VectorJ g = J.transpose() * b;
  if (redundant_) {
    H += mu * W_;
    g += mu * (W_ * x0);
  } else {
    H.diagonal().array() += mu;
  }
  VectorJ xk = VectorJ::Zero(n_).cwiseMax(lo).cwiseMin(hi);
  Eigen::Matrix<bool, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1> fixed(n_);
  for (int i = 0; i < n_; ++i) fixed[i] = xk[i] == lo[i] || xk[i] == hi[i];
  for (int it = 0; it < 30; ++it) {
    // Minimiser over the free variables with the fixed ones held.
    MatrixJ Hr = H;
    VectorJ rhs = g - H * xk.cwiseProduct(fixed.cast<double>());
    for (int i = 0; i < n_; ++i)
      if (fixed[i]) {
        Hr.row(i).setZero();
        Hr.col(i).setZero();
        Hr(i, i) = 1.0;
        rhs[i] = xk[i];
      }
    const VectorJ y = Hr.ldlt().solve(rhs);
    // Step from xk toward y until the first bound.
    double t = 1.0;
    int hit = -1;
    for (int i = 0; i < n_; ++i) {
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
    const VectorJ grad = H * xk - g;
    int release = -1;
    double worst = 0.0;
    for (int i = 0; i < n_; ++i) {
      if (!fixed[i]) continue;
      const double wrong = xk[i] >= hi[i] ? grad[i] : -grad[i];  // at hi the gradient must be <= 0
      if (wrong > worst + 1e-14) worst = wrong, release = i;
    }
    if (release < 0) break;
    fixed[release] = false;
  }
  x = xk.allFinite() ? xk : VectorJ(VectorJ::Zero(n_).cwiseMax(lo).cwiseMin(hi));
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
  Vector6d err;
  VectorJ dq(n_);
  const VectorJ zero = VectorJ::Zero(n_);
  if (redundant_) {
    // The metric of the redundant solves: the inertia at q_c, normalised (dynamically consistent null space).
    W_ = model_.massMatrix(cmd_.q);
    W_ /= W_.diagonal().mean();
    W_llt_.compute(W_);
    if (W_llt_.info() != Eigen::Success || !W_.allFinite()) {
      W_.setIdentity(n_, n_);
      W_llt_.compute(W_);
    }
  }
  for (int it = 0; it < params_.correction_iterations; ++it) {
    model_.kinematics(cmd_.q, p_, R_, J_);
    err << p_c - p_, rotationLog(cmd_.R_c * R_.transpose());
    const VectorJ lo = (q_lower_ - cmd_.q).cwiseMax(-Ts_ * qd_max_).cwiseMin(zero);
    const VectorJ hi = (q_upper_ - cmd_.q).cwiseMin(Ts_ * qd_max_).cwiseMax(zero);
    solveBounded(J_, err, zero, lo, hi, dq, w, active);
    limited = limited || active;
    cmd_.q += dq;
  }
  model_.kinematics(cmd_.q, p_, R_, J_);
  cmd_.twist << v_c, cmd_.w_c;
  {
    // q̇_c within the velocity limits and such that q_c + Ts q̇_c stays within the position limits.
    const VectorJ lo = ((q_lower_ - cmd_.q) / Ts_).cwiseMax(-qd_max_).cwiseMin(qd_max_);
    const VectorJ hi = ((q_upper_ - cmd_.q) / Ts_).cwiseMin(qd_max_).cwiseMax(lo);
    if (redundant_) {
      // The posture's velocity, its change per cycle bounded: it starts and stops smoothly.
      const double dv = params_.posture.max_acceleration * Ts_;
      posture_qd_ += (postureVelocity(cmd_.q) - posture_qd_).cwiseMax(-dv).cwiseMin(dv);
      if (!posture_qd_.allFinite()) posture_qd_.setZero(n_);
      const VectorJ& qd0 = posture_qd_;
      VectorJ qd_task(n_);
      double w_task = 0.0;
      solve(J_, cmd_.twist, zero, qd_task, w_task);
      cmd_.info.damping = solveBounded(J_, cmd_.twist, qd0, lo, hi, cmd_.qd, w, active);
      cmd_.info.posture_error = (cmd_.q - rest_).norm();
      cmd_.info.nullspace_speed = (cmd_.qd - qd_task).norm();
    } else {
      cmd_.info.damping = solveBounded(J_, cmd_.twist, zero, lo, hi, cmd_.qd, w, active);
    }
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
