// The soft problem's structured interior point (soft_ipm.hpp): Mehrotra's predictor-corrector (S. Mehrotra, "On the
// implementation of a primal-dual interior point method", SIAM J. Optim. 2, 1992) with the Newton systems solved as
// linear-quadratic problems by a Riccati recursion (C. V. Rao, S. J. Wright, J. B. Rawlings, "Application of
// interior-point methods to model predictive control", J. Optim. Theory Appl. 99, 1998).
//
// Each finite side i is d_i >= 0 with slack t_i >= 0 (d_i − t_i = 0 at the solution) and multiplier z_i >= 0: a
// lower side d = c + σ − lo, an upper side d = hi − c + σ (σ = 0 on a hard row), a soft row's d = σ. With Δt and Δz
// eliminated the Newton step minimises the model Σ ½ h_i (∇d_iᵀ Δ)² − γ_i ∇d_iᵀ Δ (h = z/t,
// γ = z + (rc − z (d − t)) / t) plus the objective's; with Δσ eliminated too, a row is one term ½ hc Δc² − gc Δc on
// its value c, and the stage problem is a linear-quadratic one in (Δs, Δr).
#include "soft_ipm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace mpic {
namespace {
constexpr double kPrimalTolerance = 1e-10;  // |d − t| of every side [A's unit rows]
constexpr double kDualTolerance = 1e-9;     // stationarity, relative to its largest term
constexpr double kGapTolerance = 1e-14;     // mean t z, relative to the penalty (the multipliers' scale)
constexpr double kGapFloor = 1e-20;         // the gap past which an iteration gains nothing
constexpr double kBoundary = 0.995;         // fraction of the step to the boundary of t, z >= 0
constexpr int kPolishSteps = 4;             // augmented Lagrangian steps on an active set (each one Riccati pass)
constexpr int kPolishRounds = 4;            // active sets the polish tries
constexpr double kPolishWeight = 1e8;       // their penalty, relative to 1 + the largest residual weight
constexpr double kPolishTolerance = 1e-12;  // an active row's |c − bound| at which the polish has converged
// Multiply-adds of one iteration (two Riccati passes and two row passes), per stage and per row.
constexpr double kStageWork = 2.0 * 900.0, kRowWork = 2.0 * 110.0;
}  // namespace

SoftInteriorPoint::SoftInteriorPoint(int Np, const std::vector<Row>& rows)
    : N_(Np), m_(static_cast<int>(rows.size())) {
  stage_.resize(m_);
  soft_.resize(m_);
  kind_.resize(m_);
  for (int j = 0; j < m_; ++j) {
    stage_[j] = rows[j].kind == Kind::Acceleration ? rows[j].step - 1 : rows[j].step;
    soft_[j] = rows[j].kind == Kind::Position;
    kind_[j] = rows[j].kind;
  }
  order_.resize(m_);
  for (int j = 0; j < m_; ++j) order_[j] = j;
  std::stable_sort(order_.begin(), order_.end(), [&](int x, int y) { return stage_[x] < stage_[y]; });
  stage_begin_.assign(N_ + 2, m_);
  for (int k = N_ + 1, pos = m_; k >= 0; --k) {
    while (pos > 0 && stage_[order_[pos - 1]] >= k) --pos;
    stage_begin_[k] = pos;
  }
  a_.setZero(6, m_);
  e_.setZero(3, m_);
  for (auto* v : {&c0_, &lo_, &hi_, &sigma_, &c_, &dsigma_, &hc_, &gc_, &alpha_, &b0_, &y_, &bound_, &sigma_keep_})
    v->setZero(m_);
  mode_.assign(m_, Mode::Free);
  has_.setZero(3, m_);
  for (auto* v : {&d_, &t_, &z_, &rp_, &rc_, &dt_, &dz_, &h_, &gamma_}) v->setZero(3, m_);
  W_.setZero(3, 3 * N_);
  for (auto* v : {&r0_, &r_, &dr_, &l_}) v->setZero(3, N_);
  s_.setZero(6, N_ + 1);
  ds_.setZero(6, N_ + 1);
  s_keep_.setZero(6, N_ + 1);
  r_keep_.setZero(3, N_);
  gain_.assign(N_, Mat36::Zero());
  hrr_inv_.assign(N_, Eigen::Matrix3d::Zero());
}

