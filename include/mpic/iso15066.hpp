// ISO/TS 15066:2016 as functions and parameters: the body regions of Annex A, power and force limiting (5.5.5) and
// speed and separation monitoring (5.5.4). Pure: no state, no model; the limit composer applies them every cycle.
#pragma once

#include <Eigen/Core>
#include <string>

#include "mpic/fields.hpp"

namespace mpic {

/// Body regions of ISO/TS 15066:2016, Annex A (Tables A.2 and A.3), in the table's order.
#define MPIC_BODY_REGION(E)                                \
  E(SkullForehead, "skull_forehead", "skull and forehead") \
  E(Face, "face", "face")                                  \
  E(Neck, "neck", "neck")                                  \
  E(BackShoulders, "back_shoulders", "back and shoulders") \
  E(Chest, "chest", "chest")                               \
  E(Abdomen, "abdomen", "abdomen")                         \
  E(Pelvis, "pelvis", "pelvis")                            \
  E(UpperArm, "upper_arm", "upper arms and elbow joints")  \
  E(LowerArm, "lower_arm", "lower arms and wrist joints")  \
  E(Hand, "hand", "hands and fingers")                     \
  E(ThighKnee, "thigh_knee", "thighs and knees")           \
  E(LowerLeg, "lower_leg", "lower legs")
MPIC_ENUM(BodyRegion, MPIC_BODY_REGION)

/// One row of ISO/TS 15066:2016 Annex A: the permissible transient contact force (twice the quasi-static limit of
/// Table A.2), the effective spring constant and the effective mass of the body region (Table A.3).
struct BodyRegionLimits {
  double transient_force;  //!< F_T [N]
  double stiffness;        //!< k [N/m]
  double mass;             //!< m_H [kg]
};
/// The Annex's values for `region`.
BodyRegionLimits isoBodyRegionLimits(BodyRegion region);
/// v_max = F_T / √(μ k), μ = (1/m_H + 1/m_R)⁻¹ (ISO/TS 15066:2016, Annex A, Eq. A.6) [m/s].
double pflSpeedLimit(const BodyRegionLimits& body, double robot_mass);

/// Power and force limiting (ISO/TS 15066:2016, 5.5.5 and Annex A): the command's speed toward the body region is
/// limited to the relative speed at which a transient contact stays within the region's force limit, with the
/// arm's effective mass at the TCP along that direction, m_R(u) = 1 / (uᵀ J_v M(q)⁻¹ J_vᵀ u), from the model every
/// cycle (the payload the model carries included; the person taken at rest). direction = 0: every direction, the
/// worst one (the largest m_R: the smallest eigenvalue of J_v M⁻¹ J_vᵀ) as a limit on ‖v_c‖; else a velocity
/// half-space u·v_c <= v_max along the unit direction u. The table's values may be overridden one by one.
struct PflParameters {
#define MPIC_PFL_FIELDS(F)                                                                                        \
  F(bool, enabled, false, Range{}, "", "limit the command's speed toward the body region")                        \
  F(BodyRegion, region, BodyRegion::Hand, Range{}, "", "the body region contact is possible with (ISO/TS 15066)") \
  F(double, transient_force, 0.0, Range::atLeast(0), "N", "F_T; 0: the region's (2 × Table A.2)")                 \
  F(double, stiffness, 0.0, Range::atLeast(0), "N/m", "k; 0: the region's (Table A.3)")                           \
  F(double, body_mass, 0.0, Range::atLeast(0), "kg", "m_H; 0: the region's (Table A.3)")                          \
  F(Eigen::Vector3d, direction, Eigen::Vector3d::Zero(), Range::finite(), "",                                     \
    "approach direction toward the region, base frame (any length); 0: every direction")
  MPIC_FIELDS(PflParameters, MPIC_PFL_FIELDS)
  static constexpr const char* kDoc = "ISO/TS 15066 power and force limiting: the speed toward a body region.";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
  /// The region's limits with the overrides applied.
  BodyRegionLimits limits() const;
};

/// Speed and separation monitoring (ISO/TS 15066:2016, 5.5.4) against tracked points of people
/// (ControllerReference::human_points): the protective separation distance
/// S_p = v_h (T_r + T_s) + v_r T_r + S_s + C + Z (Eq. 1 of 5.5.4, with S_s = v_r² / (2 a) and T_s = v_r / a for a
/// stop at deceleration a) becomes the largest TCP speed v_r at which the measured separation S still satisfies
/// S >= S_p, and a keep-out plane tangent to a sphere around each point holds the command outside it (the plane
/// whose normal, among the facets of mpic.constraints.norm_facets, separates them best: so the QP's matrix stays
/// fixed, and the command keeps at worst keep_out / cos θ, θ the angle to the nearest facet normal).
struct SsmParameters {
#define MPIC_SSM_FIELDS(F)                                                                                          \
  F(int, points, 0, Range::closed(0, 32), "", "tracked points (columns of human_points); 0: off")                   \
  F(double, human_speed, 1.6, Range::atLeast(0), "m/s", "v_h where no velocity is given (ISO 13855 walking speed)") \
  F(double, reaction_time, 0.1, Range::atLeast(0), "s", "T_r: sensing, processing and reaction of the system")      \
  F(double, stop_deceleration, 0.0, Range::atLeast(0), "m/s²",                                                      \
    "a: the arm's deceleration in a stop; 0: mpic.constraints.acceleration_limit")                                  \
  F(double, intrusion, 0.0, Range::atLeast(0), "m", "C: how far a body part may reach past the tracked point")      \
  F(double, uncertainty, 0.02, Range::atLeast(0), "m", "Z_d + Z_r: position uncertainty of the person and the arm") \
  F(double, keep_out, 0.1, Range::atLeast(0), "m", "the command stays this far from each point")
  MPIC_FIELDS(SsmParameters, MPIC_SSM_FIELDS)
  static constexpr const char* kDoc = "ISO/TS 15066 speed and separation monitoring against tracked points.";
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
  /// The largest robot speed v_r with S_p(v_r) <= separation, for a person approaching at human_speed [m/s];
  /// `deceleration` is a (> 0).
  double speedLimit(double separation, double human_speed, double deceleration) const;
};

}  // namespace mpic
