// The translational impedance model (Eq. 5-8) and plain impedance control (IC), the paper's baseline.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "mpic/parameters.hpp"
#include "mpic/status.hpp"

namespace mpic {

using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Matrix93d = Eigen::Matrix<double, 9, 3>;

/// Commanded Cartesian state of the impedance model (the controller's own admittance state).
struct CartesianCommand {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  //!< commanded position p_c [m]
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  //!< commanded velocity v_c [m/s]
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  //!< commanded acceleration a_c applied last step [m/s²]
};

/// The discrete impedance model x⁺ = A x + B u, x = [p_c; v_c; f_ext], u = a_c (Eq. 7), one per
/// Discretization. Per axis p⁺ = p + Ts v + beta u and v⁺ = v + Ts u.
class ImpedanceModel {
 public:
  /// Validates (throws MpicError); `period` is the controller's control period [s].
  explicit ImpedanceModel(const ImpedanceParameters& params, double period = kDefaultPeriod);

  const ImpedanceParameters& parameters() const { return params_; }
  /// Other M, D and K, the discretization and period kept, unchecked: for gains known to be valid (an impedance
  /// ramp's interpolation of two validated sets, every cycle, where validation would build the fields' names).
  void retune(const ImpedanceParameters& params) {
    params_.M = params.M;
    params_.D = params.D;
    params_.K = params.K;
  }
  double period() const { return period_; }
  double beta() const { return beta_; }  //!< coefficient of a_c in p⁺ [s²]

  /// a_c = a_d + M⁻¹ (f_ext − D (v_c − v_d) − K (p_c − p_d))   (Eq. 6)
  Eigen::Vector3d acceleration(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c, const Eigen::Vector3d& f_ext,
                               const Eigen::Vector3d& p_d, const Eigen::Vector3d& v_d,
                               const Eigen::Vector3d& a_d) const;

  /// One step of the discrete model with input a (the same model the MPIC predicts with), on 3-vectors or on one
  /// axis' scalars. Inline: the MPIC's recursions over the horizon call it once per step.
  template <typename State, typename Input>
  void integrate(State& p, State& v, const Input& a) const {
    p += period_ * v + beta_ * a;
    v += period_ * a;
  }
  /// The input that stops v fastest within `max_deceleration` [m/s²]: along −v̂, or to rest in one period.
  Eigen::Vector3d brakingInput(const Eigen::Vector3d& v, double max_deceleration) const;
  /// One period of the controlled stop on `state` (its a, p, v); a speed below 1e-12 m/s is rest.
  void brake(CartesianCommand& state, double max_deceleration) const;

  Matrix9d A() const;   //!< state matrix of Eq. 7 for this discretization
  Matrix93d B() const;  //!< input matrix of Eq. 7
  /// Γ = M⁻¹ [K, D, −I]: the residual of Eq. 14 is (u − u_d) + Γ (x − x_d).
  Eigen::Matrix<double, 3, 9> Gamma() const;

 private:
  ImpedanceParameters params_;
  double period_;
  double beta_;
};

/// Plain impedance control (Eq. 6): integrates the command with the model's discretization.
class ImpedanceController {
 public:
  explicit ImpedanceController(const ImpedanceParameters& params, double period = kDefaultPeriod);

  /// Starts from a commanded state, normally the measured TCP (no bump).
  void reset(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c = Eigen::Vector3d::Zero());
  /// One cycle: f_ext [N] and reference p_d [m], v_d [m/s], a_d [m/s²] → command. Never throws.
  Status update(const Eigen::Vector3d& f_ext, const Eigen::Vector3d& p_d, const Eigen::Vector3d& v_d,
                const Eigen::Vector3d& a_d, CartesianCommand& out);
  const CartesianCommand& command() const { return state_; }
  const ImpedanceModel& model() const { return model_; }
  /// Replaces the commanded state (the joint layer's feedback), as Mpic::correct.
  void correct(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c) {
    state_.p = p_c;
    state_.v = v_c;
  }
  /// New gains from the next update on (the state carries over: p_c and v_c do not jump). Validates.
  void setImpedance(const ImpedanceParameters& params) { model_ = ImpedanceModel(params, model_.period()); }
  /// One cycle of the controlled stop at `max_deceleration` [m/s²], as Mpic::brake.
  void brake(double max_deceleration, CartesianCommand& out) {
    model_.brake(state_, max_deceleration);
    out = state_;
  }

 private:
  ImpedanceModel model_;
  CartesianCommand state_;
  Eigen::Vector3d last_f_, last_pd_, last_vd_, last_ad_;
  bool reset_ = false;
};

namespace detail {
/// Largest magnitude an input may have before it is treated as corrupt (sensor glitch, bad parse).
constexpr double kInputSanityLimit = 1e6;
/// Copies `in` into `last` if every entry is finite and sane; returns false (keeping `last`) otherwise.
template <typename Derived, typename Out>
bool acceptSample(const Eigen::MatrixBase<Derived>& in, Eigen::MatrixBase<Out>& last) {
  // One pass without branches: |x| <= the limit is false for a NaN and for ±inf.
  bool sane = true;
  for (Eigen::Index j = 0; j < in.cols(); ++j)
    for (Eigen::Index i = 0; i < in.rows(); ++i) sane &= std::abs(in(i, j)) <= kInputSanityLimit;
  if (!sane) return false;
  last = in;
  return true;
}
}  // namespace detail

}  // namespace mpic