void SoftInteriorPoint::setModel(double Ts, double beta, const Eigen::Array3d& kappa, const Eigen::Array3d& delta,
                                 const Eigen::Matrix3Xd& weights, double penalty, double slack_weight) {
  Ts_ = Ts;
  beta_ = beta;
  kappa_ = kappa;
  delta_ = delta;
  W_ = weights;
  rho_ = penalty;
  eps_ = slack_weight;
  // u = r − r0 − κ p − δ v into p⁺ = p + Ts v + β u, v⁺ = v + Ts u, per axis (states p_i, v_i at 2i, 2i + 1).
  A_.setZero();
  B_.setZero();
  for (int i = 0; i < 3; ++i) {
    A_(2 * i, 2 * i) = 1.0 - beta * kappa[i];
    A_(2 * i, 2 * i + 1) = Ts - beta * delta[i];
    A_(2 * i + 1, 2 * i) = -Ts * kappa[i];
    A_(2 * i + 1, 2 * i + 1) = 1.0 - Ts * delta[i];
    B_(2 * i, i) = beta;
    B_(2 * i + 1, i) = Ts;
  }
}

double SoftInteriorPoint::workPerIteration() const { return kStageWork * N_ + kRowWork * m_; }

void SoftInteriorPoint::simulate() {
  s_.col(0).setZero();
  for (int k = 0; k < N_; ++k) s_.col(k + 1).noalias() = A_ * s_.col(k) + B_ * (r_.col(k) - r0_.col(k));
}

void SoftInteriorPoint::rowValues() {
  for (int j = 0; j < m_; ++j) {
    const int k = stage_[j];
    double c = a_.col(j).dot(s_.col(k)) + c0_[j];
    if (k < N_) c += e_.col(j).dot(r_.col(k));
    c_[j] = c;
    const double sg = soft_[j] ? sigma_[j] : 0.0;
    d_(Lower, j) = c + sg - lo_[j];
    d_(Upper, j) = hi_[j] - c + sg;
    d_(Slack, j) = sg;
  }
}

void SoftInteriorPoint::direction(const Eigen::Matrix3Xd& rc, bool factor) {
  rowTerms(rc);
  riccati(factor);
  sideSteps(rc);
}

void SoftInteriorPoint::rowTerms(const Eigen::Matrix3Xd& rc) {
  // Each side's weight h and target γ, then each row's hc, gc on its value (its slack eliminated).
  for (int j = 0; j < m_; ++j) {
    for (int i = 0; i < 3; ++i) {
      if (has_(i, j) == 0.0) {
        h_(i, j) = gamma_(i, j) = 0.0;
        continue;
      }
      const double inv_t = 1.0 / t_(i, j);
      h_(i, j) = z_(i, j) * inv_t;
      gamma_(i, j) = z_(i, j) + (rc(i, j) - z_(i, j) * rp_(i, j)) * inv_t;
    }
    const double hl = h_(Lower, j), hu = h_(Upper, j);
    if (soft_[j]) {
      // ½ ε Δσ² + (ρ + ε σ) Δσ + the three sides' terms, minimised over Δσ for a given Δc.
      alpha_[j] = eps_ + hl + hu + h_(Slack, j);
      b0_[j] = rho_ + eps_ * sigma_[j] - gamma_(Lower, j) - gamma_(Upper, j) - gamma_(Slack, j);
      hc_[j] = hl + hu - (hl - hu) * (hl - hu) / alpha_[j];
      gc_[j] = gamma_(Lower, j) - gamma_(Upper, j) + b0_[j] * (hl - hu) / alpha_[j];
    } else {
      hc_[j] = hl + hu;
      gc_[j] = gamma_(Lower, j) - gamma_(Upper, j);
    }
  }
}

