// The soft problem's structured interior point (soft_ipm.hpp): Mehrotra's predictor-corrector (S. Mehrotra, "On the
// implementation of a primal-dual interior point method", SIAM J. Optim. 2, 1992) with the Newton systems solved as
// linear-quadratic problems by a Riccati recursion (C. V. Rao, S. J. Wright, J. B. Rawlings, "Application of
// interior-point methods to model predictive control", J. Optim. Theory Appl. 99, 1998).
//
// Each finite side i is d_i >= 0 with slack t_i >= 0 (d_i − t_i = 0 at the solution) and multiplier z_i >= 0: a
// lower side d = c + σ − lo, an upper side d = hi − c + σ (σ = 0 on a hard row), a soft row's d = σ. With Δt and Δz
// eliminated the Newton step minimises the model Σ ½ h_i (∇d_iᵀ Δ)² − γ_i ∇d_iᵀ Δ (h = z/t,
// γ = z + (rc − z (d − t)) / t) plus the objective's; with Δσ eliminated too, a row is one term ½ hc Δc² − gc Δc on
// its value c, and the stage problem is a linear-quadratic one in (Δs, Δr). A side a row lacks keeps t = z = 1 and
// every term of it is masked by has_.
#include "soft_ipm.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

namespace mpic {
namespace {
constexpr double kDualTolerance = 1e-9;  // stationarity, relative to its largest term
constexpr double kGapTolerance = 1e-14;  // mean t z, relative to the penalty (the multipliers' scale)
constexpr double kGapFloor = 1e-20;      // the gap past which an iteration gains nothing
// The polish is tried from a gap of kPolishGap (relative to the penalty), and again each time the gap has fallen by
// kPolishAgain, and once after each stalled step: the active set is mostly decided long before the gap's tolerance,
// and the last iterations' weights (z/t up to 1e19) are those that make the Newton directions inaccurate and may
// stall the solve. Measured on 232 random inconsistent instances (tests/cpp/test_soft_ipm.cpp's, seed 7): the
// update's iterations (the hard attempt's included) 5843 in all before, 5105 with it; 18 at the median, now 15.
constexpr double kPolishGap = 1e-8, kPolishAgain = 1e-2;
constexpr double kBoundary = 0.995;     // fraction of the step to the boundary of t, z >= 0
constexpr double kScreenMargin = 1e-6;  // a screened row's least distance from its box, relative (screen())
// A solve that has not converged in kIterationLimit iterations, or that has taken kStallSteps steps below
// kStallStep once its rows had nearly converged (kStallPrimal), has lost its way (measured: 20–30 iterations
// on random instances, where a stalled one goes on with steps of 1e-3 to 1e-1 for hundreds; the first iterations'
// steps from a start far outside may be that short too): it stops, and the dual active set decides with the work
// left.
constexpr int kIterationLimit = 60;
constexpr int kStallSteps = 4;
constexpr double kStallStep = 0.1;
constexpr double kStallPrimal = 1e-7;
// Multiply-adds of one iteration (two Riccati passes, the row terms, values and steps twice), per stage and per row.
constexpr double kStageWork = 1400.0, kRowWork = 160.0;
}  // namespace

SoftInteriorPoint::SoftInteriorPoint(int Np, const std::vector<Row>& rows) : N_(Np), m_(static_cast<int>(rows.size())) {
  // Internally the rows are by stage, then kind (row j is the caller's order_[j]): a stage's rows of a kind are a
  // block of n_.
  const auto stageOf = [](const Row& r) { return r.kind == Kind::Acceleration ? r.step - 1 : r.step; };
  order_.resize(m_);
  std::iota(order_.begin(), order_.end(), 0);
  std::stable_sort(order_.begin(), order_.end(), [&](int x, int y) {
    const int sx = stageOf(rows[x]), sy = stageOf(rows[y]);
    return sx != sy ? sx < sy : rows[x].kind < rows[y].kind;
  });
  kind_.resize(m_);
  stage_.resize(m_);
  soft_.setZero(m_);
  for (int j = 0; j < m_; ++j) {
    kind_[j] = rows[order_[j]].kind;
    stage_[j] = stageOf(rows[order_[j]]);
    soft_[j] = kind_[j] == Kind::Position ? 1.0 : 0.0;
  }
  stages_.resize(N_ + 1);
  for (int k = 0, j = 0; k <= N_; ++k) {
    Stage& st = stages_[k];
    st.pos = j;
    while (j < m_ && stage_[j] == k && kind_[j] == Kind::Position) ++j;
    st.vel = j;
    while (j < m_ && stage_[j] == k && kind_[j] == Kind::Velocity) ++j;
    st.acc = j;
    while (j < m_ && stage_[j] == k) ++j;
    st.end = j;
    st.hard = st.vel;
  }
  order0_ = order_;
  kept_ = m_;
  n_.setZero(3, m_);
  for (auto* v : {&cv_, &c0_, &lo_, &hi_, &sigma_, &c_, &dc_, &dsigma_, &hc_, &gc_, &hdiff_, &inv_alpha_, &b0_, &y_,
                  &bound_, &sigma_keep_})
    v->setZero(m_);
  has_.setZero(3, m_);
  for (auto* v : {&d_, &t_, &inv_t_, &z_, &rp_, &dt_, &dz_}) v->setZero(3, m_);
  rc_.setZero(3, m_);
  W_.setZero(3, 3 * N_);
  for (auto* v : {&r0_, &r_, &dr_, &l_, &r_keep_}) v->setZero(3, N_);
  for (auto* v : {&s_, &ds_, &s_keep_}) v->setZero(6, N_ + 1);
  gain_.assign(N_, Mat36::Zero());
  hrr_inv_.assign(N_, Eigen::Matrix3d::Zero());
  mode_.assign(m_, Mode::Free);
  // The first estimate of an iteration's cost (the time limit's): two directions on these sizes (the values do not
  // matter), per unit of its work.
  inv_t_.setOnes();
  t_.setOnes();
  z_.setOnes();
  const auto t0 = std::chrono::steady_clock::now();
  direction(rc_, true);
  direction(rc_, false);
  iteration_cost_.fill(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
                       std::max(1.0, workPerIteration()));
}

void SoftInteriorPoint::setModel(double Ts, double beta, const Eigen::Array3d& kappa, const Eigen::Array3d& delta,
                                 const Eigen::Matrix3Xd& weights, double penalty, double slack_weight) {
  kappa_ = kappa;
  delta_ = delta;
  W_ = weights;
  rho_ = penalty;
  eps_ = slack_weight;
  // u = r − r0 − κ p − δ v into p⁺ = p + Ts v + β u, v⁺ = v + Ts u.
  a_pp_ = 1.0 - beta * kappa;
  a_pv_ = Ts - beta * delta;
  a_vp_ = -Ts * kappa;
  a_vv_ = 1.0 - Ts * delta;
  beta_ = beta;
  ts_ = Ts;
  kk_ = kappa.matrix() * kappa.matrix().transpose();
  kd_ = kappa.matrix() * delta.matrix().transpose();
  dd_ = delta.matrix() * delta.matrix().transpose();
}

double SoftInteriorPoint::workPerIteration() const {
  return kStageWork * N_ + kRowWork * kept_;
}

void SoftInteriorPoint::screen(const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir, const Eigen::VectorXd& scale,
                               const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  // A stage's box: the intersection of its velocity rows along one axis (n = a e_i: lo <= a v_i <= hi). Its other
  // velocity rows (the speed limit's facets, half-spaces on v) that the box implies with a margin cannot be active
  // where the box rows hold, so the soft problem's solution is the same without them, and the iterations skip them
  // (a 0.25 m/s speed limit beside a box of mm/s: 14 of a stage's 34 rows). The margin covers the box rows' own
  // tolerance many times over.
  kept_ = m_;
  const auto normal = [&](int row) { return Eigen::Vector3d(scale[row] * dir.row(row).transpose()); };
  const auto finite = [](double b) { return std::abs(b) < kQpInfinity; };
  for (Stage& st : stages_) {
    Eigen::Vector3d box_lo = Eigen::Vector3d::Constant(-kQpInfinity), box_hi = Eigen::Vector3d::Constant(kQpInfinity);
    for (int j = st.vel; j < st.acc; ++j) {
      const int row = order0_[j];
      const Eigen::Vector3d n = normal(row);
      int axis = -1, nonzero = 0;
      for (int i = 0; i < 3; ++i)
        if (n[i] != 0.0) axis = i, ++nonzero;
      if (nonzero != 1) continue;
      const double a = n[axis];  // v_i in [lo/a, hi/a] (a > 0) or [hi/a, lo/a]; crossed bounds: empty
      const double l = finite(lo[row]) ? lo[row] / a : -std::copysign(kQpInfinity, a);
      const double h = finite(hi[row]) ? hi[row] / a : std::copysign(kQpInfinity, a);
      box_lo[axis] = std::max(box_lo[axis], a > 0.0 ? l : h);
      box_hi[axis] = std::min(box_hi[axis], a > 0.0 ? h : l);
    }
    const bool boxed =
        (box_hi - box_lo).minCoeff() >= 0.0 && box_hi.maxCoeff() < kQpInfinity && box_lo.minCoeff() > -kQpInfinity;
    const auto implied = [&](int row) {  // n·v over the box: each component at the end its sign picks
      const Eigen::Vector3d n = normal(row);
      double most = 0.0, least = 0.0;
      for (int i = 0; i < 3; ++i) {
        most += n[i] * (n[i] > 0.0 ? box_hi[i] : box_lo[i]);
        least += n[i] * (n[i] > 0.0 ? box_lo[i] : box_hi[i]);
      }
      const double margin = kScreenMargin * (1.0 + std::max(std::abs(most), std::abs(least)));
      return (!finite(lo[row]) || least >= lo[row] + margin) && (!finite(hi[row]) || most <= hi[row] - margin);
    };
    int out = st.vel;  // the implied rows first, then the others, each in the constructor's order
    for (const bool first : {true, false}) {
      for (int j = st.vel; j < st.acc; ++j)
        if ((boxed && implied(order0_[j])) == first) order_[out++] = order0_[j];
      if (first) st.hard = out;
    }
    kept_ -= st.hard - st.vel;
  }
}

void SoftInteriorPoint::setRows(const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir, const Eigen::VectorXd& cv,
                                const Eigen::VectorXd& scale, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  screen(dir, scale, lo, hi);
  for (int j = 0; j < m_; ++j) {
    const int row = order_[j];
    n_.col(j) = scale[row] * dir.row(row).transpose();
    cv_[j] = kind_[j] == Kind::Position ? cv[row] : 0.0;
    c0_[j] = kind_[j] == Kind::Acceleration ? -n_.col(j).dot(r0_.col(stage_[j])) : 0.0;  // u = r − r0 − κ p − δ v
    const bool low = std::abs(lo[row]) < kQpInfinity, up = std::abs(hi[row]) < kQpInfinity;
    has_(Lower, j) = low ? 1.0 : 0.0;
    has_(Upper, j) = up ? 1.0 : 0.0;
    has_(Slack, j) = soft_[j];
    lo_[j] = low ? lo[row] : 0.0;  // a missing side: a finite stand-in, masked
    hi_[j] = up ? hi[row] : 0.0;
  }
  for (const Stage& st : stages_)  // a screened row: no side, no step, no value
    for (int j = st.vel; j < st.hard; ++j) {
      has_.col(j).setZero();
      dt_.col(j).setZero();
      dz_.col(j).setZero();
      rp_.col(j).setZero();
      rc_.col(j).setZero();
      inv_t_.col(j).setOnes();
      c_[j] = dc_[j] = 0.0;
    }
  sides_ = has_.sum();
}

void SoftInteriorPoint::simulate() {
  s_.col(0).setZero();
  for (int k = 0; k < N_; ++k) s_.col(k + 1) = next(s_.col(k), r_.col(k) - r0_.col(k));
}

void SoftInteriorPoint::values(const Eigen::Matrix<double, 6, Eigen::Dynamic>& s, const Eigen::Matrix3Xd& r,
                               bool constant, Eigen::VectorXd& out) const {
  // Plain loops: a stage has a few dozen rows of three coefficients, where a product's dispatch costs more.
  for (int k = 0; k <= N_; ++k) {
    const Stage& st = stages_[k];
    const double* x = s.col(k).data();
    for (int j = st.pos; j < st.vel; ++j) {
      const double* n = n_.col(j).data();
      out[j] = n[0] * (x[0] + cv_[j] * x[3]) + n[1] * (x[1] + cv_[j] * x[4]) + n[2] * (x[2] + cv_[j] * x[5]);
    }
    for (int j = st.hard; j < st.acc; ++j) {
      const double* n = n_.col(j).data();
      out[j] = n[0] * x[3] + n[1] * x[4] + n[2] * x[5];
    }
    if (st.end == st.acc) continue;
    double u[3];
    for (int i = 0; i < 3; ++i) u[i] = r(i, k) - kappa_[i] * x[i] - delta_[i] * x[3 + i];
    for (int j = st.acc; j < st.end; ++j) {
      const double* n = n_.col(j).data();
      out[j] = n[0] * u[0] + n[1] * u[1] + n[2] * u[2] + (constant ? c0_[j] : 0.0);
    }
  }
}

void SoftInteriorPoint::sideValues() {
  values(s_, r_, true, c_);
  for (int j = 0; j < m_; ++j) {
    const double sg = soft_[j] * sigma_[j];
    d_(Lower, j) = (c_[j] + sg - lo_[j]) * has_(Lower, j);
    d_(Upper, j) = (hi_[j] - c_[j] + sg) * has_(Upper, j);
    d_(Slack, j) = sg;
  }
}

double SoftInteriorPoint::direction(const Eigen::Matrix3Xd& rc, bool factor) {
  if (factor) rowWeights();
  rowTargets(rc);
  riccati(factor);
  return sideSteps(rc);
}

void SoftInteriorPoint::rowWeights() {
  // Each side's weight h = z / t, then each row's hc on its value: on a soft row the three sides' terms and
  // ½ ε Δσ² minimised over Δσ for a given Δc (h_lower − h_upper and 1/α kept for the targets and the steps).
  for (const Stage& st : stages_) {
    for (int j = st.pos; j < st.vel; ++j) {
      const double hl = z_(Lower, j) * inv_t_(Lower, j) * has_(Lower, j);
      const double hu = z_(Upper, j) * inv_t_(Upper, j) * has_(Upper, j);
      const double hs = z_(Slack, j) * inv_t_(Slack, j);
      const double inv_alpha = 1.0 / (eps_ + hl + hu + hs), diff = hl - hu;
      hdiff_[j] = diff;
      inv_alpha_[j] = inv_alpha;
      hc_[j] = hl + hu - diff * diff * inv_alpha;
    }
    for (int j = st.hard; j < st.end; ++j) {
      const double hl = z_(Lower, j) * inv_t_(Lower, j) * has_(Lower, j);
      const double hu = z_(Upper, j) * inv_t_(Upper, j) * has_(Upper, j);
      hc_[j] = hl + hu;
    }
  }
}

void SoftInteriorPoint::rowTargets(const Eigen::Matrix3Xd& rc) {
  // Each side's target γ = z + (rc − z (d − t)) / t, then each row's gc on its value: on a soft row with
  // (ρ + ε σ − Σ γ) Δσ minimised over Δσ as in rowWeights.
  const auto gamma = [&](int i, int j) {
    return (z_(i, j) + (rc(i, j) - z_(i, j) * rp_(i, j)) * inv_t_(i, j)) * has_(i, j);
  };
  for (const Stage& st : stages_) {
    for (int j = st.pos; j < st.vel; ++j) {
      const double gl = gamma(Lower, j), gu = gamma(Upper, j), gs = gamma(Slack, j);
      const double b0 = rho_ + eps_ * sigma_[j] - gl - gu - gs;
      b0_[j] = b0;
      gc_[j] = gl - gu + b0 * hdiff_[j] * inv_alpha_[j];
    }
    for (int j = st.hard; j < st.end; ++j) gc_[j] = gamma(Lower, j) - gamma(Upper, j);
  }
}

void SoftInteriorPoint::blockSums(int begin, int end, bool factor, Eigen::Matrix3d& N, Eigen::Vector3d& g) const {
  // Σ hc n nᵀ (its upper triangle, mirrored) and Σ gc n over rows begin…end−1, in registers.
  double s00 = 0.0, s01 = 0.0, s02 = 0.0, s11 = 0.0, s12 = 0.0, s22 = 0.0, g0 = 0.0, g1 = 0.0, g2 = 0.0;
  for (int j = begin; j < end; ++j) {
    const double* n = n_.col(j).data();
    const double gw = gc_[j];
    g0 += gw * n[0];
    g1 += gw * n[1];
    g2 += gw * n[2];
    if (!factor) continue;
    const double w0 = hc_[j] * n[0], w1 = hc_[j] * n[1], w2 = hc_[j] * n[2];
    s00 += w0 * n[0];
    s01 += w0 * n[1];
    s02 += w0 * n[2];
    s11 += w1 * n[1];
    s12 += w1 * n[2];
    s22 += w2 * n[2];
  }
  g << g0, g1, g2;
  if (factor) N << s00, s01, s02, s01, s11, s12, s02, s12, s22;
}

void SoftInteriorPoint::riccati(bool factor) {
  // Backwards: V_k(Δs) = ½ Δsᵀ P Δs + qᵀ Δs; per stage Δr_k = L_k Δs_k + l_k. A stage's rows enter through the sums
  // Σ hc n nᵀ of its blocks (with cv and cv² on the position rows): with K = diag κ, D = diag δ,
  //   Q_pp = N0 + K Na K, Q_pv = N1 + K Na D, Q_vv = N2 + Nv + D Na D, Q_r(p, v) = −Na (K, D), Q_rr = W + Na.
  Mat6 P = Mat6::Zero();
  Vec6 q = Vec6::Zero();
  for (int k = N_; k >= 0; --k) {
    const Stage& st = stages_[k];
    // The blocks' sums: N0 = Σ hc n nᵀ over the position rows (N1, N2 with cv and cv²: only the rows with a cv, the
    // terminal braking rows), Nv, Na over the velocity and acceleration rows; g0, g1, gv, ga the same of gc n.
    Eigen::Matrix3d N0, N1 = Eigen::Matrix3d::Zero(), N2 = Eigen::Matrix3d::Zero(), Nv, Na;
    Eigen::Vector3d g0, g1 = Eigen::Vector3d::Zero(), gv, ga;
    blockSums(st.pos, st.vel, factor, N0, g0);
    blockSums(st.hard, st.acc, factor, Nv, gv);
    blockSums(st.acc, st.end, factor, Na, ga);
    for (int j = st.pos; j < st.vel; ++j) {
      const double c = cv_[j];
      if (c == 0.0) continue;
      const auto n = n_.col(j);
      g1.noalias() += c * gc_[j] * n;
      if (!factor) continue;
      N1.noalias() += c * hc_[j] * n * n.transpose();
      N2.noalias() += c * c * hc_[j] * n * n.transpose();
    }
    Vec6 qs;
    qs << -g0 + (kappa_ * ga.array()).matrix(), -g1 - gv + (delta_ * ga.array()).matrix();
    Mat6 Qss;
    if (factor) {  // K Na K is Na's entries times κ_i κ_j, and so on (K, D diagonal)
      Qss.topLeftCorner<3, 3>() = N0.array() + Na.array() * kk_.array();
      Qss.topRightCorner<3, 3>() = N1.array() + Na.array() * kd_.array();
      Qss.bottomLeftCorner<3, 3>() = Qss.topRightCorner<3, 3>().transpose();
      Qss.bottomRightCorner<3, 3>() = N2.array() + Nv.array() + Na.array() * dd_.array();
    }
    if (k == N_) {  // the terminal state: no input
      if (factor) P = Qss;
      q = qs;
      continue;
    }
    const auto W = W_.middleCols<3>(3 * k);
    const Eigen::Vector3d hr = W * r_.col(k) - ga + inputAdjoint(q);
    if (factor) {
      // P B, Bᵀ P B and (P B)ᵀ A, Aᵀ P A by the blocks' diagonals.
      Mat63 PB = beta_ * P.leftCols<3>() + ts_ * P.rightCols<3>();
      const Eigen::Matrix3d Hrr = W + Na + beta_ * PB.topRows<3>() + ts_ * PB.bottomRows<3>();
      Mat36 Hrs;
      Hrs << -Na * kappa_.matrix().asDiagonal(), -Na * delta_.matrix().asDiagonal();
      Hrs += timesA(Mat36(PB.transpose()));
      hrr_inv_[k] = Hrr.llt().solve(Eigen::Matrix3d::Identity());
      gain_[k].noalias() = -hrr_inv_[k] * Hrs;
      if (k > 0) {
        Mat6 next = Qss;
        next.noalias() += Hrs.transpose() * gain_[k];
        next += adjointTimes(timesA(P));
        P = 0.5 * (next + next.transpose());
      }
    }
    l_.col(k).noalias() = -hrr_inv_[k] * hr;
    if (k > 0) {
      Vec6 qn = qs + adjoint(q);
      qn.noalias() += gain_[k].transpose() * hr;
      q = qn;
    }
  }
  // Forwards: the states and inputs.
  ds_.col(0).setZero();
  for (int k = 0; k < N_; ++k) {
    dr_.col(k).noalias() = gain_[k] * ds_.col(k) + l_.col(k);
    ds_.col(k + 1) = next(ds_.col(k), dr_.col(k));
  }
}

double SoftInteriorPoint::sideSteps(const Eigen::Matrix3Xd& rc) {
  // Each row's Δc and Δσ, each side's Δt and Δz; and the most negative Δt/t and Δz/z (t, z > 0; a missing side's
  // Δ is 0), a division only for a new minimum.
  values(ds_, dr_, false, dc_);
  double most = 0.0;
  const auto sides = [&](int j, double dc, double dsg) {
    const double dd[3] = {dc + dsg, dsg - dc, dsg};
    for (int i = 0; i < 3; ++i) {
      const double dt = (dd[i] + rp_(i, j)) * has_(i, j);
      const double dz = (rc(i, j) - z_(i, j) * dt) * inv_t_(i, j) * has_(i, j);
      dt_(i, j) = dt;
      dz_(i, j) = dz;
      if (dt < most * t_(i, j)) most = dt / t_(i, j);
      if (dz < most * z_(i, j)) most = dz / z_(i, j);
    }
  };
  for (const Stage& st : stages_) {
    for (int j = st.pos; j < st.vel; ++j) {
      const double dc = dc_[j];
      const double dsg = -(b0_[j] + hdiff_[j] * dc) * inv_alpha_[j];
      dsigma_[j] = dsg;
      sides(j, dc, dsg);
    }
    for (int j = st.hard; j < st.end; ++j) sides(j, dc_[j], 0.0);
  }
  return most;
}

double SoftInteriorPoint::stationarity() const {
  // W_k r_k − Σ_acc y n − Bᵀ λ_{k+1}, λ_k the adjoint of the rows' values, y = z_lower − z_upper on a row's value;
  // and ρ + ε σ − (z_lower + z_upper + z_slack) on a slack. Relative to the largest term.
  const auto y = [&](int j) { return z_(Lower, j) * has_(Lower, j) - z_(Upper, j) * has_(Upper, j); };
  Vec6 lambda = Vec6::Zero();
  double worst = 0.0, size = 1.0;
  for (int k = N_; k >= 0; --k) {
    const Stage& st = stages_[k];
    Eigen::Vector3d yp = Eigen::Vector3d::Zero(), ycp = Eigen::Vector3d::Zero(), yv = Eigen::Vector3d::Zero(),
                    ya = Eigen::Vector3d::Zero();
    for (int j = st.pos; j < st.vel; ++j) {
      yp.noalias() += y(j) * n_.col(j);
      ycp.noalias() += y(j) * cv_[j] * n_.col(j);
    }
    for (int j = st.hard; j < st.acc; ++j) yv.noalias() += y(j) * n_.col(j);
    for (int j = st.acc; j < st.end; ++j) ya.noalias() += y(j) * n_.col(j);
    Vec6 next;
    next << yp - (kappa_ * ya.array()).matrix(), ycp + yv - (delta_ * ya.array()).matrix();
    if (k < N_) {
      next += adjoint(lambda);
      const Eigen::Vector3d rows = inputAdjoint(lambda) + ya;
      const Eigen::Vector3d cost = W_.middleCols<3>(3 * k) * r_.col(k);
      worst = std::max(worst, (cost - rows).cwiseAbs().maxCoeff());
      size = std::max({size, cost.cwiseAbs().maxCoeff(), rows.cwiseAbs().maxCoeff()});
    }
    lambda = next;
  }
  double slack = 0.0;
  for (int j = 0; j < m_; ++j)
    if (soft_[j] > 0.0)
      slack = std::max(slack, std::abs(rho_ + eps_ * sigma_[j] - z_(Lower, j) * has_(Lower, j) -
                                       z_(Upper, j) * has_(Upper, j) - z_(Slack, j)));
  return std::max(worst, slack * size / rho_) / size;
}

void SoftInteriorPoint::startFromIc() {
  // From IC (r = 0, the unconstrained optimum): each slack the least that meets its row plus 1, each side's slack t
  // its value floored at 1; the multipliers at the shares of ρ that meet a slack's stationarity on a soft row's, and
  // at the same on a hard row's (on the scale of the soft rows', the start is nearly centred: started at 1, they
  // must grow by ρ ~ 1e7 while their slacks block the first steps at 1e-4 to 1e-2, measured; 24 iterations at the
  // median, now 18).
  r_.setZero();
  simulate();
  sigma_.setZero();
  sideValues();
  for (int j = 0; j < m_; ++j) sigma_[j] = soft_[j] * (std::max({0.0, -d_(Lower, j), -d_(Upper, j)}) + 1.0);
  sideValues();
  for (int j = 0; j < m_; ++j) {
    const double sides = std::max(1.0, has_(Lower, j) + has_(Upper, j));
    for (int i = 0; i < 3; ++i) {
      t_(i, j) = has_(i, j) > 0.0 ? std::max(d_(i, j), 1.0) : 1.0;
      z_(i, j) = has_(i, j) > 0.0 ? (i == Slack ? 0.5 * rho_ : 0.5 * rho_ / sides) : 1.0;
    }
  }
}

void SoftInteriorPoint::residuals(double& mu, double& primal) {
  // One pass over the sides of the rows the iterations work on (a hard row's slack side is none and a screened row's
  // are none: they stay 0; a missing side's t = z = 1):
  // rp = d − t, 1/t, the predictor's target rc = −t z; the mean t z and the largest |rp|.
  double gap = 0.0, worst = 0.0;
  const auto side = [&](int i, int j) {
    const double t = t_(i, j), z = z_(i, j), has = has_(i, j), rp = (d_(i, j) - t) * has;
    rp_(i, j) = rp;
    inv_t_(i, j) = 1.0 / t;
    rc_(i, j) = -t * z * has;
    gap += t * z * has;
    worst = std::max(worst, std::abs(rp));
  };
  for (const Stage& st : stages_) {
    for (int j = st.pos; j < st.vel; ++j)
      for (int i = 0; i < 3; ++i) side(i, j);
    for (int j = st.hard; j < st.end; ++j) {
      side(Lower, j);
      side(Upper, j);
    }
  }
  mu = sides_ > 0 ? gap / sides_ : 0.0;
  primal = worst;
}

void SoftInteriorPoint::writeSolution(Eigen::VectorXd& du, Eigen::VectorXd& slack) const {
  // The input increments of the solution, and the slacks (in the caller's row order).
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (int k = 0; k < N_; ++k) {
    const Eigen::Vector3d u =
        r_.col(k) - r0_.col(k) - (kappa_ * s_.col(k).head<3>().array() + delta_ * s_.col(k).tail<3>().array()).matrix();
    du.segment<3>(3 * k) = u - up;
    up = u;
  }
  for (int j = 0; j < m_; ++j) slack[order_[j]] = soft_[j] > 0.0 ? std::max(sigma_[j], 0.0) : 0.0;
}

QpResult SoftInteriorPoint::solve(const Eigen::VectorXd& r0, const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir,
                                  const Eigen::VectorXd& cv, const Eigen::VectorXd& scale, const Eigen::VectorXd& lo,
                                  const Eigen::VectorXd& hi, Eigen::VectorXd& du, Eigen::VectorXd& slack,
                                  double work_limit, int max_iterations, double time_limit_s) {
  const auto start = std::chrono::steady_clock::now();
  QpResult res;
  res.outcome = QpOutcome::Failed;
  polished_ = false;
  for (int k = 0; k < N_; ++k) r0_.col(k) = r0.segment<3>(3 * k);
  setRows(dir, cv, scale, lo, hi);
  startFromIc();
  const double per_iteration = workPerIteration();
  int stalled = 0;                       // steps below kStallStep once the rows had nearly converged
  int rescued = 0;                       // the stalled steps after which the polish was last tried
  double polish_at = kPolishGap * rho_;  // the gap at which the polish is tried next, before convergence
  for (;;) {
    double mu = 0.0, primal = 0.0;
    residuals(mu, primal);
    if (!std::isfinite(primal) || !std::isfinite(mu)) return res;  // Failed
    // Converged on the rows and the gap: the active set solved exactly where it is the solution's (polish), else
    // the iterate where it is stationary to the tolerance. Past kGapFloor nothing is left to gain (the barrier's
    // weights swamp the rounding): the caller's exact method then decides. Before that, the polish is tried early
    // (kPolishGap) and after a stalled step; only its exact answer ends the solve then.
    const bool converged = primal <= kPrimalTolerance && mu <= kGapTolerance * rho_;
    const bool rescue = stalled > rescued && primal <= kStallPrimal;
    if (converged || rescue || (primal <= kPrimalTolerance && mu <= polish_at)) {
      polish_at = std::min(polish_at, kPolishAgain * mu);
      rescued = stalled;
      polish_work_limit_ = work_limit - res.work;
      polished_ = polish(converged);
      res.work += polished_work_;  // counted, whether or not it stands
      if (polished_ || (converged && stationarity() <= kDualTolerance)) break;
      if (mu <= kGapFloor * rho_) return res;  // Failed
    }
    if (res.iterations >= kIterationLimit || stalled >= kStallSteps) return res;  // Failed
    if (res.iterations >= max_iterations || res.work + per_iteration > work_limit) {
      res.outcome = QpOutcome::MaxIterations;
      return res;
    }
    // Under a time limit an iteration (and the polish after it) begins only when it can end in time.
    const bool timed = std::isfinite(time_limit_s);
    if (timed) {
      const auto now = std::chrono::steady_clock::now();
      if (!iteration_cost_.affords(std::chrono::duration<double>(now - start).count(), 2.0 * per_iteration,
                                   time_limit_s)) {
        res.outcome = QpOutcome::OverBudget;
        return res;
      }
      iteration_cost_.begun = now;
    }
    ++res.iterations;
    res.work += per_iteration;
    // Predictor: the affine direction (target t z = 0, rc_ from residuals()), with this iteration's factors.
    const double a_aff = stepLength(direction(rc_, true), 1.0);
    const double mu_aff = ((t_ + a_aff * dt_) * (z_ + a_aff * dz_) * has_).sum() / sides_;
    const double ratio = mu_aff / mu, centring = ratio * ratio * ratio;
    // Corrector: centred, with the affine step's second-order term.
    rc_ = ((rc_.array() - dt_ * dz_ + centring * mu) * has_).matrix();
    const double step = stepLength(direction(rc_, false), kBoundary);
    stalled += step < kStallStep && primal <= kStallPrimal;
    r_ += step * dr_;
    s_ += step * ds_;
    sigma_ += step * dsigma_;
    t_ += step * dt_;
    z_ += step * dz_;
    sideValues();
    if (timed)
      iteration_cost_.record(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - iteration_cost_.begun).count() /
          per_iteration);
  }
  writeSolution(du, slack);
  changes_ = countChanges();
  res.outcome = QpOutcome::Solved;
  return res;
}

}  // namespace mpic
