#include "mpic/iso15066.hpp"

#include <cmath>

namespace mpic {

BodyRegionLimits isoBodyRegionLimits(BodyRegion region) {
  // ISO/TS 15066:2016, Annex A: quasi-static force limits (Table A.2), doubled for transient contact (A.3.3), and the
  // effective spring constants [N/mm] and masses [kg] of Table A.3.
  struct Row {
    double quasi_static, k_n_per_mm, mass;
  };
  static constexpr Row kTable[] = {
      {130, 150, 4.4},  // skull and forehead
      {65, 75, 4.4},    // face
      {150, 50, 1.2},   // neck
      {210, 35, 40},    // back and shoulders
      {140, 25, 40},    // chest
      {110, 10, 40},    // abdomen
      {180, 25, 40},    // pelvis
      {150, 30, 3},     // upper arms and elbow joints
      {160, 40, 2},     // lower arms and wrist joints
      {140, 75, 0.6},   // hands and fingers
      {220, 50, 75},    // thighs and knees
      {130, 60, 75},    // lower legs
  };
  const Row& r = kTable[static_cast<int>(region)];
  return {2.0 * r.quasi_static, 1e3 * r.k_n_per_mm, r.mass};
}

double pflSpeedLimit(const BodyRegionLimits& body, double robot_mass) {
  const double inv_mu = 1.0 / body.mass + (robot_mass > 0.0 ? 1.0 / robot_mass : kInf);
  return body.transient_force * std::sqrt(inv_mu / body.stiffness);  // F / √(μ k)
}

BodyRegionLimits PflParameters::limits() const {
  BodyRegionLimits b = isoBodyRegionLimits(region);
  if (transient_force > 0.0) b.transient_force = transient_force;
  if (stiffness > 0.0) b.stiffness = stiffness;
  if (body_mass > 0.0) b.mass = body_mass;
  return b;
}

double SsmParameters::speedLimit(double separation, double v_h, double a) const {
  // S >= v_h (T_r + v_r / a) + v_r T_r + v_r² / (2 a) + C + Z: the largest root v_r of
  // v_r² / (2 a) + v_r (T_r + v_h / a) − (S − C − Z − v_h T_r) = 0.
  const double room = separation - intrusion - uncertainty - v_h * reaction_time;
  if (!(room > 0.0)) return 0.0;
  if (!std::isfinite(a)) {
    const double b = reaction_time;
    return b > 0.0 ? room / b : kInf;
  }
  const double b = reaction_time + v_h / a;
  return a * (std::sqrt(b * b + 2.0 * room / a) - b);
}

}  // namespace mpic
