// The Cartesian stage: from the processed force, the reference preview and this cycle's limits to the command
// p_c, v_c — the MPIC (bounds on the command), plain impedance control, or IC clipped to the bounds. One interface,
// the law chosen at configuration (makeCartesianStage).
#pragma once

#include <Eigen/Core>
#include <memory>

#include "mpic/controller_parameters.hpp"
#include "mpic/impedance.hpp"
#include "mpic/mpic.hpp"

namespace mpic {

class CartesianStage {
 public:
  virtual ~CartesianStage() = default;
  /// The command starts at (p, v), the law's state with it.
  virtual void reset(const Eigen::Vector3d& p, const Eigen::Vector3d& v) = 0;
  /// One cycle: the reference, force (in.f_ext) and limits of `in`; `bounds` are the limits' values at step 1
  /// (the clipped law's box). Writes the command and the solver's diagnostics (zeros for IC).
  virtual Status update(const MpicInput& in, const ConstraintParameters& bounds, CartesianCommand& command,
                        SolverInfo& info) = 0;
  /// Controlled stop: the command braked toward rest within the acceleration limit, force and reference ignored;
  /// `sent` is the command that left the controller last cycle, `acceleration_limit` [m/s²].
  virtual Status brake(const CartesianCommand& sent, double acceleration_limit, CartesianCommand& command,
                       SolverInfo& info) = 0;
  /// Moves the law's state to (p, v) (what the arm or the joint limits allow).
  virtual void correct(const Eigen::Vector3d& p, const Eigen::Vector3d& v) = 0;
  /// New gains, reached over ramp_time [s] where the law ramps (the MPIC), else at once.
  virtual void setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& R, double ramp_time) = 0;
  /// The gains in force now (an impedance ramp's current ones).
  virtual const ImpedanceParameters& impedance() const = 0;
  /// The change of M and K one whole step of a running impedance ramp makes (false, zeros: none; the impedance laws
  /// take new gains at once, without a ramp).
  virtual bool rampStep(Eigen::Vector3d& dM, Eigen::Vector3d& dK) const {
    dM.setZero();
    dK.setZero();
    return false;
  }
  /// The share of a ramp's step the next updates take, in [0, 1] (Mpic::setRampPace); the impedance laws have none.
  virtual void setRampPace(double /*pace*/) {}
  /// The force the last update's plan predicted at its last step (MpicOutput::planned_f); the impedance laws predict
  /// none: `measured`, held.
  virtual Eigen::Vector3d predictedForce(const Eigen::Vector3d& measured) const { return measured; }
  /// The MPIC behind the stage, for inspection; nullptr for the impedance laws.
  virtual const Mpic* mpic() const { return nullptr; }
};

/// The stage of params.cartesian_law with the MPIC's constraint rows `constraints` (the limit composer's); throws
/// MpicError.
std::unique_ptr<CartesianStage> makeCartesianStage(const ControllerParameters& params,
                                                   const ConstraintParameters& constraints);

namespace detail {
/// v scaled down to norm `limit` when longer.
inline void clampNorm(Eigen::Vector3d& v, double limit) {
  if (v.norm() > limit) v *= limit / v.norm();
}
}  // namespace detail

/// The command clipped to `bounds`: the box and the half-spaces on p (the velocity into a bound it sits on
/// removed), the velocity box and the speed limit on v. What one would do without an MPC.
void clampToBounds(CartesianCommand& c, const ConstraintParameters& bounds);

}  // namespace mpic