void SoftInteriorPoint::riccati(bool factor) {
  // Backwards: V_k(Δs) = ½ Δsᵀ P Δs + qᵀ Δs; per stage Δr_k = L_k Δs_k + l_k.
  Mat6 P = Mat6::Zero();
  Vec6 q = Vec6::Zero();
  for (int pos = stage_begin_[N_]; pos < stage_begin_[N_ + 1]; ++pos) {
    const int j = order_[pos];
    if (factor) P.noalias() += hc_[j] * a_.col(j) * a_.col(j).transpose();
    q.noalias() -= gc_[j] * a_.col(j);
  }
  for (int k = N_ - 1; k >= 0; --k) {
    Mat6 Qss = Mat6::Zero();
    Mat63 Qsr = Mat63::Zero();
    Eigen::Matrix3d Qrr = W_.middleCols<3>(3 * k);
    Vec6 qs = Vec6::Zero();
    Eigen::Vector3d qr = W_.middleCols<3>(3 * k) * r_.col(k);
    for (int pos = stage_begin_[k]; pos < stage_begin_[k + 1]; ++pos) {
      const int j = order_[pos];
      const auto a = a_.col(j);
      const auto e = e_.col(j);
      if (factor) {
        Qss.noalias() += hc_[j] * a * a.transpose();
        Qsr.noalias() += hc_[j] * a * e.transpose();
        Qrr.noalias() += hc_[j] * e * e.transpose();
      }
      qs.noalias() -= gc_[j] * a;
      qr.noalias() -= gc_[j] * e;
    }
    const Eigen::Vector3d hr = qr + B_.transpose() * q;
    if (factor) {
      const Mat63 PB = P * B_;
      const Eigen::Matrix3d Hrr = Qrr + B_.transpose() * PB;
      const Mat36 Hrs = Qsr.transpose() + PB.transpose() * A_;
      hrr_inv_[k] = Hrr.llt().solve(Eigen::Matrix3d::Identity());
      gain_[k].noalias() = -hrr_inv_[k] * Hrs;
      if (k > 0) {
        const Mat6 next = Qss + A_.transpose() * P * A_ + Hrs.transpose() * gain_[k];
        P = 0.5 * (next + next.transpose());
      }
    }
    l_.col(k).noalias() = -hrr_inv_[k] * hr;
    if (k > 0) q = qs + A_.transpose() * q + gain_[k].transpose() * hr;
  }
  // Forwards: the states and inputs.
  ds_.col(0).setZero();
  for (int k = 0; k < N_; ++k) {
    dr_.col(k).noalias() = gain_[k] * ds_.col(k) + l_.col(k);
    ds_.col(k + 1).noalias() = A_ * ds_.col(k) + B_ * dr_.col(k);
  }
}

void SoftInteriorPoint::sideSteps(const Eigen::Matrix3Xd& rc) {
  // Each row's Δc and Δσ, each side's Δt and Δz.
  for (int j = 0; j < m_; ++j) {
    const int k = stage_[j];
    double dc = a_.col(j).dot(ds_.col(k));
    if (k < N_) dc += e_.col(j).dot(dr_.col(k));
    const double dsg = soft_[j] ? -(b0_[j] + (h_(Lower, j) - h_(Upper, j)) * dc) / alpha_[j] : 0.0;
    dsigma_[j] = dsg;
    const double dd[3] = {dc + dsg, -dc + dsg, dsg};
    for (int i = 0; i < 3; ++i) {
      if (has_(i, j) == 0.0) {
        dt_(i, j) = dz_(i, j) = 0.0;
        continue;
      }
      dt_(i, j) = dd[i] + rp_(i, j);
      dz_(i, j) = (rc(i, j) - z_(i, j) * dt_(i, j)) / t_(i, j);
    }
  }
}

double SoftInteriorPoint::stepLength(double tau) const {
  double most = 0.0;  // the most negative Δt/t and Δz/z
  for (int j = 0; j < m_; ++j)
    for (int i = 0; i < 3; ++i) {
      if (has_(i, j) == 0.0) continue;
      most = std::min({most, dt_(i, j) / t_(i, j), dz_(i, j) / z_(i, j)});
    }
  return most < 0.0 ? std::min(1.0, -tau / most) : 1.0;
}

double SoftInteriorPoint::stationarity() const {
  // W_k r_k − Σ y e − Bᵀ λ_{k+1}, λ_k = Σ_{rows at k} y a + Āᵀ λ_{k+1}, y = z_lower − z_upper on a row's value; and
  // ρ + ε σ − (z_lower + z_upper + z_slack) on a slack. Relative to the largest term.
  Vec6 lambda = Vec6::Zero();
  double worst = 0.0, size = 1.0;
  for (int k = N_; k >= 0; --k) {
    Eigen::Vector3d rows = k < N_ ? Eigen::Vector3d(B_.transpose() * lambda) : Eigen::Vector3d::Zero();
    Vec6 next = k < N_ ? Vec6(A_.transpose() * lambda) : Vec6::Zero();
    for (int pos = stage_begin_[k]; pos < stage_begin_[k + 1]; ++pos) {
      const int j = order_[pos];
      const double y = z_(Lower, j) - z_(Upper, j);
      next.noalias() += y * a_.col(j);
      if (k < N_) rows.noalias() += y * e_.col(j);
    }
    lambda = next;
    if (k == N_) continue;
    const Eigen::Vector3d cost = W_.middleCols<3>(3 * k) * r_.col(k);
    worst = std::max(worst, (cost - rows).cwiseAbs().maxCoeff());
    size = std::max({size, cost.cwiseAbs().maxCoeff(), rows.cwiseAbs().maxCoeff()});
  }
  for (int j = 0; j < m_; ++j) {
    if (!soft_[j]) continue;
    const double grad = rho_ + eps_ * sigma_[j];
    worst = std::max(worst, std::abs(grad - z_(Lower, j) - z_(Upper, j) - z_(Slack, j)) * size / rho_);
  }
  return worst / size;
}

