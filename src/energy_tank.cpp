#include "mpic/energy_tank.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

namespace {
/// ½ ṽᵀ M ṽ + ½ x̃ᵀ K x̃, diagonal gains.
double storageOf(const Eigen::Vector3d& x, const Eigen::Vector3d& v, const Eigen::Vector3d& M,
                 const Eigen::Vector3d& K) {
  return 0.5 * (v.cwiseAbs2().dot(M) + x.cwiseAbs2().dot(K));
}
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
  followed_ = false;
  started_ = false;
  rewritten_ = false;
  hold_started_ = false;
}

namespace {
/// The largest p in [0, 1] with a p² + b p + c <= budget (a >= 0), or where none, the cheapest.
double affordablePace(double a, double b, double c, double budget) {
  const auto cost = [&](double p) { return (a * p + b) * p + c; };
  if (!std::isfinite(a + b + c)) return 0.0;
  if (cost(1.0) <= budget) return 1.0;
  if (!(a > 0.0)) return b < 0.0 ? 1.0 : 0.0;  // linear: the cheaper end
  const double cheapest = std::min(std::max(-b / (2.0 * a), 0.0), 1.0);
  const double disc = b * b - 4.0 * a * (c - budget);
  if (cost(cheapest) > budget || disc < 0.0) return cheapest;
  return std::min(std::max((-b + std::sqrt(disc)) / (2.0 * a), cheapest), 1.0);
}

/// Each axis' pace from the parabolas qa p² + qb p + qc of its price: an axis whose whole step (p = 1) is free, or a
/// credit, takes it and adds the credit to `pool`; the others split the pool, those whose whole step fits an equal
/// share first, then the rest, each the largest pace its share pays. `pool` is left with what remains.
Eigen::Array3d splitBudget(const Eigen::Array3d& qa, const Eigen::Array3d& qb, const Eigen::Array3d& qc, double& pool) {
  Eigen::Array3d pace = Eigen::Array3d::Ones();
  const Eigen::Array3d whole = qa + qb + qc;
  std::array<bool, 3> open{};
  int costly = 0;
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(whole[i])) {
      pace[i] = 0.0;
    } else if (whole[i] <= 0.0) {
      pool -= whole[i];
    } else {
      open[i] = true;
      ++costly;
    }
  }
  for (int pass = 0; pass < 2 && costly > 0; ++pass) {
    const double share = std::max(pool, 0.0) / costly;
    for (int i = 0; i < 3; ++i) {
      if (!open[i] || (pass == 0 && whole[i] > share)) continue;  // the second pass, with what the others left
      pace[i] = pass == 0 ? 1.0 : affordablePace(qa[i], qb[i], qc[i], share);
      pool -= (qa[i] * pace[i] + qb[i]) * pace[i] + qc[i];
      open[i] = false;
      --costly;
    }
  }
  return pace;
}
}  // namespace

