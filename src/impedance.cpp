#include "mpic/impedance.hpp"

#include <algorithm>

namespace mpic {

namespace {
double betaOf(Discretization d, double Ts) {
  switch (d) {
    case Discretization::ZeroOrderHold: return 0.5 * Ts * Ts;
    case Discretization::ForwardEuler: return 0.0;
    case Discretization::SemiImplicitEuler: return Ts * Ts;
  }
  return 0.0;
}
}  // namespace

ImpedanceModel::ImpedanceModel(const ImpedanceParameters& params, double period) : params_(params), period_(period) {
  params_.validate();
  validatePeriod(period);
  beta_ = betaOf(params_.discretization, period_);
}

Eigen::Vector3d ImpedanceModel::acceleration(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c,
                                             const Eigen::Vector3d& f_ext, const Eigen::Vector3d& p_d,
                                             const Eigen::Vector3d& v_d, const Eigen::Vector3d& a_d) const {
  // Eq. 6
  return a_d +
         ((f_ext - params_.D.cwiseProduct(v_c - v_d) - params_.K.cwiseProduct(p_c - p_d)).array() / params_.M.array())
             .matrix();
}

Eigen::Vector3d ImpedanceModel::brakingInput(const Eigen::Vector3d& v, double max_deceleration) const {
  const double speed = v.norm();
  if (!(speed > 0.0)) return Eigen::Vector3d::Zero();
  return -std::min(max_deceleration, speed / period_) / speed * v;
}

void ImpedanceModel::brake(CartesianCommand& state, double max_deceleration) const {
  state.a = brakingInput(state.v, max_deceleration);
  integrate(state.p, state.v, state.a);
  if (state.v.norm() < 1e-12) state.v.setZero();
}

Matrix9d ImpedanceModel::A() const {
  Matrix9d A = Matrix9d::Identity();
  A.block<3, 3>(0, 3).diagonal().setConstant(period_);
  return A;
}

Matrix93d ImpedanceModel::B() const {
  Matrix93d B = Matrix93d::Zero();
  B.block<3, 3>(0, 0).diagonal().setConstant(beta_);
  B.block<3, 3>(3, 0).diagonal().setConstant(period_);
  return B;
}

Eigen::Matrix<double, 3, 9> ImpedanceModel::Gamma() const {
  Eigen::Matrix<double, 3, 9> G = Eigen::Matrix<double, 3, 9>::Zero();
  for (int i = 0; i < 3; ++i) {
    G(i, i) = params_.K[i] / params_.M[i];
    G(i, 3 + i) = params_.D[i] / params_.M[i];
    G(i, 6 + i) = -1.0 / params_.M[i];
  }
  return G;
}

ImpedanceController::ImpedanceController(const ImpedanceParameters& params, double period) : model_(params, period) {
  last_f_.setZero();
  last_pd_.setZero();
  last_vd_.setZero();
  last_ad_.setZero();
}

void ImpedanceController::reset(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c) {
  state_.p = p_c;
  state_.v = v_c;
  state_.a.setZero();
  last_f_.setZero();
  last_pd_ = p_c;
  last_vd_ = v_c;
  last_ad_.setZero();
  reset_ = true;
}

Status ImpedanceController::update(const Eigen::Vector3d& f_ext, const Eigen::Vector3d& p_d, const Eigen::Vector3d& v_d,
                                   const Eigen::Vector3d& a_d, CartesianCommand& out) {
  if (!reset_) {
    out = state_;
    return Status::NotReset;
  }
  bool valid = detail::acceptSample(f_ext, last_f_);
  valid = detail::acceptSample(p_d, last_pd_) && valid;
  valid = detail::acceptSample(v_d, last_vd_) && valid;
  valid = detail::acceptSample(a_d, last_ad_) && valid;
  state_.a = model_.acceleration(state_.p, state_.v, last_f_, last_pd_, last_vd_, last_ad_);
  model_.integrate(state_.p, state_.v, state_.a);
  out = state_;
  return valid ? Status::Solved : Status::InvalidInput;
}

}  // namespace mpic
