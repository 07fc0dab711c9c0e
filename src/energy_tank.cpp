#include "mpic/energy_tank.hpp"

#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

namespace {
/// ½ ṽᵀ M ṽ + ½ x̃ᵀ K x̃, diagonal gains.
double storageOf(const Eigen::Vector3d& x, const Eigen::Vector3d& v, const Eigen::Vector3d& M,
                 const Eigen::Vector3d& K) {
  return 0.5 * (v.cwiseAbs2().dot(M) + x.cwiseAbs2().dot(K));
}
constexpr double kGapZero = 1e-9;  // a gap below this is none: the given reference is followed exactly [m]
}  // namespace

void EnergyTankParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
  using detail::formatNumber;
  using detail::join;
  if (minimum >= maximum)
    detail::fail(join(prefix, "minimum"), minimum, "must be below maximum = " + formatNumber(maximum) + " [J]");
  if (initial < minimum || initial > maximum)
    detail::fail(join(prefix, "initial"), initial,
                 "must be in [minimum, maximum] = [" + formatNumber(minimum) + ", " + formatNumber(maximum) + "] [J]");
}

EnergyTank::EnergyTank(const EnergyTankParameters& params, double period, int Np)
    : params_(params), period_(period), p_d_(3, Np), v_d_(3, Np), a_d_(3, Np) {
  params.validate("tank");
  reset();
}

void EnergyTank::reset() {
  info_ = EnergyTankInfo{};
  info_.level = params_.enabled ? params_.initial : 0.0;  // off: zeros
  gap_.setZero();
  committed_ = 0.0;
  started_ = false;
  rewritten_ = false;
}

