// The soft interior point's polish (soft_ipm.hpp): the active set of the converged iterate solved exactly, so that
// the answer is the soft problem's to rounding rather than to the interior point's tolerances. See polish() for the
// roles a row takes and the checks the result must pass.
#include <algorithm>
#include <cmath>
#include <limits>

#include "soft_ipm.hpp"

namespace mpic {
namespace {
constexpr int kPolishSteps = 8;             // augmented Lagrangian steps on an active set (each one Riccati pass)
constexpr int kPolishRounds = 4;            // active sets the polish tries
constexpr double kPolishWeight = 1e8;       // their penalty, relative to 1 + the largest residual weight
constexpr double kPolishTolerance = 1e-14;  // a held row's |c − bound| at which the polish has converged
constexpr double kPolishContraction = 0.5;  // the least fall of the worst miss a step that goes on
// A polish tried before the interior point has converged keeps a row free only within rounding of its bound: the
// iterate's tolerance is not yet the answer's.
constexpr double kEarlyTolerance = 1e-13;
}  // namespace

bool SoftInteriorPoint::polish(bool converged) {
  // The interior point's active set, solved exactly: a side is active where its multiplier exceeds its slack (the
  // multiplier in units of the penalty on a soft row's sides). Each row is then free, held at a bound (c = b: a hard
  // row's active side, a soft row's active side with its slack at 0, or the midpoint of a soft row's crossed bounds),
  // or a soft row whose slack is its excess over one side (σ = lo − c or c − hi, a quadratic term on c). That
  // equality-constrained problem is solved by the augmented Lagrangian from the interior point's multipliers
  // (activeSetSolve). Where its solution is not the soft problem's (a multiplier of the wrong sign, a free row
  // beyond a bound: a side the interior point's tolerance left undecided), those rows change their role and it is
  // solved again, at most kPolishRounds times; else the interior point's iterate stands, to its tolerances.
  r_keep_ = r_;
  s_keep_ = s_;
  sigma_keep_ = sigma_;
  polished_work_ = 0.0;
  for (int j = 0; j < m_; ++j) {
    setMode(j, role(j));
    y_[j] = mode_[j] == Mode::Free || mode_[j] == Mode::OverLower || mode_[j] == Mode::OverUpper
                ? 0.0
                : z_(Lower, j) * has_(Lower, j) - z_(Upper, j) * has_(Upper, j);
  }
  for (int round = 0; round < kPolishRounds; ++round) {
    if (!activeSetSolve(converged)) return restore();
    if (reviseActiveSet(converged ? kPrimalTolerance : kEarlyTolerance)) return true;
  }
  return restore();
}

SoftInteriorPoint::Mode SoftInteriorPoint::role(int j) const {
  const bool soft = soft_[j] > 0.0;
  const double unit = soft ? rho_ : 1.0;
  const bool lower = has_(Lower, j) > 0.0 && z_(Lower, j) > unit * t_(Lower, j);
  const bool upper = has_(Upper, j) > 0.0 && z_(Upper, j) > unit * t_(Upper, j);
  const bool at_zero = !soft || z_(Slack, j) > unit * t_(Slack, j);
  const bool at_lower = lower && (!upper || z_(Lower, j) >= z_(Upper, j));
  if (lower && upper && !at_zero && lo_[j] > hi_[j]) return Mode::Crossed;
  if (lower || upper)
    return at_zero ? (at_lower ? Mode::AtLower : Mode::AtUpper) : (at_lower ? Mode::OverLower : Mode::OverUpper);
  if (at_zero) return Mode::Free;
  return d_(Lower, j) < d_(Upper, j) ? Mode::OverLower : Mode::OverUpper;  // a slack above 0, no side taken
}

int SoftInteriorPoint::countChanges() const {
  int changes = 0;
  for (int j = 0; j < m_; ++j) {
    switch (polished_ ? mode_[j] : role(j)) {
      case Mode::Free: break;
      case Mode::AtLower:
      case Mode::AtUpper: changes += 1; break;
      case Mode::OverLower:
      case Mode::OverUpper: changes += 2; break;
      case Mode::Crossed: changes += 3; break;
    }
  }
  return changes;
}

bool SoftInteriorPoint::restore() {
  r_ = r_keep_;
  s_ = s_keep_;
  sigma_ = sigma_keep_;
  return false;
}

void SoftInteriorPoint::setMode(int j, Mode mode) {
  mode_[j] = mode;
  if (mode == Mode::Free || mode == Mode::OverLower || mode == Mode::OverUpper) y_[j] = 0.0;
  bound_[j] = mode == Mode::AtLower ? lo_[j] : mode == Mode::AtUpper ? hi_[j] : 0.5 * (lo_[j] + hi_[j]);
}

bool SoftInteriorPoint::activeSetSolve(bool converged) {
  // min the objective s.t. c_j = bound_j on the held rows, by steps of the augmented Lagrangian
  // − y (c − b) + ½ w (c − b)² from the interior point's iterate, each one Riccati pass (the factors of the first:
  // the terms' weights are the same every step), y ← y − w (c − b) after each.
  const double weight = kPolishWeight * (1.0 + W_.cwiseAbs().maxCoeff());
  r_ = r_keep_;
  s_ = s_keep_;
  values(s_, r_, true, c_);
  double last = std::numeric_limits<double>::infinity();  // the last step's worst miss
  for (int step = 0; step < kPolishSteps; ++step) {
    for (int j = 0; j < m_; ++j) {
      switch (mode_[j]) {
        case Mode::Free: hc_[j] = gc_[j] = 0.0; break;
        case Mode::AtLower:
        case Mode::AtUpper:
        case Mode::Crossed:
          hc_[j] = weight;
          gc_[j] = y_[j] - weight * (c_[j] - bound_[j]);
          break;
        case Mode::OverLower:  // ρ σ + ½ ε σ², σ = lo − c
          hc_[j] = eps_;
          gc_[j] = rho_ + eps_ * (lo_[j] - c_[j]);
          break;
        case Mode::OverUpper:  // σ = c − hi
          hc_[j] = eps_;
          gc_[j] = -(rho_ + eps_ * (c_[j] - hi_[j]));
          break;
      }
    }
    // A pass costs about half an iteration with the factors, a third without: within what the solve has left.
    const double pass = (step == 0 ? 0.5 : 0.3) * workPerIteration();
    if (polished_work_ + pass > polish_work_limit_) return false;
    riccati(step == 0);
    polished_work_ += pass;
    r_ += dr_;
    s_ += ds_;
    values(s_, r_, true, c_);
    double worst = 0.0;  // the largest miss, relative to kPolishTolerance
    for (int j = 0; j < m_; ++j) {
      if (mode_[j] != Mode::AtLower && mode_[j] != Mode::AtUpper && mode_[j] != Mode::Crossed) continue;
      const double miss = c_[j] - bound_[j];
      y_[j] -= weight * miss;
      worst = std::max(worst, std::abs(miss) / (kPolishTolerance * (1.0 + std::abs(bound_[j]))));
    }
    if (worst <= 1.0) return r_.allFinite();
    // On rows that can all be held the misses fall by orders of magnitude a step (3 steps from the interior point's
    // iterate, measured, some by less); where they cannot (more rows held than the plan can meet at once) they stall.
    // An early polish gives up at a fall of less than 2× (the interior point goes on); the converged one takes its
    // kPolishSteps (else the iterate's 1e-10 stands: a plan 2.8e-12 m off the dual's, tests/cpp/test_limits.cpp).
    if (!converged && !(worst <= kPolishContraction * last)) return false;
    last = worst;
  }
  return false;
}

bool SoftInteriorPoint::reviseActiveSet(double ctol) {
  // Whether the active-set solution is a solution of the soft problem: every side met, every multiplier of the sign
  // (and, on a soft row, within the penalty) its side needs. Where not, the rows that break it change their role:
  // a held row of the wrong sign is let go (a soft row past its penalty goes over its bound), a free row beyond a
  // bound is held there, a row over its bound by less than nothing is held at it. The slacks on success.
  const double ytol = 1e-9 * std::max(1.0, y_.cwiseAbs().maxCoeff());
  bool solution = true;
  for (int j = 0; j < m_; ++j) {
    const double c = c_[j];
    const bool low = has_(Lower, j) > 0.0, up = has_(Upper, j) > 0.0, soft = soft_[j] > 0.0;
    switch (mode_[j]) {
      case Mode::Free:
        sigma_[j] = 0.0;
        if (low && c < lo_[j] - ctol)
          setMode(j, Mode::AtLower);
        else if (up && c > hi_[j] + ctol)
          setMode(j, Mode::AtUpper);
        else
          continue;
        break;
      case Mode::AtLower:
      case Mode::AtUpper: {
        sigma_[j] = 0.0;
        const bool at_lower = mode_[j] == Mode::AtLower;
        const double push = at_lower ? y_[j] : -y_[j];  // the multiplier of the held side
        if (push < -ytol)
          setMode(j, Mode::Free);
        else if (soft && push > rho_ + ytol)
          setMode(j, at_lower ? Mode::OverLower : Mode::OverUpper);
        else if (at_lower ? up && c > hi_[j] + ctol : low && c < lo_[j] - ctol)
          setMode(j, soft ? Mode::Crossed : at_lower ? Mode::AtUpper : Mode::AtLower);
        else
          continue;
        break;
      }
      case Mode::Crossed:
        sigma_[j] = 0.5 * (lo_[j] - hi_[j]);
        if (std::abs(y_[j]) <= rho_ + eps_ * sigma_[j] + ytol) continue;
        setMode(j, y_[j] > 0.0 ? Mode::OverLower : Mode::OverUpper);
        break;
      case Mode::OverLower:
      case Mode::OverUpper: {
        const bool over_lower = mode_[j] == Mode::OverLower;
        const double sg = over_lower ? lo_[j] - c : c - hi_[j];
        sigma_[j] = std::max(sg, 0.0);
        if (sg < -ctol)
          setMode(j, over_lower ? Mode::AtLower : Mode::AtUpper);
        else if (over_lower ? up && c - sg > hi_[j] + ctol : low && c + sg < lo_[j] - ctol)
          setMode(j, Mode::Crossed);
        else
          continue;
        break;
      }
    }
    solution = false;
  }
  return solution;
}

}  // namespace mpic
