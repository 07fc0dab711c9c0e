// The axis interior point (axis_ipm.hpp): Mehrotra's predictor-corrector (S. Mehrotra, "On the implementation of a
// primal-dual interior point method", SIAM J. Optim. 2, 1992) with the Newton systems solved as linear-quadratic
// problems by a Riccati recursion (C. V. Rao, S. J. Wright, J. B. Rawlings, "Application of interior-point methods
// to model predictive control", J. Optim. Theory Appl. 99, 1998).
//
// Each finite side of a row is d_i = a_iᵀ s_{k_i} − b_i >= 0 with slack t_i >= 0 (d_i − t_i = 0 at the solution)
// and multiplier z_i >= 0. With Δt and Δz eliminated, the Newton step minimizes
//   Σ_k ½ w_k Δr_k² + w_k r_k Δr_k + Σ_i ½ (z_i/t_i) (a_iᵀ Δs)² − γ_i a_iᵀ Δs,
//   γ_i = z_i + (rc_i − z_i (d_i − t_i)) / t_i,
// over the linear dynamics Δs_{k+1} = Ā Δs_k + b Δr_k, Δs_0 = 0, where rc is the complementarity target
// (−t z, or Mehrotra's corrected one).
#include "axis_ipm.hpp"

#include <algorithm>
#include <cmath>

