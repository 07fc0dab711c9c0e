// The environment model in the prediction (MpicInput::environment, spec §12): the contact's spring and damper per
// axis, in the cost (the impedance's K + K_e, D + D_e on the plan's state) and in the contact-force levels of the
// axis position rows (ConstraintParameters::force_limit).
#include <algorithm>
#include <cmath>

#include "mpic/mpic.hpp"
#include "mpic_internal.hpp"

namespace mpic {

namespace {
constexpr double kMaxEnvironment = 1e7;  // [N/m] and [N s/m]
constexpr double kRebuildShare = 0.01;   // a model that moves by less leaves the Hessian as it is
constexpr double kForceBraking = 0.9;    // a force beyond the limit is brought back braking at this share of the limit
constexpr double kForceStep = 0.05;      // the share of the way to the force limit step k may go: k times this ...
constexpr double kForceBackStep = 0.25;  // ... or this, back from beyond the limit ...
constexpr double kForceShare = 0.5;      // ... up to this share
}  // namespace

bool Mpic::applyEnvironment(const EnvironmentModel& env, bool& valid) {
  const auto sane = [](const Eigen::Vector3d& x) {
    return x.allFinite() && x.minCoeff() >= 0.0 && x.maxCoeff() <= kMaxEnvironment;
  };
  bool rebuild = false;
  if (sane(env.stiffness) && sane(env.damping)) {
    const auto& imp = params_.impedance;
    // Replaced where the axis' coefficient moves by more than 1 % of the impedance's plus the model's, or starts or
    // ends (exactly zero: the paper's prediction, bit for bit).
    for (int i = 0; i < 3; ++i) {
      const auto moved = [](double now, double used, double base) {
        return (now == 0.0) != (used == 0.0) || std::abs(now - used) > kRebuildShare * (base + used);
      };
      if (moved(env.stiffness[i], env_k_[i], imp.K[i]) || moved(env.damping[i], env_d_[i], imp.D[i])) {
        env_k_[i] = env.stiffness[i];
        env_d_[i] = env.damping[i];
        rebuild = true;
      }
    }
  } else {
    valid = false;
  }
  // The force levels: |f_0 − K_e (p_k − p_0)| <= f_0 + s_k (±F_max − f_0) along each axis with a model and a limit,
  // s_k = min(k kForceStep, kForceShare), back from beyond the limit kForceBackStep (forceLevel): here the full way,
  // p_0 + (f_0 ± F_max) / K_e. Within the limit whenever f_0 is. The damper's part is left out of the rows: a plan that
  // slows toward the contact only lowers it (|v_k| <= |v_0| along the axis).
  const auto& limit = params_.constraints.force_limit;
  const bool set_before = force_lo_.array().isFinite().any() || force_hi_.array().isFinite().any();
  for (int i = 0; i < 3; ++i) {
    const bool on = std::isfinite(limit[i]) && env_k_[i] > 0.0;
    const double at = state_.p[i];
    force_lo_[i] = on ? at + (last_f_[i] - limit[i]) / env_k_[i] : -kInf;
    force_hi_[i] = on ? at + (last_f_[i] + limit[i]) / env_k_[i] : kInf;
  }
  // The levels move with p_0, v_0 and f_0 (forceLevel): the rows are rewritten every cycle a level is set, and the
  // cycle after the last, to free them.
  force_moved_ = set_before || force_lo_.array().isFinite().any() || force_hi_.array().isFinite().any();
  return rebuild;
}

double Mpic::forceLevel(int i, int step, bool upper) const {
  const double full = upper ? force_hi_[i] : force_lo_[i];
  if (!std::isfinite(full)) return full;
  // Step k goes the share s_k of the way: step 1's is one cycle's gain of a loop through the force measured late
  // (filtered, the arm lagging the command). The whole way made the force chatter about the limit, and half of it at
  // every step still did, every other cycle; so toward the limit step 1 goes a twentieth. Back from beyond it, a
  // quarter: a contact too stiff to meet at speed within the limit (20 kN/m at 0.25 m/s) stays over it for less. The
  // plan's end keeps half the way, so the plan still slows before the contact from Np steps ahead.
  const bool beyond = upper ? full < state_.p[i] : full > state_.p[i];
  const double level =
      state_.p[i] + std::min((beyond ? kForceBackStep : kForceStep) * step, kForceShare) * (full - state_.p[i]);
  if (!std::isfinite(brake_accel_)) return level;
  // Where braking along the axis at a share of the acceleration limit takes p_c by step k: the level never asks for
  // more (a level ahead of it is the force limit's own).
  const double t = step * model_.period(), a = kForceBraking * brake_accel_;
  const double reach = state_.p[i] + state_.v[i] * t + (upper ? -0.5 : 0.5) * a * t * t;
  return upper ? std::max(level, reach) : std::min(level, reach);
}

}  // namespace mpic
