#include "mpic/momentum_observer.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

void MomentumObserverParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
}

MomentumObserver::MomentumObserver(RobotModel& model, const MomentumObserverParameters& params, double period)
    : model_(&model), params_(params), period_(period) {
  validatePeriod(period);
  params.validate("momentum_observer");
  const int n = model.dof();
  gain_ = detail::perJoint(params.gain, n, "momentum_observer.gain");
  for (int i = 0; i < n; ++i)
    if (!(gain_[i] * period < 1.0))
      fail("momentum_observer.gain[" + std::to_string(i) + "]", gain_[i],
           "must be < 1 / period = " + detail::formatNumber(1.0 / period) + " (a stable Euler step) [1/s]");
  p0_.setZero(n);
  integral_.setZero(n);
  r_.setZero(n);
  tau_ext_.setZero(n);
  bias_.setZero(n);
  bias_sum_.setZero(n);
  // The bias is taken once r has settled on the model's error at rest: after 5 time constants of the slowest joint.
  settle_cycles_ = static_cast<int>(std::ceil(5.0 / gain_.minCoeff() / period - 1e-9));
  bias_cycles_ = static_cast<int>(std::ceil(params.bias_time / period - 1e-9));
  deadline_cycles_ = static_cast<int>(std::ceil(params.bias_deadline / period - 1e-9));
  if (bias_cycles_ > 0 && deadline_cycles_ < settle_cycles_ + bias_cycles_)
    fail("momentum_observer.bias_deadline", params.bias_deadline,
         "must be >= 5 / min(gain) + bias_time = " + detail::formatNumber((settle_cycles_ + bias_cycles_) * period) +
             " (the settle and the window fit in it) [s]");
}

void MomentumObserver::reset(const VectorJ& q, const VectorJ& qd) {
  p0_.noalias() = model_->massMatrix(q) * qd;
  integral_.setZero();
  r_.setZero();
  tau_ext_.setZero();
  bias_.setZero();
  restartBias();
  deadline_left_ = bias_cycles_ > 0 ? deadline_cycles_ : 0;
}

void MomentumObserver::restartBias() {
  bias_sum_.setZero();
  bias_count_ = 0;
  bias_left_ = bias_cycles_;
  settle_left_ = bias_cycles_ > 0 ? settle_cycles_ : 0;
}

void MomentumObserver::update(const VectorJ& q, const VectorJ& qd, const VectorJ& tau) {
  // ṗ = τ + C(q, q̇)ᵀ q̇ − g(q) + τ_ext for p = M(q) q̇ (Ṁ = C + Cᵀ): the integral holds all but τ_ext, r the rest.
  integral_ += period_ * (tau + model_->coriolisTransposeTimes(q, qd) - model_->gravity(q) + r_);
  r_ = gain_.cwiseProduct(model_->massMatrix(q) * qd - p0_ - integral_);
  if (!r_.allFinite()) {  // a non-finite input: start again from this state (or at rest) rather than carry it
    const bool state_ok = q.allFinite() && qd.allFinite();
    p0_ = state_ok ? VectorJ(model_->massMatrix(q) * qd) : VectorJ(VectorJ::Zero(q.size()));
    integral_.setZero();
    r_.setZero();
  }
  if (bias_left_ > 0) {
    if ((qd.array().abs() >= params_.rest_speed).any() || !qd.allFinite()) {
      restartBias();  // the arm moved: the bias is taken at rest only
    } else if (settle_left_ > 0) {
      --settle_left_;
    } else {
      bias_sum_ += r_;
      ++bias_count_;
      if (--bias_left_ == 0) bias_ = bias_sum_ / bias_count_;
    }
    if (bias_left_ > 0 && --deadline_left_ <= 0) bias_left_ = 0;  // no rest in time: no bias (zero), never a late one
  }
  tau_ext_ = r_ - bias_;
}

Vector6d MomentumObserver::wrench(const Matrix6J& J, bool* near_singularity) const {
  // w = (J Jᵀ + λ² I)⁻¹ J τ_ext: Jᵀ w = τ_ext in the least-squares sense, damped as the manipulability falls.
  Matrix6d JJt = J * J.transpose();
  const double m = std::sqrt(std::max(JJt.determinant(), 0.0)), m0 = params_.manipulability_threshold;
  const double lambda2 = m < m0 ? params_.max_damping * params_.max_damping * (1.0 - (m / m0) * (m / m0)) : 0.0;
  if (near_singularity) *near_singularity = m < m0;
  JJt.diagonal().array() += lambda2;
  Vector6d w = JJt.ldlt().solve(J * tau_ext_);
  if (!w.allFinite()) w.setZero();
  return w;
}

}  // namespace mpic
