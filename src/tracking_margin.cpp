#include "mpic/tracking_margin.hpp"

#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

void TrackingMarginParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
  if (position_floor > position_cap)
    fail(detail::join(prefix, "position_floor"), position_floor,
         "must be <= position_cap = " + detail::formatNumber(position_cap) + " [m]");
  if (velocity_floor > velocity_cap)
    fail(detail::join(prefix, "velocity_floor"), velocity_floor,
         "must be <= velocity_cap = " + detail::formatNumber(velocity_cap) + " [m/s]");
}

TrackingMargin::TrackingMargin(const TrackingMarginParameters& params, const ConstraintParameters& constraints, int Np,
                               double period)
    : params_(params), Np_(Np), period_(period), decay_(std::exp(-period / params.decay_time)) {
  params.validate("margin");
  const Eigen::Index nh = static_cast<Eigen::Index>(constraints.halfspaces.size()),
                     nv = static_cast<Eigen::Index>(constraints.velocity_halfspaces.size());
  env_h_.setZero(nh);
  env_vh_.setZero(nv);
  held_h_.setZero(nh);
  pinned_h_.setZero(nh);
  locked_h_.setZero(nh);
  last_p_.setZero(3, Np);
  last_h_.setZero(nh, Np);
  last_v_.setZero(3, Np);
  last_vh_.setZero(nv, Np);
  lag_p_.setZero(3, Np);
  lag_h_.setZero(nh, Np);
}

void TrackingMargin::reset() {
  env_p_.setZero();
  env_v_.setZero();
  env_h_.setZero();
  env_vh_.setZero();
  env_s_ = 0.0;
  held_p_.setZero();
  held_h_.setZero();
  pinned_p_.setZero();
  pinned_h_.setZero();
  locked_p_.setZero();
  locked_h_.setZero();
  released_ = 0;
  dropped();
  speed_margin_ = 0.0;
  lag_ev_ = lag_vv_ = lag_ = 0.0;
  info_ = TrackingMarginInfo{};
}

void TrackingMargin::dropped() {
  lag_p_.setZero();
  lag_h_.setZero();
  last_p_.setZero();
  last_h_.setZero();
  last_v_.setZero();
  last_vh_.setZero();
}

template <typename Target, typename Last, typename Out>
double TrackingMargin::planSteps(Target&& target, bool near, double rate, Last&& last, Out&& out) const {
  // Step k takes at most what step k+1 had last cycle (the last plan, shifted, keeps it), the last step grows by
  // rate · period; the margin falls at once.
  for (int k = 0; k < Np_; ++k)
    out(k) = std::min(near ? target(k) : 0.0, k + 1 < Np_ ? last(k + 1) : last(Np_ - 1) + rate * period_);
  last = out;
  return out(0);
}

template <typename Last, typename Out>
double TrackingMargin::plan(double target, bool near, double rate, Last&& last, Out&& out) const {
  return planSteps([target](int) { return target; }, near, rate, last, out);
}

namespace {
/// Entry (r, k) of a per-cycle field, its last column beyond it; an empty field is free (`free`: ±inf).
template <typename M>
double at(const M& m, Eigen::Index r, Eigen::Index k, double free) {
  return m.cols() == 0 ? free : m(r, std::min<Eigen::Index>(k, m.cols() - 1));
}

/// Whether row r of a per-cycle field takes more than one value over the preview (a level that moves; else it has no
/// lag margin, and none planned from before: the plan is all zeros, skipped).
template <typename M>
bool moves(const M& m, Eigen::Index r) {
  for (Eigen::Index k = 1; k < m.cols(); ++k)
    if (m(r, k) != m(r, 0)) return true;
  return false;
}

/// How far `x` is inside axis i's levels, at step 1 and at step `last` + 1 (the nearer of the four).
double axisClearance(const Eigen::Matrix3Xd& lower, const Eigen::Matrix3Xd& upper, int i, double x, int last) {
  return std::min({at(upper, i, 0, kInf) - x, x - at(lower, i, 0, -kInf), at(upper, i, last, kInf) - x,
                   x - at(lower, i, last, -kInf)});
}
}  // namespace

void TrackingMargin::envelope(double& env, double deviation) const {
  env = std::max(std::abs(deviation), decay_ * env);
}

double TrackingMargin::target(double env, double floor, double cap) const {
  return std::clamp(params_.gain * env, floor, cap);
}

double TrackingMargin::lagMargin(double speed) const {
  return speed > 0.0 ? std::min(params_.gain * lag_ * speed, params_.position_cap) : 0.0;
}

bool TrackingMargin::pinned(double arm_clearance, double command_clearance) const {
  return arm_clearance > -params_.yield_clearance &&
         arm_clearance < params_.yield_clearance + (1.0 - kHeldShare) * std::max(command_clearance, 0.0);
}

bool TrackingMargin::yields(double& timer, bool pinned) const {
  timer = pinned ? timer + period_ : 0.0;
  return pinned && timer >= params_.yield_time;
}