QpResult SoftInteriorPoint::solve(const Eigen::VectorXd& r0, const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir,
                                  const Eigen::VectorXd& cv, const Eigen::VectorXd& scale, const Eigen::VectorXd& lo,
                                  const Eigen::VectorXd& hi, Eigen::VectorXd& du, Eigen::VectorXd& slack,
                                  double work_limit, int max_iterations) {
  QpResult res;
  res.outcome = QpOutcome::Failed;
  for (int k = 0; k < N_; ++k) r0_.col(k) = r0.segment<3>(3 * k);
  setRows(dir, cv, scale, lo, hi);
  // From IC (r = 0, the unconstrained optimum): each slack the least that meets its row, each side's slack t its
  // value floored at 1, the multipliers at 1 on a hard side and at the share of ρ that meets a slack's stationarity.
  r_.setZero();
  simulate();
  sigma_.setZero();
  rowValues();
  for (int j = 0; j < m_; ++j)
    if (soft_[j]) sigma_[j] = std::max({0.0, -d_(Lower, j), -d_(Upper, j)}) + 1.0;
  rowValues();
  for (int j = 0; j < m_; ++j) {
    const double sides = has_(Lower, j) + has_(Upper, j);
    for (int i = 0; i < 3; ++i) {
      t_(i, j) = has_(i, j) != 0.0 ? std::max(d_(i, j), 1.0) : 1.0;
      z_(i, j) = has_(i, j) == 0.0 ? 0.0 : !soft_[j] ? 1.0 : i == Slack ? 0.5 * rho_ : 0.5 * rho_ / sides;
    }
  }
  const double per_iteration = workPerIteration();
  for (;;) {
    rp_ = (d_ - t_).cwiseProduct(has_);
    const double mu = sides_ > 0 ? t_.cwiseProduct(z_).cwiseProduct(has_).sum() / sides_ : 0.0;
    const double primal = rp_.cwiseAbs().maxCoeff();
    if (!std::isfinite(primal) || !std::isfinite(mu)) return res;  // Failed
    if (std::getenv("MPIC_IPM_DEBUG"))
      std::fprintf(stderr, "it %d primal %.3e mu %.3e stat %.3e\n", res.iterations, primal, mu / rho_, stationarity());
    // Converged on the rows and the gap: the active set solved exactly where it is the solution's (polish), else
    // the iterate where it is stationary to the tolerance. Past kGapFloor nothing is left to gain (the barrier's
    // weights swamp the rounding): the caller's exact method then decides.
    if (primal <= kPrimalTolerance && mu <= kGapTolerance * rho_) {
      polished_ = polish();
      if (polished_ || stationarity() <= kDualTolerance) break;
      if (mu <= kGapFloor * rho_) return res;  // Failed
    }
    if (res.iterations >= max_iterations || res.work + per_iteration > work_limit) {
      res.outcome = QpOutcome::MaxIterations;
      return res;
    }
    ++res.iterations;
    res.work += per_iteration;
    // Predictor: the affine direction (target t z = 0), with this iteration's factors.
    rc_ = -t_.cwiseProduct(z_).cwiseProduct(has_);
    direction(rc_, true);
    const double a_aff = stepLength(1.0);
    const double mu_aff =
        ((t_ + a_aff * dt_).array() * (z_ + a_aff * dz_).array() * has_.array()).sum() / sides_;
    const double ratio = mu_aff / mu, centring = ratio * ratio * ratio;
    // Corrector: centred, with the affine step's second-order term.
    rc_ = (rc_.array() - dt_.array() * dz_.array() + centring * mu).matrix().cwiseProduct(has_);
    direction(rc_, false);
    const double step = stepLength(kBoundary);
    r_ += step * dr_;
    s_ += step * ds_;
    sigma_ += step * dsigma_;
    t_ += step * dt_;
    z_ += step * dz_;
    rowValues();
  }
  // The input increments of the solution, and the slacks.
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (int k = 0; k < N_; ++k) {
    const Eigen::Array3d p(s_(0, k), s_(2, k), s_(4, k)), v(s_(1, k), s_(3, k), s_(5, k));
    const Eigen::Vector3d u = r_.col(k) - r0_.col(k) - (kappa_ * p + delta_ * v).matrix();
    du.segment<3>(3 * k) = u - up;
    up = u;
  }
  for (int j = 0; j < m_; ++j) slack[j] = soft_[j] ? std::max(sigma_[j], 0.0) : 0.0;
  res.work += polished_work_;
  res.outcome = QpOutcome::Solved;
  return res;
}

