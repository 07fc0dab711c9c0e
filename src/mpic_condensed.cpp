// The condensed problem (Sec. 3.1-3.2; spec §4): the prediction p_k, v_k of the impedance model as functions of the
// input changes Δu (Eq. 25), the residual map r = T Δu + r0 (Eq. 23) and the Hessian H = Tᵀ R̄ T (Eq. 28), built at
// configuration; each cycle the linear term g = Tᵀ R̄ r0 and the rows' offsets on the free response. T, T⁻¹ and Tᵀ
// also act by recursions over the horizon (O(Np) per axis), which the per-cycle work uses instead of the matrices.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"
#include "mpic/mpic.hpp"
#include "mpic_internal.hpp"

namespace mpic {

using namespace mpic_internal;

void Mpic::buildCondensedProblem() {
  buildPrediction();
  collectRows();
  indexRows();
  buildLevelRecords();
  const int Np = params_.Np;
  offset_.setZero(m_);
  pred_p_.setZero(3, Np);
  pred_v_.setZero(3, Np);
  pred_u_.setZero(3, Np);
  pred_z_.setZero(9, Np);
  free_z_.setZero(9, Np);

  g_.setZero(n_);
  r0_.setZero(n_);
  resid_.setZero(n_);
  du_.setZero(n_);
  lbA_.resize(m_);
  ubA_.resize(m_);
  // The sides that exist: both of an axis row (a per-cycle value may set or free either), the upper of a
  // half-space or norm-limit row.
  for (int r = 0; r < m_; ++r) {
    const bool axis = rows_[r].onAxis();
    lbA_[r] = axis || std::isfinite(row_lo_[r]) ? 0.0 : -kInf;
    ubA_[r] = axis || std::isfinite(row_hi_[r]) ? 0.0 : kInf;
  }
  ic_.setZero(n_);
  if (m_ == 0) return;

  free_lb_.setConstant(n_, -kInf);
  free_ub_.setConstant(n_, kInf);
  row_z_.setZero(9, Np);
  row_operator_ = std::make_unique<RowOperator>(*this, false);
  hard_ = makeQpSolver(H_, A_, free_lb_, free_ub_, lbA_, ubA_, params_.solver, row_operator_.get());
  buildAxisProblems();
  if (params_.solver.soft_constraints) buildSoftProblem();
}

void Mpic::buildPrediction() {
  const int Np = params_.Np;
  const double Ts = model_.period();
  const double beta = model_.beta();
  auto c = [&](int k, int j) { return j < k ? beta + Ts * Ts * (k - 1 - j) : 0.0; };  // as in buildResidualMap

  T_.setZero(n_, n_);
  w_.setZero(n_);
  Rbar_.setZero(n_, n_);
  Rblk_.setZero(3, n_);
  TtR_.setZero(n_, n_);
  H_.setZero(n_, n_);
  Ht_.setZero(n_, n_);
  Hroot_.setZero(n_, n_);
  root_col_.setZero(n_);
  decay_pow_.setZero(Np);
  buildResidualMap();

  // Predicted p_k, v_k at steps k = 1…Np as functions of Δu (Eq. 25), the same for every axis.
  Ap_.setZero(Np, Np);
  Av_.setZero(Np, Np);
  cp_u_.setZero(Np);
  for (int k = 1; k <= Np; ++k) {
    for (int j = 0; j < k; ++j) cp_u_[k - 1] += c(k, j);
    for (int l = 0; l < k; ++l) {
      double s = 0.0;
      for (int j = l; j < k; ++j) s += c(k, j);
      Ap_(k - 1, l) = s;
      Av_(k - 1, l) = Ts * (k - l);
    }
  }
}

void Mpic::buildResidualMap(bool structured) {
  const int Np = params_.Np;
  const double Ts = model_.period();
  const double beta = model_.beta();
  const auto& imp = params_.impedance;
  // Coefficient of u_j in p_k (j < k): p_k = p_0 + k Ts v_0 + Σ_j c(k, j) u_j, v_k = v_0 + Ts Σ_{j<k} u_j.
  auto c = [&](int k, int j) { return j < k ? beta + Ts * Ts * (k - 1 - j) : 0.0; };
  // Residual r_k = u_k + Γ x_k − (a_d,k + Γ x_d,k), k = 0…Np−1 (Eq. 14-16), as T Δu + r0: r = G u + ... with G
  // lower triangular, G(k, j) = δ_kj + κ c(k, j) + δ Ts (j < k), and T = G Φ with Φ the cumulative sum (Eq. 23).
  // With an environment model (MpicInput::environment) the force of step k is f_0 − K_e (p_k − p_0) − D_e (v_k − v_0):
  // its part in p_k and v_k joins the impedance's (K + K_e, D + D_e), the rest the offsets (fillLinearTerms).
  for (int i = 0; i < 3; ++i) {
    kappa_[i] = (imp.K[i] + env_k_[i]) / imp.M[i];
    delta_[i] = (imp.D[i] + env_d_[i]) / imp.M[i];
  }
  // T's lane of each axis is Toeplitz, T(3k+i, 3l+i) = t_i(k − l) with t_i(d) = 1 + Σ_{j=1..d} G(j, 0) (G(k, l)
  // depends on k − l): the first column once, in O(Np), then copied along the diagonals.
  for (int i = 0; i < 3; ++i) {
    const double kappa = kappa_[i], delta = delta_[i];
    double acc = 0.0;
    for (int d = 0; d < Np; ++d) {
      acc += d == 0 ? 1.0 : kappa * c(d, 0) + delta * Ts;
      w_[3 * d + i] = acc;  // G Φ applied to u_{-1}: Σ_j G(k, j) = t_i(k)
    }
    for (int l = 0; l < Np; ++l)
      for (int k = l; k < Np; ++k) T_(3 * k + i, 3 * l + i) = w_[3 * (k - l) + i];
  }
  for (int k = 0; k < Np; ++k) {
    decay_pow_[k] = std::pow(params_.residual_decay, k);
    Rblk_.middleCols<3>(3 * k) = decay_pow_[k] * params_.R;
    Rbar_.block<3, 3>(3 * k, 3 * k) = Rblk_.middleCols<3>(3 * k);
  }
  // H = Tᵀ R̄ T (Eq. 28; strictly convex: T has an identity diagonal).
  if (!structured) {
    // At configuration: the dense products (54 Np³ multiply-adds, once).
    const Eigen::Matrix3d& R = params_.R;
    hessian_couples_ = !offDiagonalZero(R);  // else the products leave the blocks between two axes exactly zero
    TtR_.noalias() = T_.transpose() * Rbar_;
    H_.noalias() = TtR_ * T_;
    Ht_ = H_.transpose();
    H_ += Ht_;
    H_ *= 0.5;
  } else {
    buildStructuredHessian();
  }
  hess_r_.setZero(n_);
  if (!(params_.R == lambda_R_)) {  // an impedance ramp that keeps R: not again every cycle
    lambda_R_ = params_.R;
    lambda_max_R_ = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(params_.R).eigenvalues().maxCoeff();
  }
}

void Mpic::buildStructuredHessian() {
  const int Np = params_.Np;
  // In an impedance ramp, every cycle: from the structure. T is lower triangular per axis, T(3k+i, 3l+i) =
  // t_i(k, l) for l <= k, and R̄ block diagonal, so H(3a+i, 3b+j) = Σ_{k >= max(a, b)} t_i(k, a) R_k(i, j)
  // t_j(k, b): about 1.5 Np³ multiply-adds, symmetric by construction, equal to the dense products to rounding
  // (Mpic.HessianEqualsTheDenseProduct). TtR_ holds t_i(k, a) R_k(i, j) at (3a+i, 3k+j). Configuration keeps
  // the dense products: the rounding difference alone made the ProxQP backend stop converging on a bound that
  // jumps (MovingBounds.ABoundThatJumpsInwardIsMetWithinTheAccelerationLimit), its warm start being that fragile.
  const Eigen::Matrix3d& R = params_.R;
  if (offDiagonalZero(R)) {
    // A diagonal R (the usual one): the blocks that couple two axes are zero, and T's lane of axis i is
    // Toeplitz, t(k − l) (T = G Φ and both are), with R_k = decay^k R. So, for b <= a, H_i(a, b) = Σ_{k >= a}
    // t(k − a) R_k t(k − b) = decay^a Ĥ(a, b) with Ĥ(a, b) = Ĥ(a + 1, b + 1) + t(N − 1 − a) R_{N−1−a} t(N − 1 − b)
    // (N = Np): each diagonal from its last entry up, O(Np²) against the sums' O(Np³). Every term is positive
    // (t >= 0, as κ, δ > 0): the recurrence adds without cancelling, equal to the sums to rounding.
    if (hessian_couples_) H_.setZero();
    hessian_couples_ = false;
    for (int i = 0; i < 3; ++i) {
      const auto t = [&](int d) { return T_(3 * d + i, i); };
      for (int d = 0; d < Np; ++d) {  // the diagonal a − b = d
        double h = 0.0;
        for (int a = Np - 1, b = Np - 1 - d; b >= 0; --a, --b) {
          h += (t(Np - 1 - a) * Rblk_(i, 3 * (Np - 1 - a) + i)) * t(Np - 1 - b);
          H_(3 * a + i, 3 * b + i) = H_(3 * b + i, 3 * a + i) = decay_pow_[a] * h;
        }
      }
    }
  } else {
    hessian_couples_ = true;
    for (int a = 0; a < Np; ++a)
      for (int k = a; k < Np; ++k)
        for (int i = 0; i < 3; ++i) {
          const double t = T_(3 * k + i, 3 * a + i);
          for (int j = 0; j < 3; ++j) TtR_(3 * a + i, 3 * k + j) = t * Rblk_(i, 3 * k + j);
        }
    for (int a = 0; a < Np; ++a)
      for (int b = 0; b <= a; ++b)
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) {
            double sum = 0.0;
            for (int k = a; k < Np; ++k) sum += TtR_(3 * a + i, 3 * k + j) * T_(3 * k + j, 3 * b + j);
            H_(3 * a + i, 3 * b + j) = sum;
            H_(3 * b + j, 3 * a + i) = sum;
          }
  }
}