double TrackingMargin::yielded(double margin, double force, bool pinned) const {
  return pinned ? std::max(0.0, margin - std::max(force, 0.0) / params_.yield_stiffness) : margin;
}

template <typename Last>
bool TrackingMargin::learns(double& timer, double& locked, double beyond, double force, double margin, double& env,
                            Last&& last_plan) {
  if (locked > 0.0) {
    if (beyond - margin >= -locked) return false;
    locked = 0.0;
  }
  const bool pressed = margin > 0.0 && beyond > kHeldShare * margin;
  timer = pressed && force > params_.hold_force ? timer + period_ : 0.0;
  if (timer >= params_.hold_time) {
    timer = 0.0;
    env = 0.0;
    last_plan.setZero();
    locked = margin;
    ++released_;
    return false;
  }
  // Meanwhile an arm pressed beyond the level by a force (kPressShare of hold_force) does not teach the envelope: that
  // deviation may be the margin's own doing, and learning it would grow the margin by what it caused.
  return !(pressed && force > kPressShare * params_.hold_force);
}

void TrackingMargin::axes(const TrackingSample& sample, const Eigen::Vector3d& e, const Eigen::Vector3d& ev,
                          const ConstraintValues& lim, RowMargins& out) {
  const TrackingMarginParameters& tp = params_;
  const Eigen::Vector3d &p_c = sample.command.p, &v_c = sample.command.v, &x = sample.p_tcp;
  const int last = Np_ - 1;
  for (int i = 0; i < 3; ++i) {
    // One margin for both levels, near while either level is. The side the arm is nearer to (beyond the level the
    // command kept by `beyond`), and the force along its outward normal.
    const double m = last_p_(i, 0);
    const double upper = at(lim.position_upper, i, 0, kInf), lower = at(lim.position_lower, i, 0, -kInf);
    const double above = x[i] - (upper - m), below = lower + m - x[i];
    const bool up = above >= below;
    const double beyond = std::max(above, below), force = up ? sample.f_ext[i] : -sample.f_ext[i];
    // Pinned: the arm stays at the bound while the command keeps off it, now or over its plan.
    const double level = up ? upper : lower, sign = up ? 1.0 : -1.0;
    const bool pin = yields(
        pinned_p_[i], pinned(sign * (level - x[i]), std::max(sign * (level - p_c[i]), last_p_.row(i).maxCoeff())));
    if (learns(held_p_[i], locked_p_[i], beyond, force, m, env_p_[i], last_p_.row(i))) envelope(env_p_[i], e[i]);
    envelope(env_v_[i], ev[i]);
    const bool near_p = tp.position && axisClearance(lim.position_lower, lim.position_upper, i, p_c[i], last) < tp.near;
    info_.position[i] = plan(yielded(target(env_p_[i], tp.position_floor, tp.position_cap), force, pin), near_p,
                             tp.position_rate, last_p_.row(i), out.position.row(i));
    if (tp.lag && (moves(lim.position_upper, i) || moves(lim.position_lower, i) || !lag_p_.row(i).isZero(0.0))) {
      // The levels' inward speed at each step of the preview (between steps k and k+1; the last step keeps the one
      // before it), the faster of the two: the margin is the axis' one, on both levels.
      const auto lag = [&](int k) {
        const int a = std::max(0, std::min(k, Np_ - 2)), b = std::min(a + 1, Np_ - 1);
        const double up = at(lim.position_upper, i, a, kInf) - at(lim.position_upper, i, b, kInf),
                     low = at(lim.position_lower, i, b, -kInf) - at(lim.position_lower, i, a, -kInf);
        return lagMargin(std::max(std::isfinite(up) ? up : 0.0, std::isfinite(low) ? low : 0.0) / period_);
      };
      planSteps(lag, near_p, tp.lag_rate, lag_p_.row(i), lag_p_.row(i));
      out.position.row(i) += lag_p_.row(i);
      info_.position[i] = out.position(i, 0);
    }
    const bool near_v =
        tp.velocity && axisClearance(lim.velocity_lower, lim.velocity_upper, i, v_c[i], last) < tp.near_speed;
    info_.velocity[i] = plan(target(env_v_[i], tp.velocity_floor, tp.velocity_cap), near_v, tp.velocity_rate,
                             last_v_.row(i), out.velocity.row(i));
  }
}