void SoftInteriorPoint::setRows(const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir, const Eigen::VectorXd& cv,
                                const Eigen::VectorXd& scale, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  // The rows' coefficients on their stage's (s, r): a position row scale n·(p + cv v), a velocity row scale n·v, an
  // acceleration row scale n·u = scale n·(r − r0 − κ p − δ v) of the step before (its r0 part a constant).
  sides_ = 0.0;
  for (int j = 0; j < m_; ++j) {
    const Eigen::Vector3d n = scale[j] * dir.row(j).transpose();
    a_.col(j).setZero();
    e_.col(j).setZero();
    c0_[j] = 0.0;
    for (int i = 0; i < 3; ++i) switch (kind_[j]) {
        case Kind::Position:
          a_(2 * i, j) = n[i];
          a_(2 * i + 1, j) = n[i] * cv[j];
          break;
        case Kind::Velocity: a_(2 * i + 1, j) = n[i]; break;
        case Kind::Acceleration:
          a_(2 * i, j) = -n[i] * kappa_[i];
          a_(2 * i + 1, j) = -n[i] * delta_[i];
          e_(i, j) = n[i];
          c0_[j] -= n[i] * r0_(i, stage_[j]);
          break;
      }
    lo_[j] = lo[j];
    hi_[j] = hi[j];
    has_(Lower, j) = std::abs(lo[j]) < kQpInfinity ? 1.0 : 0.0;
    has_(Upper, j) = std::abs(hi[j]) < kQpInfinity ? 1.0 : 0.0;
    has_(Slack, j) = soft_[j] ? 1.0 : 0.0;
    if (has_(Lower, j) == 0.0) lo_[j] = 0.0;  // no side: a finite stand-in, never read but kept out of NaNs
    if (has_(Upper, j) == 0.0) hi_[j] = 0.0;
    sides_ += has_.col(j).sum();
  }
}

bool SoftInteriorPoint::polish() {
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
    const double unit = soft_[j] ? rho_ : 1.0;
    const bool lower = has_(Lower, j) != 0.0 && z_(Lower, j) > unit * t_(Lower, j);
    const bool upper = has_(Upper, j) != 0.0 && z_(Upper, j) > unit * t_(Upper, j);
    const bool at_zero = !soft_[j] || z_(Slack, j) > unit * t_(Slack, j);
    y_[j] = z_(Lower, j) - z_(Upper, j);
    const bool at_lower = lower && (!upper || z_(Lower, j) >= z_(Upper, j));
    if (lower && upper && !at_zero && lo_[j] > hi_[j])
      setMode(j, Mode::Crossed);
    else if (lower || upper)
      setMode(j, at_zero ? (at_lower ? Mode::AtLower : Mode::AtUpper) : (at_lower ? Mode::OverLower : Mode::OverUpper));
    else
      setMode(j, at_zero ? Mode::Free : sigma_[j] + c_[j] - lo_[j] < hi_[j] - c_[j] + sigma_[j] ? Mode::OverLower
                                                                                               : Mode::OverUpper);
  }
  for (int round = 0; round < kPolishRounds; ++round) {
    if (!activeSetSolve()) return restore();
    if (reviseActiveSet()) return true;
  }
  return restore();
}

void SoftInteriorPoint::setMode(int j, Mode mode) {
  mode_[j] = mode;
  if (mode == Mode::Free || mode == Mode::OverLower || mode == Mode::OverUpper) y_[j] = 0.0;
  bound_[j] = mode == Mode::AtLower ? lo_[j] : mode == Mode::AtUpper ? hi_[j] : 0.5 * (lo_[j] + hi_[j]);
}

