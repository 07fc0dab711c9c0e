#include "mpic/command_governor.hpp"

#include <algorithm>
#include <cmath>

namespace mpic {

using detail::clampNorm;

double CommandGovernor::reachableFraction(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const {
  const ConstraintParameters& current = limits_->current();
  const double e0 = std::max(current.positionExcess(from), 0.0) + 1e-12;
  if (current.positionExcess(to) <= e0) return 1.0;
  const Eigen::Vector3d d = to - from;
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (current.positionExcess(from + mid * d) <= e0 ? lo : hi) = mid;
  }
  return lo;
}

void CommandGovernor::pull(CartesianCommand& current, const Eigen::Vector3d& p, const Eigen::Vector3d& v) const {
  const double t = reachableFraction(current.p, p);
  const Eigen::Vector3d pn = current.p + t * (p - current.p);
  Eigen::Vector3d vn = t * v + (1.0 - t) * current.v;
  clampNorm(vn, limits_->constraints().speed_limit);
  if (!(pn.allFinite() && vn.allFinite())) return;
  current.p = pn;
  current.v = vn;
  law_->correct(pn, vn);
}

void CommandGovernor::pullLead(CartesianCommand& command, const Eigen::Vector3d& p_tcp) const {
  // A command that leads the arm by more than the arm follows (a push that overpowers it) is pulled back
  // toward the TCP, so the arm never returns to it at speed when the push ends.
  const Eigen::Vector3d lead = command.p - p_tcp;
  const double e_max = safety_.max_tracking_error;
  if (lead.norm() > e_max) pull(command, p_tcp + e_max / lead.norm() * lead, Eigen::Vector3d::Zero());
}

void CommandGovernor::yieldHold(CartesianCommand& c, const Eigen::Vector3d& f_ext, bool trusted) {
  // The offset follows f/K with a first-order lag of kYieldTime, its rate within what the command's own speed
  // leaves under the speed limit and changing no faster than the acceleration limit: a smooth command, so the
  // tracker's feed-forward does not kick.
  constexpr double kYieldTime = 0.3;  // [s]
  const ConstraintParameters& configured = limits_->constraints();
  const double K = safety_.hold_yield_stiffness, Ts = period_;
  trusted = trusted && std::isfinite(K);
  const Eigen::Vector3d target = trusted ? Eigen::Vector3d(f_ext / K) : Eigen::Vector3d::Zero();
  Eigen::Vector3d rate = (target - hold_offset_) / kYieldTime;
  const double room = configured.speed_limit - c.v.norm();
  clampNorm(rate, std::max(room, 0.0));
  Eigen::Vector3d change = rate - hold_rate_;
  clampNorm(change, configured.acceleration_limit * Ts);
  Eigen::Vector3d next = hold_rate_ + change;
  if (!next.allFinite()) next.setZero();
  // As far as the bounds allow the braked command itself (its excess never grows): stopped where they stop it.
  const Eigen::Vector3d wanted = hold_offset_ + Ts * next;
  const double t = reachableFraction(c.p, c.p + wanted);
  hold_rate_ = t < 1.0 ? Eigen::Vector3d::Zero() : next;
  hold_offset_ = t * wanted;
  c.p += hold_offset_;
  c.v += hold_rate_;
}

void CommandGovernor::releaseHold() {
  hold_offset_.setZero();
  hold_rate_.setZero();
}

CartesianCommand CommandGovernor::anchor(const CartesianCommand& last, const Eigen::Vector3d& p_tcp,
                                         const Eigen::Vector3d& v_tcp) {
  CartesianCommand c = last;
  const double t = reachableFraction(c.p, p_tcp);
  c.p += t * (p_tcp - c.p);
  // Where the pull reached the arm, at the arm's velocity: the MPIC then brakes it within the acceleration limit
  // and the bounds (a pushed arm drifting through the passive hold is caught while it moves). Where a bound
  // stopped the pull, at rest: a velocity carried over could take the next step across it.
  if (t >= 1.0) {
    c.v = v_tcp;
    clampNorm(c.v, limits_->constraints().speed_limit);
  } else {
    c.v.setZero();
  }
  law_->correct(c.p, c.v);
  releaseHold();
  return c;
}

}  // namespace mpic
