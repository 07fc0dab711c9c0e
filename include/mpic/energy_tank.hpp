// The energy tank: the controller passive at the human port by construction (spec §12; Ferraguti, Secchi, Fantuzzi,
// ICRA 2013 and IEEE T-RO 2015; docs/passivity.md). The tank's level is an energy balance measured each cycle, so
// every source of energy pays, whatever it is; the sources the controller may slow are slowed before they overdraw it.
#pragma once

#include <Eigen/Core>
#include <string>

#include "mpic/fields.hpp"
#include "mpic/impedance.hpp"
#include "mpic/mpic.hpp"
#include "mpic/robot_model.hpp"

namespace mpic {

/// The tank T, its level a balance kept each cycle: T(t) = T(0) + H(0) − H(t) + W(t) − what spilled over T_max, with
/// H = ½ ṽᵀ M ṽ + ½ x̃ᵀ K x̃ the impedance's storage (x̃ = p_c − p_r, ṽ = v_c − v_r against the reference it follows)
/// and W = ∫ f_extᵀ ṗ the work the environment did on the arm (the measured force, the measured TCP). So the balance
/// changes only by the port's work and by what the controller injects: dissipation (the damping, a bound that stops a
/// push) fills it, a stiffness raised while displaced, a reference dragged against the force, a command bent by a
/// moving bound drain it. While T ≥ T_min, W(t) ≥ −(H(0) + T(0)): the environment never gets out more than was stored.
/// Before each cycle the two changes the controller may slow are priced and paid within min(T − T_min, power_limit ·
/// period). First the reference's motion, axis by axis: the storage change of stepping the reference the law follows
/// toward the given one (under the law about −f_ext v_d · period, against a bound that holds the command the spring it
/// stretches). Then the impedance ramp's step, ½ x̃ᵀ ΔK x̃ + ½ ṽᵀ ΔM ṽ. What the tank cannot pay is refused in
/// proportion: the ramp stretches, and the reference waits on the axes that cost (it stays where the tank ran out and
/// is the given one again once the given one comes back to it, or catches up when paid, at most catch_up_speed faster
/// than the given one). Nothing jumps. What the tank does not govern — a bound that moves into the command, the arm's
/// tracking — is never refused (the bound is the stronger guarantee): below T_min it is counted as forced.
/// In a fault stop's active hold the balance goes on from the joints, W by the external torque as measured (the
/// trusted wrench's) or as the tracker's observer sees it, the hold's own storage not counted (conservative). There
/// the tank pays for the hold's one active element, the observer's rejection of the push: an integrator, it returns
/// a pushed arm against the push and, lagging the push's release, drives the arm on against what is left of it. Where
/// the tank runs low the tracker cancels less of what it observes, down to none at T_min, where the hold is the
/// tracker's spring and damper toward the held command: passive. Past a position bound it is never refused.
/// Under the MPIC only (the impedance laws take new gains at once).
struct EnergyTankParameters {
#define MPIC_TANK_FIELDS(F)                                                                                          \
  F(bool, enabled, true, Range{}, "",                                                                                \
    "keep the human port passive: price the impedance ramp and the reference's motion, refuse what the tank cannot " \
    "pay")                                                                                                           \
  F(double, initial, 0.5, Range::atLeast(0), "J", "the tank's energy at reset, T(0)")                                \
  F(double, minimum, 0.05, Range::atLeast(0), "J", "T_min: the tank pays nothing below it")                          \
  F(double, maximum, 1.0, Range::above(0), "J", "T_max: dissipation beyond it is not stored")                        \
  F(double, power_limit, 5.0, Range::above(0).orInf(), "W", "the most the ramp and the reference draw per second")   \
  F(double, catch_up_speed, 0.05, Range::above(0), "m/s",                                                            \
    "how much faster than the given reference a reference that waited may catch up, on each axis, when paid")
  MPIC_FIELDS(EnergyTankParameters, MPIC_TANK_FIELDS)
  static constexpr const char* kDoc =
      "The energy tank: what the controller may inject into the human port, paid for, refused when it cannot be.";
  /// Throws MpicError naming the field: minimum <= initial <= maximum, minimum < maximum.
  void validate(const std::string& prefix = "") const;
};

/// The tank this cycle (zeros, paces 1 while it is off).
struct EnergyTankInfo {
  double level = 0.0;       //!< T [J]
  double storage = 0.0;     //!< H of the command against the reference it follows [J]
  double port_work = 0.0;   //!< W since reset: the force's work on the TCP (in a fault hold: on the joints) [J]
  double ramp_delay = 0.0;  //!< since reset: how much longer the impedance ramps took, Σ (1 − ramp pace) period [s]
  double reference_delay = 0.0;  //!< since reset: how long the reference waited, Σ (1 − reference pace) period [s]
  double forced = 0.0;           //!< since reset: drained below T_min by what the tank does not govern [J]
  double ramp_pace = 1.0;        //!< the share of its step the impedance ramp took this cycle
  double reference_pace = 1.0;   //!< the share of its step the reference took this cycle, on its slowest axis
  double reference_lag = 0.0;    //!< how far the reference the law follows is behind the one given [m]
  double hold_rejection = 1.0;   //!< the share of its observed disturbance the fault hold's tracker cancelled
};

class EnergyTank {
 public:
  EnergyTank() = default;
  /// Throws MpicError naming the field. `Np`: the horizon (the reference's columns).
  EnergyTank(const EnergyTankParameters& params, double period, int Np);
  bool enabled() const { return params_.enabled; }
  void reset();
  /// Before the Cartesian stage: prices the ramp's step (dM, dK: Mpic::rampStep) and the reference's motion at the
  /// gains in force, from the command sent last cycle, sets info().ramp_pace and
  /// reference_pace, and where the reference waits, or has waited, rewrites in.p_d, v_d, a_d to the one the law
  /// follows (the given one is kept for restore()). Allocation-free.
  void govern(const CartesianCommand& last, const ImpedanceParameters& gains, const Eigen::Vector3d& dM,
              const Eigen::Vector3d& dK, MpicInput& in);
  /// After it: the balance, from the command sent, the gains in force, the measured TCP and force, and the reference
  /// the law followed (`in`, as govern left it). Then restores the given reference in `in`.
  void account(const CartesianCommand& command, const ImpedanceParameters& gains, const Eigen::Vector3d& p_tcp,
               const Eigen::Vector3d& f_ext, MpicInput& in);
  /// In a fault stop's active hold, before the tracker: the share of its observed disturbance (the push, the model's
  /// error) the tracker may cancel this cycle (info().hold_rejection): 1 while the tank holds T_min plus a band of 5 %
  /// of T_max − T_min, falling to 0 at T_min, where the hold is the tracker's spring and damper alone; 1 with the arm
  /// `past_bound` (the way back to a bound is never refused).
  double holdRejection(bool past_bound);
  /// After the tracker: the balance in the hold, the port's work ½ (τ + τ_last)ᵀ Δq from the joints, `tau_ext` the
  /// external joint torque as measured or estimated (the hold's storage not counted: info().storage is 0).
  void accountHold(const VectorJ& q, const VectorJ& tau_ext);
  /// Out of the active hold (a passive hold, a stage that failed): the hold's balance starts again at its next cycle.
  void leaveHold() { hold_started_ = false; }
  const EnergyTankInfo& info() const { return info_; }

