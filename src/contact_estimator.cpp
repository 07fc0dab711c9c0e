#include "mpic/contact_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

void ContactParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
  if (release_force >= contact_force)
    detail::fail(detail::join(prefix, "release_force"), release_force,
                 "must be below contact_force = " + detail::formatNumber(contact_force) + " [N]");
}

ContactEstimator::ContactEstimator(const ContactParameters& params, double period, double force_cutoff)
    : params_(params), alpha_(force_cutoff > 0.0 ? 1.0 - std::exp(-2.0 * M_PI * force_cutoff * period) : 1.0) {
  params.validate("contact");
  // The prior: a stiffness and a damping anywhere in their ranges, the force at the start within 100 N.
  P0_.diagonal() << params.stiffness_max * params.stiffness_max,
      std::max(params.damping_max, 1.0) * std::max(params.damping_max, 1.0), 1e4;
}

void ContactEstimator::reset() {
  axes_ = {};
  filtered_ = false;
  info_ = ContactInfo{};
}

void ContactEstimator::start(Axis& a, double p, double f) const {
  a.contact = true;
  a.p0 = p;
  a.theta << params_.stiffness_prior, 0.0, f;
  a.P = P0_;
  a.samples = 0;
  a.noise = 0.0;
  a.k = params_.stiffness_prior;
  a.d = 0.0;
}

void ContactEstimator::learn(Axis& a, double p, double v, double f) const {
  // y = φᵀθ with φ = (−(p − p_0), −v, 1): the gain, the update, the covariance with forgetting λ.
  const Eigen::Vector3d phi(-(p - a.p0), -v, 1.0);
  const double lambda = params_.forgetting;
  const Eigen::Vector3d Pphi = a.P * phi;
  const double denom = lambda + phi.dot(Pphi);
  if (!(denom > 0.0) || !std::isfinite(denom)) return;
  const Eigen::Vector3d gain = Pphi / denom;
  const double e = f - phi.dot(a.theta);
  a.theta += gain * e;
  a.noise = lambda * a.noise + (1.0 - lambda) * e * e;
  a.P = (a.P - gain * Pphi.transpose()) / lambda;
  a.P = 0.5 * (a.P + a.P.transpose());
  // Bounded: no wind-up beyond the prior (forgetting with little excitation), the parameters in their ranges.
  for (int j = 0; j < 3; ++j)
    if (a.P(j, j) > P0_(j, j)) {
      const double s = std::sqrt(P0_(j, j) / a.P(j, j));
      a.P.row(j) *= s;
      a.P.col(j) *= s;
    }
  ++a.samples;
  const double K = a.theta[0];
  if (a.samples >= params_.settle && K > 0.0 && std::sqrt(a.P(0, 0) * a.noise) <= params_.trust * K) {
    a.k = std::min(K, params_.stiffness_max);
    a.d = std::clamp(a.theta[1], 0.0, params_.damping_max);
  }
}

void ContactEstimator::update(const Eigen::Vector3d& p_tcp, const Eigen::Vector3d& v_tcp, const Eigen::Vector3d& f_ext,
                              EnvironmentModel& environment) {
  if (!params_.enabled || !(p_tcp.allFinite() && v_tcp.allFinite() && f_ext.allFinite())) return;
  if (!filtered_) {
    p_f_ = p_tcp;
    v_f_ = v_tcp;
    filtered_ = true;
  }
  p_f_ += alpha_ * (p_tcp - p_f_);
  v_f_ += alpha_ * (v_tcp - v_f_);
  for (int i = 0; i < 3; ++i) {
    Axis& a = axes_[i];
    const double f = f_ext[i];
    if (a.contact && std::abs(f) < params_.release_force) a = Axis{};  // contact lost
    if (!a.contact && std::abs(f) > params_.contact_force) start(a, p_f_[i], f);
    if (a.contact && std::abs(v_f_[i]) >= params_.excitation) learn(a, p_f_[i], v_f_[i], f);
    info_.stiffness[i] = environment.stiffness[i] = a.contact ? a.k : 0.0;
    info_.damping[i] = environment.damping[i] = a.contact ? a.d : 0.0;
    info_.estimate[i] = a.contact ? a.theta[0] : 0.0;
    info_.samples[i] = a.contact ? std::max(a.samples, 1) : 0;
  }
}

}  // namespace mpic