bool SoftInteriorPoint::activeSetSolve() {
  // min the objective s.t. c_j = bound_j on the held rows, by steps of the augmented Lagrangian
  // − y (c − b) + ½ w (c − b)² from the current iterate, each one Riccati pass (the factors of the first: the terms'
  // weights are the same every step), y ← y − w (c − b) after each.
  const double weight = kPolishWeight * (1.0 + W_.cwiseAbs().maxCoeff());
  r_ = r_keep_;
  s_ = s_keep_;
  valuesOnly();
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
    riccati(step == 0);
    polished_work_ += (step == 0 ? 1.0 : 0.5) * (kStageWork * N_ + kRowWork * m_) / 2.0;
    r_ += dr_;
    s_ += ds_;
    valuesOnly();
    bool converged = true;
    for (int j = 0; j < m_; ++j) {
      if (mode_[j] != Mode::AtLower && mode_[j] != Mode::AtUpper && mode_[j] != Mode::Crossed) continue;
      const double miss = c_[j] - bound_[j];
      y_[j] -= weight * miss;
      converged = converged && std::abs(miss) <= kPolishTolerance * (1.0 + std::abs(bound_[j]));
    }
    if (converged) return r_.allFinite();
  }
  return false;
}

bool SoftInteriorPoint::reviseActiveSet() {
  // Whether the active-set solution is a solution of the soft problem: every side met, every multiplier of the sign
  // (and, on a soft row, within the penalty) its side needs. Where not, the rows that break it change their role:
  // a held row of the wrong sign is let go (a soft row past its penalty goes over its bound), a free row beyond a
  // bound is held there, a row over its bound by less than nothing is held at it. The slacks on success.
  double y_size = 1.0;
  for (int j = 0; j < m_; ++j) y_size = std::max(y_size, std::abs(y_[j]));
  const double ytol = 1e-9 * y_size, ctol = kPrimalTolerance;
  bool solution = true;
  for (int j = 0; j < m_; ++j) {
    const double c = c_[j];
    const bool low = has_(Lower, j) != 0.0, up = has_(Upper, j) != 0.0;
    switch (mode_[j]) {
      case Mode::Free:
        sigma_[j] = 0.0;
        if (low && c < lo_[j] - ctol) setMode(j, Mode::AtLower);
        else if (up && c > hi_[j] + ctol) setMode(j, Mode::AtUpper);
        else continue;
        break;
      case Mode::AtLower:
      case Mode::AtUpper: {
        sigma_[j] = 0.0;
        const double push = mode_[j] == Mode::AtLower ? y_[j] : -y_[j];  // the multiplier of the held side
        if (push < -ytol) setMode(j, Mode::Free);
        else if (soft_[j] && push > rho_ + ytol) setMode(j, mode_[j] == Mode::AtLower ? Mode::OverLower : Mode::OverUpper);
        else continue;
        break;
      }
      case Mode::Crossed: {
        sigma_[j] = 0.5 * (lo_[j] - hi_[j]);
        if (std::abs(y_[j]) <= rho_ + eps_ * sigma_[j] + ytol) continue;
        setMode(j, y_[j] > 0.0 ? Mode::OverLower : Mode::OverUpper);
        break;
      }
      case Mode::OverLower:
      case Mode::OverUpper: {
        const double sg = mode_[j] == Mode::OverLower ? lo_[j] - c : c - hi_[j];
        sigma_[j] = std::max(sg, 0.0);
        if (sg < -ctol) setMode(j, mode_[j] == Mode::OverLower ? Mode::AtLower : Mode::AtUpper);
        else if (mode_[j] == Mode::OverLower ? up && c - sg > hi_[j] + ctol : low && c + sg < lo_[j] - ctol)
          setMode(j, Mode::Crossed);
        else continue;
        break;
      }
    }
    solution = false;
  }
  return solution;
}

void SoftInteriorPoint::valuesOnly() {
  for (int j = 0; j < m_; ++j) {
    const int k = stage_[j];
    double c = a_.col(j).dot(s_.col(k)) + c0_[j];
    if (k < N_) c += e_.col(j).dot(r_.col(k));
    c_[j] = c;
  }
}

bool SoftInteriorPoint::restore() {
  r_ = r_keep_;
  s_ = s_keep_;
  sigma_ = sigma_keep_;
  return false;
}

}  // namespace mpic