double TrackingMargin::halfspaces(const HalfSpaceRows& rows, const TrackingSample& sample) {
  // n·x <= d: the deviation along the unit normal, the clearance (d − n·x) / |n|; a position half-space's margin is
  // released where the arm is held beyond it and gives way to the force along n, as an axis'.
  const bool position = rows.held != nullptr;
  double largest = 0.0;
  const Eigen::Index count = rows.env.size();
  const bool given = rows.normals.cols() == count && rows.offsets.rows() == count;
  for (Eigen::Index h = 0; h < count && given; ++h) {
    const Eigen::Vector3d n = rows.normals.col(h);
    const double norm = n.norm();
    const double m = rows.last(h, 0), level = at(rows.offsets, h, 0, kInf) / norm, force = n.dot(sample.f_ext) / norm;
    const double arm = n.dot(sample.p_tcp) / norm, beyond = arm - (level - m);
    const bool pin =
        position && yields((*rows.pinned)[h],
                           pinned(level - arm, std::max(level - n.dot(rows.x) / norm, rows.last.row(h).maxCoeff())));
    if (!position || learns((*rows.held)[h], (*rows.locked)[h], beyond, force, m, rows.env[h], rows.last.row(h)))
      envelope(rows.env[h], n.dot(rows.deviation) / norm);
    const double clearance = std::min(level, at(rows.offsets, h, Np_ - 1, kInf) / norm) - n.dot(rows.x) / norm;
    const double goal = target(rows.env[h], rows.floor, rows.cap);
    const bool near = rows.on && clearance < rows.near;
    double first = plan(position ? yielded(goal, force, pin) : goal, near, rows.rate, rows.last.row(h), rows.to.row(h));
    if (position && params_.lag && (moves(rows.offsets, h) || !lag_h_.row(h).isZero(0.0))) {
      const auto lag = [&](int k) {  // the level's inward speed between steps, as the axes'
        const Eigen::Index a = std::max(0, std::min(k, Np_ - 2)), b = std::min<Eigen::Index>(a + 1, Np_ - 1);
        const double fall = at(rows.offsets, h, a, kInf) - at(rows.offsets, h, b, kInf);
        return std::isfinite(fall) ? lagMargin(fall / (norm * period_)) : 0.0;
      };
      planSteps(lag, near, params_.lag_rate, lag_h_.row(h), lag_h_.row(h));
      rows.to.row(h) += lag_h_.row(h);
      first = rows.to(h, 0);
    }
    largest = std::max(largest, first);
  }
  if (!given) {
    rows.to.setZero();
    rows.last.setZero();
  }
  return largest;
}

void TrackingMargin::update(const TrackingSample& sample, double configured_speed, MpicInput& in) {
  if (!params_.enabled) return;
  const TrackingMarginParameters& tp = params_;
  RowMargins& out = in.margins;
  if (out.position.cols() != Np_ || out.halfspaces.rows() != env_h_.size() ||
      out.velocity_halfspaces.rows() != env_vh_.size()) {  // sized once
    out.position.setZero(3, Np_);
    out.halfspaces.setZero(env_h_.size(), Np_);
    out.velocity.setZero(3, Np_);
    out.velocity_halfspaces.setZero(env_vh_.size(), Np_);
  }
  const Eigen::Vector3d &p_c = sample.command.p, &v_c = sample.command.v;
  const Eigen::Vector3d e = sample.p_tcp - p_c, ev = sample.v_tcp - v_c;
  // The lag time: the deviation against the command's velocity, fitted with forgetting (a sample that is not finite
  // is left out: it would stay in the sums).
  if (const double ev_dot = e.dot(v_c), vv = v_c.squaredNorm(); tp.lag && std::isfinite(ev_dot) && std::isfinite(vv)) {
    lag_ev_ = decay_ * lag_ev_ - ev_dot;
    lag_vv_ = decay_ * lag_vv_ + vv;
    lag_ = lag_vv_ > 0.0 ? std::clamp(lag_ev_ / lag_vv_, 0.0, tp.lag_time_cap) : 0.0;
    info_.lag_time = lag_;
  }
  const ConstraintValues& lim = in.limits;  // 1 or Np columns (the limit composer's: Np); an empty field: far
  axes(sample, e, ev, lim, out);
  info_.halfspace =
      halfspaces({lim.halfspace_normals, lim.halfspace_offsets, p_c, e, tp.halfspaces, tp.near, tp.position_floor,
                  tp.position_cap, tp.position_rate, env_h_, last_h_, out.halfspaces, &held_h_, &locked_h_, &pinned_h_},
                 sample);
  info_.velocity_halfspace =
      halfspaces({lim.velocity_halfspace_normals, lim.velocity_halfspace_offsets, v_c, ev, tp.velocity_halfspaces,
                  tp.near_speed, tp.velocity_floor, tp.velocity_cap, tp.velocity_rate, env_vh_, last_vh_,
                  out.velocity_halfspaces, nullptr, nullptr, nullptr},
                 sample);
  // The speed limit (a norm, so no plan over the horizon: the MPIC meets a lowered limit as fast as braking allows).
  envelope(env_s_, sample.v_tcp.norm() - v_c.norm());
  const double limit = std::isnan(in.speed_limit) ? configured_speed : std::min(configured_speed, in.speed_limit);
  const bool near_s = tp.speed && std::isfinite(configured_speed) && limit - v_c.norm() < tp.near_speed;
  speed_margin_ = std::min(near_s ? target(env_s_, tp.velocity_floor, tp.velocity_cap) : 0.0,
                           speed_margin_ + tp.velocity_rate * period_);
  info_.speed = speed_margin_;
  if (speed_margin_ > 0.0) in.speed_limit = std::max(limit - speed_margin_, 0.0);
}

}  // namespace mpic