void EnergyTank::govern(const CartesianCommand& last, const ImpedanceParameters& gains, const Eigen::Vector3d& dM,
                        const Eigen::Vector3d& dK, MpicInput& in) {
  rewritten_ = false;
  const int Np = static_cast<int>(in.p_d.cols());
  if (Np != p_d_.cols() || !(last.p.allFinite() && last.v.allFinite())) {
    info_.ramp_pace = info_.reference_pace = 1.0;
    return;
  }
  // The reference first, priced at the command sent last cycle (x̃, ṽ against the reference followed now): at pace p
  // it moves at p w (w: its velocity and the catch-up of a gap) and steps on by p u (u: its step and the catch-up's),
  // which changes the storage by
  //   ΔH(p) = ½ ṽ_pᵀ M ṽ_p − ½ ṽ_lastᵀ M ṽ_last + ½ (x̃ − p u)ᵀ K (x̃ − p u) − ½ x̃ᵀ K x̃,   ṽ_p = v_c − p w
  // (the velocity it leaves, and the spring its next step stretches: under the law about −f_extᵀ w · period, against a
  // bound that holds the command the spring it stretches), a convex parabola in p. The largest p in [0, 1] the budget
  // pays; where none, the cheapest. What the reference leaves of the budget (a credit too) goes to the ramp's step,
  // ½ x̃ᵀ ΔK x̃ + ½ ṽ_pᵀ ΔM ṽ_p a whole one, paid in proportion.
  const Eigen::Vector3d p0 = in.p_d.col(0);
  const Eigen::Vector3d x = last.p - (p0 - gap_);
  const Eigen::Vector3d w = in.v_d.col(0) + params_.catch_up * gap_;
  const Eigen::Vector3d u = (Np > 1 ? Eigen::Vector3d(in.p_d.col(1) - p0) : Eigen::Vector3d(in.v_d.col(0) * period_)) +
                            (params_.catch_up * period_) * gap_;
  const Eigen::Vector3d v_last = last.v - (started_ ? vr_ : w);
  const Eigen::Vector3d Mw = gains.M.cwiseProduct(w), Ku = gains.K.cwiseProduct(u);
  const double qa = 0.5 * (w.dot(Mw) + u.dot(Ku)), qb = -last.v.dot(Mw) - x.dot(Ku);
  const double qc = 0.5 * last.v.cwiseAbs2().dot(gains.M) - 0.5 * v_last.cwiseAbs2().dot(gains.M);
  const auto cost = [&](double p) { return (qa * p + qb) * p + qc; };
  // The budget: above the minimum, less what last cycle's pace will stretch the spring by (its position moves in this
  // cycle's balance, after this price), within the power limit (inf · period: inf).
  const double budget =
      std::min(params_.power_limit * period_, std::max(0.0, info_.level - params_.minimum - committed_));
  double pace = 1.0;
  if (!std::isfinite(cost(1.0))) {
    pace = 0.0;
  } else if (qa > 0.0 && cost(1.0) > budget) {  // (qa = 0: a reference at rest, nothing to slow)
    const double cheapest = std::min(std::max(-qb / (2.0 * qa), 0.0), 1.0);
    const double disc = qb * qb - 4.0 * qa * (qc - budget);
    pace = cheapest;
    if (cost(cheapest) <= budget && disc >= 0.0)
      pace = std::min(std::max((-qb + std::sqrt(disc)) / (2.0 * qa), cheapest), 1.0);
  }
  const double left = budget - (std::isfinite(cost(pace)) ? cost(pace) : 0.0);
  const Eigen::Vector3d v_p = last.v - pace * w;
  const double ramp = 0.5 * (v_p.cwiseAbs2().dot(dM) + x.cwiseAbs2().dot(dK));
  info_.ramp_pace = 1.0;
  if (!std::isfinite(ramp)) {
    info_.ramp_pace = 0.0;
  } else if (ramp > 0.0 && ramp > left) {
    info_.ramp_pace = std::max(left, 0.0) / ramp;
  }
  info_.reference_pace = pace;
  info_.ramp_delay += (1.0 - info_.ramp_pace) * period_;
  info_.reference_delay += (1.0 - pace) * period_;
  committed_ = std::max(0.0, (0.5 * pace * u.dot(Ku) - x.dot(Ku)) * pace);
  if (pace == 1.0 && gap_.squaredNorm() == 0.0) return;  // the given reference, untouched
  // The reference the law follows: the given one less the gap, moving at `pace` of its speed (and catching up), over
  // the horizon as a time scaling; the given one is kept for account() to restore.
  p_d_ = in.p_d;
  v_d_ = in.v_d;
  a_d_ = in.a_d;
  rewritten_ = true;
  const Eigen::Vector3d start = p0 - gap_;
  for (int k = 0; k < Np; ++k) {
    in.p_d.col(k) = start + pace * (p_d_.col(k) - p0 + (params_.catch_up * k * period_) * gap_);
    in.v_d.col(k) = pace * (v_d_.col(k) + params_.catch_up * gap_);
    in.a_d.col(k) = (pace * pace) * a_d_.col(k);
  }
  // The gap next cycle: the given reference's step not taken, less what was caught up (the one followed steps by p u).
  gap_ += (1.0 - pace) * (u - (params_.catch_up * period_) * gap_) - (pace * params_.catch_up * period_) * gap_;
  if (pace == 1.0 && gap_.norm() < kGapZero) gap_.setZero();
}

void EnergyTank::account(const CartesianCommand& command, const ImpedanceParameters& gains,
                         const Eigen::Vector3d& p_tcp, const Eigen::Vector3d& f_ext, MpicInput& in) {
  r_ = in.p_d.col(0);
  vr_ = in.v_d.col(0);
  if (rewritten_) {
    in.p_d = p_d_;
    in.v_d = v_d_;
    in.a_d = a_d_;
    rewritten_ = false;
  }
  info_.reference_lag = gap_.norm();
  const double H = storageOf(command.p - r_, command.v - vr_, gains.M, gains.K);
  if (!(std::isfinite(H) && p_tcp.allFinite() && f_ext.allFinite())) return;  // the balance waits for a sane sample
  info_.storage = H;
  if (!started_) {
    started_ = true;
  } else {
    const double work = 0.5 * (f_ext + f_last_).dot(p_tcp - p_last_);
    info_.port_work += work;
    info_.level += work - (H - storage_last_);
  }
  storage_last_ = H;
  p_last_ = p_tcp;
  f_last_ = f_ext;
  info_.level = std::min(info_.level, params_.maximum);  // dissipation beyond T_max is not stored
  if (info_.level < params_.minimum) {
    info_.forced += params_.minimum - info_.level;
    info_.level = params_.minimum;
  }
}

}  // namespace mpic