namespace mpic {
namespace {
constexpr double kPrimalTolerance = 1e-10;  // |d − t| of every side: rows met to this [A's unit rows]
constexpr double kDualTolerance = 1e-9;     // stationarity, relative to its largest term (and 1): its rounding
                                            // floor was measured at 1e-10 to 9e-10 on a hard random case
constexpr double kGapTolerance = 1e-13;     // mean t z, relative to 1 + max |w r0|
constexpr double kBoundary = 0.995;         // fraction of the step to the boundary of t, z >= 0
constexpr double kWarmFloor = 1e-3;         // least slack and multiplier of a warm start
}  // namespace

AxisInteriorPoint::AxisInteriorPoint(int Np, const std::vector<Row>& rows) : N_(Np), rows_(rows) {
  w_.setOnes(N_);
  r0_.setZero(N_);
  r_.setZero(N_);
  r_start_.setZero(N_);
  dr_.setZero(N_);
  S_.setOnes(N_);
  qr_.setZero(N_);
  s_.setZero(2, N_ + 1);
  ds_.setZero(2, N_ + 1);
  G_.setZero(2, N_);
  const int c = 2 * static_cast<int>(rows_.size());
  side_a_.setZero(2, c);
  side_step_.assign(c, 0);
  side_key_.assign(c, 0);
  side_begin_.assign(N_ + 2, 0);
  dropped_.reserve(c);
  last_z_.setZero(c);
  row_begin_.assign(N_ + 2, 0);
  for (int k = 1, row = 0; k <= N_ + 1; ++k) {
    row_begin_[k] = row;
    while (row < static_cast<int>(rows_.size()) && rows_[row].step == k) ++row;
  }
  for (auto* v : {&side_b_, &d_, &t_, &z_, &inv_t_, &rp_, &gamma_, &dt_, &dz_, &rc_}) v->setZero(c);
  // The first estimate of an iteration's cost: one factorization and two directions on an empty row set (work N).
  const auto t0 = std::chrono::steady_clock::now();
  direction(rc_, true);
  direction(rc_, false);
  iteration_cost_.fill(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / N_);
}

void AxisInteriorPoint::setModel(double Ts, double beta, double kappa, double delta,
                                 const Eigen::Ref<const Eigen::VectorXd>& weights) {
  // u = r − r0 − κ p − δ v into p⁺ = p + Ts v + β u, v⁺ = v + Ts u.
  Ts_ = Ts;
  beta_ = beta;
  a00_ = 1.0 - beta * kappa;
  a01_ = Ts - beta * delta;
  a10_ = -Ts * kappa;
  a11_ = 1.0 - Ts * delta;
  b0_ = beta;
  b1_ = Ts;
  w_ = weights;
  kappa_ = kappa;
  delta_ = delta;
}

void AxisInteriorPoint::simulate() {
  s_.col(0).setZero();
  for (int k = 0; k < N_; ++k) {
    const double p = s_(0, k), v = s_(1, k), e = r_[k] - r0_[k];
    s_(0, k + 1) = a00_ * p + a01_ * v + b0_ * e;
    s_(1, k + 1) = a10_ * p + a11_ * v + b1_ * e;
  }
}

void AxisInteriorPoint::buildSides(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, bool screen, Start start) {
  sides_ = 0;
  dropped_.clear();
  side_begin_[0] = 0;
  for (int k = 1; k <= N_; ++k) {
    side_begin_[k] = sides_;
    // The same row of the next step (rows of a step in the same order, where two steps have as many): its
    // multiplier of the last solve starts this one (receding horizon); the last step keeps its own.
    const int count = row_begin_[k + 1] - row_begin_[k];
    const int shift = start == Start::Moved && k < N_ && row_begin_[k + 2] - row_begin_[k + 1] == count ? count : 0;
    for (int row = row_begin_[k]; row < row_begin_[k + 1]; ++row) {
      const Row& rw = rows_[row];
      const bool has_lo = std::abs(lo[row]) < kQpInfinity, has_hi = std::abs(hi[row]) < kQpInfinity;
      // A two-sided row's farther side is left out: the solution would have to move more than half the distance
      // between them, from where the last solve (moved one step) put it, to reach it (checked when solved).
      const double value = rw.cp * s_(0, k) + rw.cv * s_(1, k), mid = 0.5 * (lo[row] + hi[row]);
      for (const int upper : {0, 1}) {
        if (!(upper ? has_hi : has_lo)) continue;  // ±inf, ±kQpInfinity: no side
        const int key = 2 * row + upper;
        if (screen && has_lo && has_hi && (upper ? value < mid : value > mid)) {
          dropped_.push_back(key);
          continue;
        }
        const double sign = upper ? -1.0 : 1.0;
        side_a_(0, sides_) = sign * rw.cp;
        side_a_(1, sides_) = sign * rw.cv;
        side_b_[sides_] = sign * (upper ? hi[row] : lo[row]);
        side_step_[sides_] = k;
        side_key_[sides_] = key;
        z_[sides_] = start == Start::Cold ? 1.0 : std::max(last_z_[key + 2 * shift], kWarmFloor);
        ++sides_;
      }
    }
  }
  side_begin_[N_ + 1] = sides_;
}

bool AxisInteriorPoint::droppedHold(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) const {
  for (const int key : dropped_) {
    const Row& rw = rows_[key / 2];
    const double value = rw.cp * s_(0, rw.step) + rw.cv * s_(1, rw.step);
    if (key % 2 ? value > hi[key / 2] + kPrimalTolerance : value < lo[key / 2] - kPrimalTolerance) return false;
  }
  return true;
}

void AxisInteriorPoint::direction(const Eigen::VectorXd& rc, bool factor) {
  // Backwards: with `factor`, the Riccati recursion P_N = Q_N, S_k = w_k + bᵀ P b, G_k = bᵀ P Ā,
  // P_k = Q_k + Āᵀ P Ā − G_kᵀ G_k / S_k (Q_k = Σ z/t a aᵀ), kept as 1/S_k and the gains K_k = G_k / S_k; and the
  // linear terms p_k (q_k = −Σ γ_i a_i) in the same pass, their chain independent of P's (the two overlap).
  // Forwards: the states and inputs, each side's Δt and Δz, and the most negative Δt/t and Δz/z (the step length).
  const int n = sides_;
  gamma_.head(n) =
      z_.head(n).array() + (rc.head(n).array() - z_.head(n).array() * rp_.head(n).array()) * inv_t_.head(n).array();
  double P00 = 0.0, P01 = 0.0, P11 = 0.0, p0 = 0.0, p1 = 0.0;
  const auto addStage = [&](int k) {
    for (int i = side_begin_[k]; i < side_begin_[k + 1]; ++i) {
      const double x = side_a_(0, i), y = side_a_(1, i);
      p0 -= gamma_[i] * x;
      p1 -= gamma_[i] * y;
      if (factor) {
        const double h = z_[i] * inv_t_[i];
        P00 += h * x * x;
        P01 += h * x * y;
        P11 += h * y * y;
      }
    }
  };
  addStage(N_);
  for (int k = N_ - 1; k >= 0; --k) {
    if (factor) {
      const double Pb0 = P00 * b0_ + P01 * b1_, Pb1 = P01 * b0_ + P11 * b1_;
      const double inv = 1.0 / (w_[k] + b0_ * Pb0 + b1_ * Pb1);  // the stage's one division
      const double g0 = Pb0 * a00_ + Pb1 * a10_, g1 = Pb0 * a01_ + Pb1 * a11_;
      S_[k] = inv;
      G_(0, k) = g0 * inv;
      G_(1, k) = g1 * inv;
      if (k > 0) {
        const double M00 = P00 * a00_ + P01 * a10_, M01 = P00 * a01_ + P01 * a11_;
        const double M10 = P01 * a00_ + P11 * a10_, M11 = P01 * a01_ + P11 * a11_;
        P00 = a00_ * M00 + a10_ * M10 - g0 * G_(0, k);
        P01 = a00_ * M01 + a10_ * M11 - g0 * G_(1, k);
        P11 = a01_ * M01 + a11_ * M11 - g1 * G_(1, k);
      }
    }
    const double q = w_[k] * r_[k] + b0_ * p0 + b1_ * p1;
    qr_[k] = q;
    if (k == 0) break;
    const double n0 = a00_ * p0 + a10_ * p1 - G_(0, k) * q;
    const double n1 = a01_ * p0 + a11_ * p1 - G_(1, k) * q;
    p0 = n0;
    p1 = n1;
    addStage(k);
  }
  double most_t = 0.0, most_z = 0.0;
  ds_.col(0).setZero();
  for (int k = 0; k < N_; ++k) {
    const double x = ds_(0, k), y = ds_(1, k);
    const double dr = -(G_(0, k) * x + G_(1, k) * y + qr_[k] * S_[k]);
    dr_[k] = dr;
    const double nx = a00_ * x + a01_ * y + b0_ * dr, ny = a10_ * x + a11_ * y + b1_ * dr;
    ds_(0, k + 1) = nx;
    ds_(1, k + 1) = ny;
    for (int i = side_begin_[k + 1]; i < side_begin_[k + 2]; ++i) {  // off the recursion's chain: overlapped
      const double dt = rp_[i] + side_a_(0, i) * nx + side_a_(1, i) * ny;
      const double dz = (rc[i] - z_[i] * dt) * inv_t_[i];
      dt_[i] = dt;
      dz_[i] = dz;
      // dt/t < most_t without a division (t > 0); the division only for a new minimum.
      if (dt < most_t * t_[i]) most_t = dt * inv_t_[i];
      if (dz < most_z * z_[i]) most_z = dz / z_[i];
    }
  }
  most_ = std::min(most_t, most_z);
}

double AxisInteriorPoint::stepLength(double tau) const {
  // The largest α <= 1 with t + α Δt >= (1 − tau) t and z + α Δz >= (1 − tau) z, from the last direction's
  // most negative ratio.
  return most_ < 0.0 ? std::min(1.0, -tau / most_) : 1.0;
}

double AxisInteriorPoint::stationarity() {
  // w_k r_k − bᵀ λ_{k+1}, λ_k = Σ_{i at k} z_i a_i + Āᵀ λ_{k+1} (the adjoint of the dynamics).
  // Relative to the size of its terms (their rounding is what is left of it at the end).
  double l0 = 0.0, l1 = 0.0, worst = 0.0, size = 1.0;
  for (int k = N_; k >= 1; --k) {
    for (int i = side_begin_[k]; i < side_begin_[k + 1]; ++i) {
      l0 += z_[i] * side_a_(0, i);
      l1 += z_[i] * side_a_(1, i);
    }
    const double cost = w_[k - 1] * r_[k - 1], rows = b0_ * l0 + b1_ * l1;
    worst = std::max(worst, std::abs(cost - rows));
    size = std::max({size, std::abs(cost), std::abs(b0_ * l0), std::abs(b1_ * l1)});
    const double n0 = a00_ * l0 + a10_ * l1, n1 = a01_ * l0 + a11_ * l1;
    l0 = n0;
    l1 = n1;
  }
  return worst / size;
}

QpResult AxisInteriorPoint::solve(const Eigen::Ref<const Eigen::VectorXd>& r0, const Eigen::VectorXd& lo,
                                  const Eigen::VectorXd& hi, Eigen::Ref<Eigen::VectorXd> du, double time_limit_s,
                                  int max_iterations, bool warm_start) {
  const auto start = std::chrono::steady_clock::now();
  QpResult res;
  res.outcome = QpOutcome::Failed;
  r0_ = r0;
  // Warm start from the last solution (or the iterate a budget interrupted): the receding horizon moves it one step
  // (r_k ← r_{k+1}, a side's multiplier ← its row's at the next step), the last step kept; the slacks follow from
  // the residuals, floored at kWarmFloor like the multipliers (an iterate on the boundary cannot move). The stream
  // at Np = 50…200: 13-16 iterations for the two axes together instead of 27 from IC.
  const bool warm = warm_start && solved_;
  if (warm)
    for (int k = 0; k + 1 < N_; ++k) r_[k] = r_[k + 1];
  else
    r_.setZero();  // IC, the unconstrained optimum
  r_start_ = r_;
  double scale = 1.0;
  for (int k = 0; k < N_; ++k) scale = std::max(scale, 1.0 + std::abs(w_[k] * r0_[k]));
  // Warm, screened first: a two-sided row's farther side from the moved solution is left out (fewer sides, and the
  // same answer where the solution meets them: the screened problem relaxes the full one); where it does not, again
  // from the same start with every side (on from the screened solution, an iterate on the boundary, measured slow).
  // From IC (a poor guess of where the solution lies: most random cases broke a side left out) every side.
  const Start from = warm ? Start::Moved : Start::Cold;
  for (bool screen = warm;; screen = false) {
    simulate();
    buildSides(lo, hi, screen, from);
    for (int i = 0; i < sides_; ++i) {
      const int k = side_step_[i];
      d_[i] = side_a_(0, i) * s_(0, k) + side_a_(1, i) * s_(1, k) - side_b_[i];
      t_[i] = from == Start::Cold ? std::max(d_[i], 1.0) : std::max(d_[i], kWarmFloor);
    }
    iterate(start, time_limit_s, max_iterations, scale, res);
    if (res.outcome == QpOutcome::Failed) return res;
    if (res.outcome == QpOutcome::Solved && screen && !droppedHold(lo, hi)) {
      ++screen_misses_;
      r_ = r_start_;
      continue;
    }
    last_z_.setZero();  // solved or interrupted: this iterate starts the next solve
    for (int i = 0; i < sides_; ++i) last_z_[side_key_[i]] = z_[i];
    if (res.outcome != QpOutcome::Solved) return res;
    break;
  }
  // The input increments of the solution.
  double up = 0.0, p = 0.0, v = 0.0;
  for (int k = 0; k < N_; ++k) {
    const double u = r_[k] - r0_[k] - kappa_ * p - delta_ * v;
    du[k] = u - up;
    up = u;
    p += Ts_ * v + beta_ * u;
    v += Ts_ * u;
  }
  return res;
}

void AxisInteriorPoint::iterate(std::chrono::steady_clock::time_point start, double time_limit_s, int max_iterations,
                                double scale, QpResult& res) {
  if (sides_ == 0) {
    res.outcome = QpOutcome::Solved;
    solved_ = true;
    return;
  }
  const double m = static_cast<double>(sides_), work = N_ + m;  // an iteration's work: stages and sides
  for (;;) {
    const int n = sides_;
    const double mu = t_.head(n).dot(z_.head(n)) / m;
    rp_.head(n) = d_.head(n) - t_.head(n);
    const double primal = rp_.head(n).cwiseAbs().maxCoeff();
    if (primal <= kPrimalTolerance && mu <= kGapTolerance * scale && stationarity() <= kDualTolerance) {
      res.outcome = QpOutcome::Solved;
      solved_ = true;
      return;
    }
    if (res.iterations >= max_iterations) {
      solved_ = false;  // the next solve starts from IC
      res.outcome = QpOutcome::Failed;
      return;
    }
    // Under a time limit an iteration begins only when it can end in time (its estimate, with the margin).
    const bool timed = std::isfinite(time_limit_s);
    if (timed) {
      const auto now = std::chrono::steady_clock::now();
      if (!iteration_cost_.affords(std::chrono::duration<double>(now - start).count(), work, time_limit_s)) {
        res.outcome = QpOutcome::OverBudget;
        solved_ = true;  // the iterate so far starts the next solve
        return;
      }
      iteration_cost_.begun = now;
    }
    ++res.iterations;
    inv_t_.head(n) = t_.head(n).cwiseInverse();
    // Predictor: the affine direction (target t z = 0), with the factorization of this iteration.
    rc_.head(n) = -t_.head(n).cwiseProduct(z_.head(n));
    direction(rc_, true);
    const double a_aff = stepLength(1.0);
    const double mu_aff =
        ((t_.head(n) + a_aff * dt_.head(n)).array() * (z_.head(n) + a_aff * dz_.head(n)).array()).sum() / m;
    const double ratio = mu_aff / mu, sigma = ratio * ratio * ratio;
    // Corrector: centred, with the affine step's second-order term.
    rc_.head(n).array() -= dt_.head(n).array() * dz_.head(n).array() - sigma * mu;
    direction(rc_, false);
    const double alpha = stepLength(kBoundary);
    r_ += alpha * dr_;
    s_ += alpha * ds_;
    t_.head(n) += alpha * dt_.head(n);
    z_.head(n) += alpha * dz_.head(n);
    for (int i = 0; i < n; ++i) {
      const int k = side_step_[i];
      d_[i] = side_a_(0, i) * s_(0, k) + side_a_(1, i) * s_(1, k) - side_b_[i];
    }
    if (timed)
      iteration_cost_.record(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - iteration_cost_.begun).count() / work);
  }
}

}  // namespace mpic
