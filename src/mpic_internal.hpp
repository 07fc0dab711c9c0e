// Internal to the MPIC's sources (src/mpic*.cpp): the tolerances they share, the clock of one update's solves, the
// row operators the QP backends call back into, and the residual map's structured products (templates, used by
// several of the files).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "axis_ipm.hpp"
#include "mpic/mpic.hpp"
#include "qp_solver.hpp"
#include "soft_ipm.hpp"
#include "step_cost.hpp"

namespace mpic {
namespace mpic_internal {

inline constexpr double kActiveTolerance = 1e-9;    // normalised rows: [m/s²] of Δu along the row
inline constexpr double kFeasibleTolerance = 1e-9;  // physical excess a solved plan may show [m, m/s]
inline constexpr double kSoftDualShare = 0.25;      // of an update's work, the dual's soft solve in a soft episode
// ... and at most the work of this many interior-point iterations (the dual's counted work runs 4–5× faster, so about
// the time of 6–7 of them): where its hot start does not finish in that, the interior point takes the update.
// Measured on bench_contract.py's soft updates after the first, without the rule below (development VM; median /
// p99 / max µs of one run, the max noisy): a quarter of the work alone (2.4e7 multiply-adds at a 9.5 ms period, then
// the interior point) 17 / 1756 / 4141; 20 iterations 44 / 894 / 3191; 30: 17 / 800 / 1128.
inline constexpr double kSoftDualIterations = 30.0;
// ... and, after an update the interior point solved, only where the fewest changes from the dual's cold start to
// that answer, each at the least work a change counts, fit in this many shares (its hot start from its own
// unfinished set is often nearer). Measured as above, each update's least time of three runs: 1 share 106 / 505 /
// 773; 2: 92 / 461 / 587; 4: 32 / 676 / 1105.
inline constexpr double kSoftDualReach = 2.0;
inline constexpr double kSoftSlackWeight = 1e-4;  // quadratic slack weight, relative to λmax(R)
inline constexpr double kTailCap = 4.0;  // a measured tail of the update counts as at most this many times their median
inline constexpr int kInteriorPointIterations = 60;  // of one axis' interior point before the backend takes the axis
// A step's norm-polytope rows are clear (left uncomputed by the checks) when the norm is below their level by this
// much per unit row: every facet then holds with that margin and none is active (kActiveTolerance).
inline constexpr double kClearMargin = 1e-6;
// The least speed limit a cycle may ask for [m/s]: at exactly 0 every facet of the speed polytope passes through
// the origin, all are active at once at every step and the active set degenerates (solves of 1.7 ms measured
// with a person standing next to the arm); 0.1 mm/s is a standstill for any arm.
inline constexpr double kStandstillSpeed = 1e-4;

/// A diagonal weight: the axes' problems separate, and H has no block between two axes.
inline bool offDiagonalZero(const Eigen::Matrix3d& R) {
  return R(0, 1) == 0.0 && R(0, 2) == 0.0 && R(1, 0) == 0.0 && R(1, 2) == 0.0 && R(2, 0) == 0.0 && R(2, 1) == 0.0;
}

/// The Status a QP outcome other than Solved gives the update.
inline Status failedStatus(QpOutcome o) {
  return o == QpOutcome::OverBudget      ? Status::OverBudget
         : o == QpOutcome::MaxIterations ? Status::MaxIterations
                                         : Status::Infeasible;
}

}  // namespace mpic_internal

/// What is left of the time budget for a solve, from the start of the update [s]. A reserve is kept for the work
/// after the last solve (checking and applying the plan, or the fallback), so that the whole update stays within
/// the budget: the larger of the work before the solve (the same row passes over the prediction) and the measured
/// tails of the last cycles (tail_cost_: their largest, with the solvers' margin; a preempted tail counts as
/// kTailCap times their median at most, so it cannot take the whole budget for kStepWindow cycles). The margin
/// (solver.time_budget_margin_us) is kept back on top, for an interruption of the machine after the last check.
struct Mpic::SolveClock {
  using Clock = std::chrono::steady_clock;
  Clock::time_point t0;                         // the update's start
  double budget_s = kInf;                       // solver.time_budget_us
  double reserve_s = 0.0;                       // kept for the work after the last solve
  std::optional<Clock::time_point> tail_begun;  // when the last solve returned (under a budget)

