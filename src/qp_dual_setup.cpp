// The dual active-set backend's set-up (qp_dual.hpp): construction, new matrices, the factor of H, the first
// cost rates of the time budget, and the rebuilds of J and R from the factor.
#include "qp_dual.hpp"

namespace mpic {
namespace dual {

DualActiveSet::DualActiveSet(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const SolverParameters& /*s*/,
                             const RowProduct* rows)
    : n_(static_cast<int>(H.rows())), m_(static_cast<int>(A.rows())), A_(A), rows_(rows) {
  const int c = m_ + n_;
  lo_.setConstant(c, -kInf);
  hi_.setConstant(c, kInf);
  values_.setZero(c);
  Ax_.setZero(m_);
  J_.setZero(n_, n_);
  J0_.setZero(n_, n_);
  R_.setZero(n_, n_);
  x_.setZero(n_);
  grad_.setZero(n_);
  d_.setZero(n_);
  z_.setZero(n_);
  r_.setZero(n_);
  u_.setZero(n_);
  v_.setZero(n_);
  np_.setZero(n_);
  active_.assign(n_, 0);
  side_.assign(n_, 0);
  saved_.assign(n_, 0);
  saved_side_.assign(n_, 0);
  is_active_.assign(c, 0);
  viol_.setZero(c);
  support_.assign(m_, n_);
  inv_norm_.setOnes(c);
  screen_x_.setZero(n_);
  near_.assign(c, 0);
  supports();
  some_ = rows_ && rows_->multiplySome(x_, near_.data(), 0, values_);
  screen_ = !rows_ || some_;
  H_ = H;
  factor();
  J_ = J0_;
  calibrate();
}

void DualActiveSet::updateMatrices(const Eigen::MatrixXd* H, const Eigen::MatrixXd* A) {
  // Taken now, factored at the next solve: a problem that is rarely solved (the soft one) pays nothing while its
  // matrices change every cycle (an impedance ramp). The kept active set carries over.
  if (H) {
    H_ = *H;
    rooted_ = false;  // a root given before is not this H's
  }
  if (A) {
    A_ = *A;
    supports();
  }
  stale_ = true;
}

void DualActiveSet::updateHessian(const Eigen::MatrixXd& H, int n, const Eigen::MatrixXd* root) {
  // J0 is any square root of H⁻¹ (J0 J0ᵀ = H⁻¹: the unconstrained step and every update of J use only that), so
  // a given one replaces the factor: that of the leading block, where the factor treats the rest as diagonal.
  H_.topLeftCorner(n, n) = H.topLeftCorner(n, n);
  rooted_ = root != nullptr && n == lead_;
  if (rooted_) J0_.topLeftCorner(n, n) = *root;
  stale_ = true;
}

void DualActiveSet::calibrate() {
  double best = kInf;
  np_.setOnes();
  for (int k = 0; k < 3; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    d_.noalias() = J_.transpose() * np_;
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  const double rate = best / (static_cast<double>(n_) * n_ + 1.0);
  for (StepCost* c : {&iteration_cost_, &drop_cost_, &settle_cost_, &refresh_cost_}) c->fill(rate);
  np_.setZero();
  d_.setZero();
}

void DualActiveSet::factor() {
  int lead = n_;
  while (lead > 0 && H_.col(lead - 1).head(lead - 1).isZero(0.0) && H_.row(lead - 1).head(lead - 1).isZero(0.0) &&
         H_.col(lead - 1).tail(n_ - lead).isZero(0.0))
    --lead;
  for (int j = lead; j < n_; ++j)
    if (!(H_(j, j) > 0.0)) lead = n_;  // not positive: leave it to the dense factor (which reports it)
  lead_ = lead;  // fixed by the problem's structure: the factor's storage is sized once, at construction
  llt_.compute(H_.topLeftCorner(lead_, lead_));
  J0_.setZero();
  J0_.topLeftCorner(lead_, lead_).setIdentity();
  llt_.matrixU().solveInPlace(J0_.topLeftCorner(lead_, lead_));  // L⁻ᵀ
  for (int j = lead_; j < n_; ++j) J0_(j, j) = 1.0 / std::sqrt(H_(j, j));
}

void DualActiveSet::refresh() {
  const int q = q_;
  for (int k = 0; k < q; ++k) {
    saved_[k] = active_[k];
    saved_side_[k] = side_[k];
    is_active_[active_[k]] = 0;
  }
  J_ = J0_;
  q_ = 0;
  for (int k = 0; k < q; ++k) {
    normal(saved_[k], saved_side_[k]);
    project(saved_[k]);
    if (d_.tail(n_ - q_).squaredNorm() > kDependentTolerance * np_.squaredNorm()) add(saved_[k], saved_side_[k], 0.0);
  }
  changes_ = 0;  // built afresh: no drift
}

void DualActiveSet::factorIfStale() {
  if (!stale_) return;
  if (!rooted_) factor();
  rooted_ = false;
  stale_ = false;
}

bool DualActiveSet::startAtLowerBounds(int begin) {
  factorIfStale();  // new matrices since the last factor (the set is rebuilt below, not refreshed)
  if (begin < lead_ || begin >= n_) return false;  // the block is not diagonal in the factor
  // H is diagonal on the block, so J0 is too: each bound's normal e_j has Jᵀ e_j = J0_jj e_j, and the bounds are
  // made active without a rotation by putting their columns of J0 first: J = [J0 block | J0 leading columns],
  // R = diag(J0_jj). The next solve's settle then starts from the leading variables' unconstrained optimum.
  restart();
  const int k = n_ - begin;
  J_.leftCols(k) = J0_.rightCols(k);
  J_.rightCols(begin) = J0_.leftCols(begin);
  R_.setZero();
  for (int j = 0; j < k; ++j) {
    R_(j, j) = J0_(begin + j, begin + j);
    active_[j] = m_ + begin + j;
    side_[j] = 1;
    u_[j] = 0.0;
    is_active_[m_ + begin + j] = 1;
  }
  q_ = k;
  return true;
}

void DualActiveSet::restart() {
  q_ = 0;
  J_ = J0_;
  changes_ = 0;
  std::fill(is_active_.begin(), is_active_.end(), 0);
  x_.setZero();
}

}  // namespace dual
}  // namespace mpic
