// The impedance ramp (Mpic::setImpedance): new M, D, K and R reached linearly over a ramp time, the command's state
// carried over. Each update of the ramp rebuilds T and H in place from their structure (O(Np²) for a diagonal R) and
// gives the backends the new Hessian — the dual backend a square root of H⁻¹ from the structure, the others refactor.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"
#include "mpic/mpic.hpp"
#include "mpic_internal.hpp"

namespace mpic {

using namespace mpic_internal;

void Mpic::setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& R, double ramp_time) {
  // Checked without allocating when valid (the field validators build their names as strings).
  const auto within = [](const Eigen::Vector3d& x, double lo, double hi) {
    return x.allFinite() && x.minCoeff() >= lo && x.maxCoeff() <= hi;
  };
  if (!(within(impedance.M, 1e-3, 1e6) && within(impedance.D, 1e-300, 1e6) && within(impedance.K, 1e-300, 1e6)))
    impedance.validate("impedance");  // the field ranges (parameters.hpp): throws naming the field
  if (impedance.discretization != params_.impedance.discretization)
    detail::fail("impedance.discretization", toString(impedance.discretization),
                 std::string("must stay ") + toString(params_.impedance.discretization) +
                     " (the prediction's structure is fixed at configuration)");
  if (!R.allFinite() || (R - R.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + R.cwiseAbs().maxCoeff()))
    detail::fail("R", R.cwiseAbs().maxCoeff(), "must be finite and symmetric [s⁴/m²]");
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(R).eigenvalues().minCoeff();
  if (!(lmin > 0.0)) detail::fail("R", lmin, "must be positive definite (smallest eigenvalue shown) [s⁴/m²]");
  if (!(std::isfinite(ramp_time) && ramp_time >= 0.0))
    detail::fail("ramp_time", ramp_time, "must be finite and >= 0 [s]");
  ramp_from_ = params_.impedance;
  ramp_R_from_ = params_.R;
  ramp_to_ = impedance;
  ramp_R_to_ = R;
  ramp_cycles_ = std::max(1, static_cast<int>(std::ceil(ramp_time / model_.period() - 1e-9)));
  ramp_done_ = 0.0;
}

bool Mpic::rampStep(Eigen::Vector3d& dM, Eigen::Vector3d& dK) const {
  if (!(ramp_done_ < ramp_cycles_)) {
    dM.setZero();
    dK.setZero();
    return false;
  }
  dM = (ramp_to_.M - ramp_from_.M) / ramp_cycles_;
  dK = (ramp_to_.K - ramp_from_.K) / ramp_cycles_;
  return true;
}

void Mpic::stepImpedanceRamp() {
  ramp_done_ = std::min(ramp_done_ + ramp_pace_, static_cast<double>(ramp_cycles_));  // whole steps at pace 1
  const double s = ramp_done_ / ramp_cycles_;
  ImpedanceParameters& imp = params_.impedance;
  imp.M = ramp_from_.M + s * (ramp_to_.M - ramp_from_.M);
  imp.D = ramp_from_.D + s * (ramp_to_.D - ramp_from_.D);
  imp.K = ramp_from_.K + s * (ramp_to_.K - ramp_from_.K);
  params_.R = ramp_R_from_ + s * (ramp_R_to_ - ramp_R_from_);
  if (ramp_done_ >= ramp_cycles_) {  // exactly the target at the end
    imp = ramp_to_;
    params_.R = ramp_R_to_;
  }
  model_.retune(imp);  // within the validated ends' ranges, as their interpolation is
  refreshHessian();
}

void Mpic::refreshHessian() {
  buildResidualMap(true);
  if (m_ == 0) return;
  // The dual backend takes a square root of H⁻¹ from the structure instead of factoring H (O(Np²) against
  // O(Np³)); the others refactor.
  const bool rooted = params_.solver.backend == QpBackend::Dual;
  if (rooted) buildHessianRoot();
  hard_->updateHessian(H_, n_, rooted ? &Hroot_ : nullptr);
  updateAxisHessians();
  for (AxisProblem& ax : axes_) {
    const bool axis_root = rooted && separable_;  // the axis' lane of H⁻¹'s root is its own H's then
    if (axis_root)
      for (int l = 0; l < params_.Np; ++l)
        for (int k = 0; k < params_.Np; ++k) ax.root(k, l) = Hroot_(3 * k + ax.axis, 3 * l + ax.axis);
    ax.solver->updateHessian(ax.H, params_.Np, axis_root ? &ax.root : nullptr);
  }
  if (soft_) {
    // The slack weights change only with λmax(R): else only H's block is new, a small part of the whole (the soft
    // problem has a slack per position row, the reach sphere's half-spaces included).
    const int ms = static_cast<int>(soft_rows_.size());
    const double slack = kSoftSlackWeight * lambda_max_R_;
    const bool same_slacks = ms == 0 || Hs_(n_, n_) == slack;
    Hs_.topLeftCorner(n_, n_) = H_;
    Hs_.bottomRightCorner(ms, ms).diagonal().setConstant(slack);
    soft_g_.tail(ms).setConstant(params_.solver.soft_penalty * lambda_max_R_);
    if (same_slacks)
      soft_->updateHessian(Hs_, n_, rooted ? &Hroot_ : nullptr);
    else
      soft_->updateMatrices(&Hs_, nullptr);
  }
}

void Mpic::buildHessianRoot() {
  // J0 = T⁻¹ L̄⁻ᵀ with R̄ = L̄ L̄ᵀ: J0 J0ᵀ = T⁻¹ R̄⁻¹ T⁻ᵀ = (Tᵀ R̄ T)⁻¹ = H⁻¹. T⁻¹ is lower triangular Toeplitz per axis
  // (T = G Φ is: both factors are), so its columns are shifts of the first, τ_i(d) at d = k − l; L̄⁻ᵀ is block
  // diagonal, decay^(−l/2) L_R⁻ᵀ at block l. So J0(3k+i, 3l+j) = τ_i(k − l) decay^(−l/2) (L_R⁻ᵀ)_ij: O(Np²).
  const int Np = params_.Np;
  hess_r_.setZero(n_);
  hess_r_.head<3>().setOnes();
  residualSolve(hess_r_, root_col_);  // τ_i(k) at 3k + i
  hess_r_.setZero(n_);
  const Eigen::Matrix3d LinvT = Eigen::Matrix3d(params_.R.llt().matrixL())
                                    .transpose()
                                    .triangularView<Eigen::Upper>()
                                    .solve(Eigen::Matrix3d::Identity());
  for (int l = 0; l < Np; ++l) {  // (the blocks above the diagonal stay zero, as configured)
    const double s = 1.0 / std::sqrt(decay_pow_[l]);
    for (int k = l; k < Np; ++k)
      for (int i = 0; i < 3; ++i) {
        const double tau = root_col_[3 * (k - l) + i] * s;
        for (int j = 0; j < 3; ++j) Hroot_(3 * k + i, 3 * l + j) = tau * LinvT(i, j);
      }
  }
}

}  // namespace mpic