 private:
  /// Rewrites in.p_d, v_d, a_d to the reference the law follows: from r at step 0, the given one's motion time-scaled
  /// by each axis' pace (the given one kept).
  void follow(const Eigen::Vector3d& r, const Eigen::Array3d& pace, MpicInput& in);
  /// The level within [T_min, T_max]: beyond T_max spilled, below T_min counted as forced.
  void settle();

  EnergyTankParameters params_;
  double period_ = kDefaultPeriod;
  EnergyTankInfo info_;
  Eigen::Vector3d r_ = Eigen::Vector3d::Zero(), vr_ = Eigen::Vector3d::Zero();  // the reference followed, step 0
  Eigen::Vector3d given_last_ = Eigen::Vector3d::Zero();                        // the given one's, last cycle
  Eigen::Vector3d p_last_ = Eigen::Vector3d::Zero(), f_last_ = Eigen::Vector3d::Zero();
  double storage_last_ = 0.0;
  bool started_ = false;       // a balance has a first sample
  bool followed_ = false;      // r_ holds the reference followed
  bool rewritten_ = false;     // this cycle's reference is the followed one, the given one in the buffers below
  bool hold_started_ = false;  // the fault hold's balance has a first sample
  VectorJ q_hold_last_, tau_hold_last_;
  Eigen::Matrix3Xd p_d_, v_d_, a_d_;
};

}  // namespace mpic