  /// The reserve from the work so far and the tails' estimated cost `tail_s`, plus `margin_s`.
  void reserve(double tail_s, double margin_s) {
    reserve_s = std::max(std::chrono::duration<double>(Clock::now() - t0).count(), tail_s) + margin_s;
  }
  double remaining() const {
    if (!std::isfinite(budget_s)) return kInf;  // no budget: no clock read
    return budget_s - reserve_s - std::chrono::duration<double>(Clock::now() - t0).count();
  }
  /// A solve returned: the tail begins.
  void solved() {
    if (std::isfinite(budget_s)) tail_begun = Clock::now();
  }
};

// The rows of the hard problem (A Δu) or of the soft one ([A Δu − S s; A_soft Δu + s], z = [Δu; s]), from the
// prediction.
class Mpic::RowOperator final : public RowProduct {
 public:
  RowOperator(const Mpic& mpic, bool soft) : mpic_(mpic), soft_(soft) {}
  void multiply(const Eigen::VectorXd& x, Eigen::VectorXd& Ax) const override {
    if (!soft_) return mpic_.multiplyRows(x, Ax);
    mpic_.multiplyRows(x.head(mpic_.n_), mpic_.soft_Ax_);
    Ax.head(mpic_.m_) = mpic_.soft_Ax_;
    for (std::size_t j = 0; j < mpic_.soft_rows_.size(); ++j) {
      const int r = mpic_.soft_rows_[j];
      const double s = x[mpic_.n_ + static_cast<int>(j)];
      Ax[r] -= s;
      Ax[mpic_.m_ + static_cast<int>(j)] = mpic_.soft_Ax_[r] + s;
    }
  }
  bool multiplySome(const Eigen::VectorXd& x, const int* rows, int count, Eigen::VectorXd& Ax) const override {
    if (soft_) return false;  // the soft rows' slacks: the solver's rows of A (the soft problem is solved rarely)
    mpic_.multiplySomeRows(x, rows, count, Ax);
    return true;
  }
  bool multiplyHessian(const Eigen::VectorXd& x, Eigen::VectorXd& Hx) const override {
    // The soft problem's Hessian is [H 0; 0 w I] (the slack weights).
    mpic_.hessianTimes(x.head(mpic_.n_), Hx);
    if (soft_)
      Hx.tail(x.size() - mpic_.n_) =
          mpic_.Hs_.diagonal().tail(x.size() - mpic_.n_).cwiseProduct(x.tail(x.size() - mpic_.n_));
    return true;
  }

 private:
  const Mpic& mpic_;
  bool soft_;
};

// One axis' rows and Hessian block for its own QP (solver.split_axes), from the full problem's prediction.
class Mpic::AxisOperator final : public RowProduct {
 public:
  AxisOperator(const Mpic& mpic, std::size_t slot) : mpic_(mpic), slot_(slot) {}
  void multiply(const Eigen::VectorXd& x, Eigen::VectorXd& Ax) const override {
    mpic_.multiplyAxisRows(mpic_.axes_[slot_], x, Ax);
  }
  bool multiplyHessian(const Eigen::VectorXd& x, Eigen::VectorXd& Hx) const override {
    mpic_.axisHessianTimes(mpic_.axes_[slot_].axis, x, Hx);
    return true;
  }

 private:
  const Mpic& mpic_;
  std::size_t slot_;  // in axes_ (the vector does not move after construction)
};

// The residual map r = T Δu + r0 per axis is T = G Φ (Φ: the running sum u_k = Σ_{j<=k} Δu_j; G: r_k = u_k + κ p_k
// + δ v_k on the prediction from a zero start, κ = K/M, δ = D/M). So T, T⁻¹ and Tᵀ act by one pass over the horizon,
// O(Np) per axis instead of the dense O(Np²), and they equal the matrices T_, T_⁻¹ and T_ᵀ to rounding.
template <typename In, typename Out>
inline void Mpic::residualTimes(const In& du, Out&& out) const {
  Eigen::Vector3d u = Eigen::Vector3d::Zero(), p = u, v = u;
  for (int k = 0; k < params_.Np; ++k) {
    u += du.template segment<3>(3 * k);
    out.template segment<3>(3 * k) = u.array() + kappa_ * p.array() + delta_ * v.array();
    model_.integrate(p, v, u);
  }
}

template <typename Out>
inline void Mpic::residualTransposeTimes(const Eigen::VectorXd& y, Out&& out) const {
  // (Gᵀ y)_j = y_j + Σ_{k>j} (κ c(k, j) + δ Ts) y_k through the adjoint state (μp, μv) of the prediction, then Φᵀ:
  // the running sum from the end.
  const double Ts = model_.period(), beta = model_.beta();
  Eigen::Array3d mp = Eigen::Array3d::Zero(), mv = mp, sum = mp;
  for (int k = params_.Np - 1; k >= 0; --k) {
    const Eigen::Array3d yk = y.segment<3>(3 * k).array();
    sum += yk + beta * mp + Ts * mv;
    out.template segment<3>(3 * k) = sum;
    mv += delta_ * yk + Ts * mp;
    mp += kappa_ * yk;
  }
}

}  // namespace mpic