void EnergyTank::govern(const CartesianCommand& last, const ImpedanceParameters& gains, const Eigen::Vector3d& dM,
                        const Eigen::Vector3d& dK, MpicInput& in) {
  rewritten_ = false;
  const int Np = static_cast<int>(in.p_d.cols());
  if (Np != p_d_.cols() || !(last.p.allFinite() && last.v.allFinite() && in.p_d.allFinite() && in.v_d.allFinite())) {
    info_.ramp_pace = info_.reference_pace = 1.0;
    return;
  }
  const Eigen::Vector3d p0 = in.p_d.col(0), v0 = in.v_d.col(0);
  if (!followed_) {
    r_ = p0;
    vr_ = v0;
    given_last_ = p0;
    followed_ = true;
  }
  // The reference followed steps toward the given one: all the way, within the given one's own step and
  // catch_up_speed · period on each axis (a reference that waited catches up no faster).
  const Eigen::Vector3d reach = (p0 - given_last_).cwiseAbs().array() + params_.catch_up_speed * period_;
  const Eigen::Vector3d want = p0 - r_, step = want.cwiseMax(-reach).cwiseMin(reach);
  given_last_ = p0;
  // The reference first, axis by axis, priced at the command sent last cycle (x̃ = p_c − r, ṽ against the velocity it
  // followed): at pace p the axis steps by p Δ and moves at p v_d, which changes the storage by
  //   ΔH(p) = ½ M (v_c − p v_d)² − ½ M (v_c − v_r)² + ½ K (x̃ − p Δ)² − ½ K x̃²
  // (under the law about −f_ext v_d · period: a reference dragged against the force; against a bound that holds the
  // command, the spring it stretches), a convex parabola in p. Axes whose whole step is free (or a credit) take it,
  // their credit added to the budget; the others split it, each the largest pace its share pays. What the reference
  // leaves (a credit too) goes to the ramp's step, ½ x̃ᵀ ΔK x̃ + ½ ṽᵀ ΔM ṽ a whole one, paid in proportion.
  const Eigen::Vector3d x = last.p - r_;
  const Eigen::Array3d M = gains.M.array(), K = gains.K.array(), v = last.v.array(), w = v0.array(), d = step.array();
  const Eigen::Array3d qa = 0.5 * (M * w * w + K * d * d), qb = -M * v * w - K * x.array() * d,
                       qc = 0.5 * M * (v * v - (v - vr_.array()).square());
  double pool = std::min(params_.power_limit * period_, std::max(0.0, info_.level - params_.minimum));
  const Eigen::Array3d pace = splitBudget(qa, qb, qc, pool);
  Eigen::Vector3d r = r_ + (pace * d).matrix();
  for (int i = 0; i < 3; ++i)
    if (pace[i] == 1.0 && step[i] == want[i]) r[i] = p0[i];  // caught up: the given one, exactly
  r_ = r;
  vr_ = (pace * w).matrix();
  info_.reference_pace = pace.minCoeff();
  info_.reference_delay += (1.0 - info_.reference_pace) * period_;
  info_.reference_lag = (p0 - r).norm();
  const Eigen::Array3d x_p = (last.p - r).array(), v_p = (last.v - vr_).array();
  const double ramp = 0.5 * (v_p.square() * dM.array() + x_p.square() * dK.array()).sum();
  info_.ramp_pace = 1.0;
  if (!std::isfinite(ramp)) {
    info_.ramp_pace = 0.0;
  } else if (ramp > 0.0 && ramp > pool) {
    info_.ramp_pace = std::max(pool, 0.0) / ramp;
  }
  info_.ramp_delay += (1.0 - info_.ramp_pace) * period_;
  if (!(r == p0 && (pace == 1.0).all())) follow(r, pace, in);  // else the given reference, untouched
}

void EnergyTank::follow(const Eigen::Vector3d& r, const Eigen::Array3d& pace, MpicInput& in) {
  // The reference the law follows: from r, the given one's motion over the horizon time-scaled by each axis' pace;
  // the given one is kept for account() to restore.
  p_d_ = in.p_d;
  v_d_ = in.v_d;
  a_d_ = in.a_d;
  rewritten_ = true;
  const Eigen::Vector3d p0 = p_d_.col(0), pv = pace.matrix(), pa = pace.square().matrix();
  for (int k = 0; k < p_d_.cols(); ++k) {
    in.p_d.col(k) = r + pv.cwiseProduct(p_d_.col(k) - p0);
    in.v_d.col(k) = pv.cwiseProduct(v_d_.col(k));
    in.a_d.col(k) = pa.cwiseProduct(a_d_.col(k));
  }
}

void EnergyTank::account(const CartesianCommand& command, const ImpedanceParameters& gains,
                         const Eigen::Vector3d& p_tcp, const Eigen::Vector3d& f_ext, MpicInput& in) {
  if (rewritten_) {
    in.p_d = p_d_;
    in.v_d = v_d_;
    in.a_d = a_d_;
    rewritten_ = false;
  }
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
  settle();
}

void EnergyTank::settle() {
  info_.level = std::min(info_.level, params_.maximum);  // dissipation beyond T_max is not stored
  if (info_.level < params_.minimum) {
    info_.forced += params_.minimum - info_.level;
    info_.level = params_.minimum;
  }
}

double EnergyTank::holdRejection(bool past_bound) {
  constexpr double kBand = 0.05;  // the share falls from 1 to 0 over this share of T_max − T_min above T_min
  const double band = kBand * (params_.maximum - params_.minimum);
  info_.hold_rejection =
      params_.enabled && !past_bound ? std::min(std::max((info_.level - params_.minimum) / band, 0.0), 1.0) : 1.0;
  return info_.hold_rejection;
}

void EnergyTank::accountHold(const VectorJ& q, const VectorJ& tau_ext) {
  if (!params_.enabled) return;
  if (!(q.allFinite() && tau_ext.allFinite() && q.size() == tau_ext.size())) return;  // waits for a sane sample
  info_.storage = 0.0;
  if (hold_started_ && q_hold_last_.size() == q.size()) {
    const double work = 0.5 * (tau_ext + tau_hold_last_).dot(q - q_hold_last_);
    info_.port_work += work;
    info_.level += work;
  }
  hold_started_ = true;
  q_hold_last_ = q;
  tau_hold_last_ = tau_ext;
  settle();
}

}  // namespace mpic