void Mpic::residualSolve(const Eigen::VectorXd& r, Eigen::VectorXd& du) const {
  Eigen::Vector3d prev = Eigen::Vector3d::Zero(), p = prev, v = prev;
  for (int k = 0; k < params_.Np; ++k) {
    const Eigen::Vector3d u = r.segment<3>(3 * k).array() - kappa_ * p.array() - delta_ * v.array();
    du.segment<3>(3 * k) = u - prev;
    prev = u;
    model_.integrate(p, v, u);
  }
}

void Mpic::weightResidual(Eigen::VectorXd& r) const {
  for (int k = 0; k < params_.Np; ++k) r.segment<3>(3 * k) = Rblk_.middleCols<3>(3 * k) * r.segment<3>(3 * k);
}

void Mpic::hessianTimes(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::VectorXd& Hx) const {
  residualTimes(x, hess_r_);
  weightResidual(hess_r_);
  residualTransposeTimes(hess_r_, Hx.head(n_));
}

void Mpic::fillLinearTerms(double speed_limit) {
  const auto& imp = params_.impedance;
  const double Ts = model_.period();
  const Eigen::Vector3d& p0 = state_.p;
  const Eigen::Vector3d& v0 = state_.v;
  const Eigen::Vector3d& um = state_.a;
  // The speed rows of this cycle: a lower limit is met as fast as braking along −v_0 at the acceleration limit
  // allows (that plan scales v_0 by λ_k = 1 − k Ts a / ‖v_0‖, so rows n·v_k <= λ_k max_n n·v_0 stay feasible),
  // never above the configured one.
  const double v_max = params_.constraints.speed_limit;
  const double target =
      speed_offset_ * (speed_limit < v_max ? std::max(speed_limit, kStandstillSpeed) : v_max);  // NaN: v_max
  const double v0_norm = v0.norm();
  double m0 = 0.0;
  for (int r = step_begin_[2] - speed_facets_; r < step_begin_[2]; ++r) m0 = std::max(m0, rows_[r].w.dot(v0));
  // The force of the residual at step k: f_0 held, less the environment model's K_e (p_k − p_0) + D_e (v_k − v_0),
  // whose p_k, v_k parts are in κ, δ (buildResidualMap): here the rest, −(f_0 + K_e p_0 + D_e v_0) / M.
  // The reference's coefficients are the impedance's alone, K/M and D/M.
  Eigen::Array3d force, kr, dr;
  for (int i = 0; i < 3; ++i) {
    force[i] = (last_f_[i] + env_k_[i] * p0[i] + env_d_[i] * v0[i]) / imp.M[i];
    kr[i] = imp.K[i] / imp.M[i];
    dr[i] = imp.D[i] / imp.M[i];
  }
  for (int k = 0; k < params_.Np; ++k)
    for (int i = 0; i < 3; ++i) {
      const double kappa = kappa_[i], delta = delta_[i];
      const double ref = last_ad_(i, k) + kr[i] * last_pd_(i, k) + dr[i] * last_vd_(i, k);
      r0_[3 * k + i] = w_[3 * k + i] * um[i] + kappa * (p0[i] + k * Ts * v0[i]) + delta * v0[i] - force[i] - ref;
    }
  resid_ = r0_;  // g = Tᵀ R̄ r0
  weightResidual(resid_);
  residualTransposeTimes(resid_, g_);
  // The rows' offsets: their values on the free response (Δu = 0) p_k = p0 + k Ts v0 + c_k u₋₁, v_k = v0 + k Ts u₋₁.
  // The polytope rows' (most of the rows) only when a solve needs them: completeOffsets().
  for (int k = 1; k <= params_.Np; ++k)
    free_z_.col(k - 1) << p0 + k * Ts * v0 + cp_u_[k - 1] * um, v0 + k * Ts * um, um;
  rowValues(free_z_, offset_, RowSet::NotPolytope);
  // Every speed row of step k has the level of λ_k: set per step.
  const double per_step = v0_norm > 0.0 ? Ts * brake_accel_ / v0_norm : kInf;
  for (int k = 1; k <= params_.Np && speed_facets_ > 0; ++k) {
    const double lambda = v0_norm > 0.0 ? std::max(0.0, 1.0 - k * per_step) : 0.0;
    const double level = std::min(speed_offset_ * v_max, std::max(target, lambda * m0));
    const int end = step_begin_[3 * (k - 1) + 2];
    for (int r = end - speed_facets_; r < end; ++r) row_hi_[r] = level;
  }
  // A missing side stays infinite: ±inf − offset times a positive scale.
  offsets_complete_ = speed_facets_ == 0 && accel_facets_ == 0;
  if (offsets_complete_) {
    lbA_ = (row_lo_ - offset_).cwiseProduct(scale_);
    ubA_ = (row_hi_ - offset_).cwiseProduct(scale_);
    return;
  }
  for (int k = 0; k < params_.Np; ++k) rowBounds(step_begin_[3 * k], step_begin_[3 * k + 2] - speed_facets_);
}

void Mpic::predict(const Eigen::VectorXd& du) {
  Eigen::Vector3d u = state_.a, p = state_.p, v = state_.v;
  for (int k = 0; k < params_.Np; ++k) {
    u += du.segment<3>(3 * k);
    model_.integrate(p, v, u);
    pred_u_.col(k) = u;
    pred_p_.col(k) = p;
    pred_v_.col(k) = v;
    pred_z_.col(k) << p, v, u;
  }
  rowValues(pred_z_, values_, RowSet::SkipClear);
}

}  // namespace mpic
