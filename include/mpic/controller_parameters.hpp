// Everything a Controller is configured from, one struct a stage: the Cartesian law and the joint tracker chosen,
// each stage's parameters, the torque limits.
#pragma once

#include <Eigen/Core>
#include <string>

#include "mpic/adrc.hpp"
#include "mpic/contact_estimator.hpp"
#include "mpic/energy_tank.hpp"
#include "mpic/fields.hpp"
#include "mpic/iso15066.hpp"
#include "mpic/joint_map.hpp"
#include "mpic/joint_tracker.hpp"
#include "mpic/mpic.hpp"
#include "mpic/safety_parameters.hpp"
#include "mpic/tracking_margin.hpp"
#include "mpic/wrench_path.hpp"

namespace mpic {

/// How the Cartesian command p_c, v_c is produced from the wrench and the reference.
#define MPIC_CARTESIAN_LAW(E)                                                                        \
  E(Mpic, "mpic", "model predictive impedance control: bounds hold on the command (Sec. 3)")         \
  E(Impedance, "impedance", "plain impedance control (Eq. 6), the paper's baseline; bounds ignored") \
  E(ClampedImpedance, "clamped_impedance", "IC whose output is clipped to the bounds, what one would do without an MPC")
MPIC_ENUM(CartesianLaw, MPIC_CARTESIAN_LAW)

struct ControllerParameters {
#define MPIC_CONTROLLER_FIELDS(F)                                                                                  \
  F(double, period, kDefaultPeriod, Range::openClosed(0, 1), "s", "the control period: every stage runs on it")    \
  F(MpicParameters, mpic, {}, Range{}, "", "impedance, horizon, bounds, solver")                                   \
  F(CartesianLaw, cartesian_law, CartesianLaw::Mpic, Range{}, "", "MPIC, IC or clamped IC")                        \
  F(JointMapParameters, joint_map, {}, Range{}, "", "Cartesian → joint (Eq. 9)")                                   \
  F(JointTrackerType, joint_tracker, JointTrackerType::Adrc, Range{}, "", "ADRC or computed torque")               \
  F(AdrcParameters, adrc, {}, Range{}, "", "Eq. 10-13")                                                            \
  F(ComputedTorqueParameters, computed_torque, {}, Range{}, "", "Eq. 2-3")                                         \
  F(WrenchParameters, wrench, {}, Range{}, "", "sensor input path")                                                \
  F(SafetyParameters, safety, {}, Range{}, "", "limits below the command, sensor model, faults")                   \
  F(PflParameters, pfl, {}, Range{}, "", "ISO/TS 15066 power and force limiting")                                  \
  F(SsmParameters, ssm, {}, Range{}, "", "ISO/TS 15066 speed and separation monitoring")                           \
  F(TrackingMarginParameters, margin, {}, Range{}, "", "the bounds tightened by the arm's tracking error")         \
  F(ContactParameters, contact, {}, Range{}, "", "the contact's spring and damper in the MPIC's force prediction") \
  F(EnergyTankParameters, tank, {}, Range{}, "", "the energy tank: the human port kept passive")                   \
  F(Eigen::VectorXd, torque_limit, {}, Range::above(0), "N m",                                                     \
    "one per joint, or one for every joint; empty: the URDF's effort limits")                                      \
  F(double, torque_limit_scale, 1.0, Range::openClosed(0, 1), "", "applied to the torque limits")                  \
  F(double, torque_rate_limit, kInf, Range::above(0).orInf(), "N m/s",                                             \
    "|Δτ| per second on every joint between cycles (libfranka's: 1000), told to the tracker's observer; inf: off") \
  F(bool, robot_adds_gravity, false, Range{}, "",                                                                  \
    "the robot adds g(q) to the torque it is sent (Franka): the output leaves it out; the limits hold on both, "   \
    "the rate limit on the torque sent")
  MPIC_FIELDS(ControllerParameters, MPIC_CONTROLLER_FIELDS)
  static constexpr const char* kDoc = "Everything a Controller is configured from.";
  /// Throws MpicError naming the first invalid field.
  void validate(const std::string& prefix = "") const;
};

}  // namespace mpic
