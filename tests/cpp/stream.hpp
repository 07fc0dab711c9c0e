// The benchmark stream of the real-time issue, shared by the solver tests: a reference circling ±3 cm / ±2 cm
// past box bounds, a speed cap, a push that switches sign; many active rows at a long horizon.
#pragma once

#include <cmath>
#include <mpic/mpic.hpp>

namespace mpic_test {

/// The stream's bounds at horizon Np; `norm_limits` false turns the default speed and acceleration limits off.
inline mpic::MpicParameters streamParameters(int Np, bool norm_limits = true) {
  using V3 = Eigen::Vector3d;
  mpic::MpicParameters p;
  p.Np = Np;
  p.constraints.position_upper = V3(0.01, 0.01, mpic::kInf);
  p.constraints.position_lower = V3(-0.01, -0.01, -mpic::kInf);
  p.constraints.velocity_upper = V3(0.005, 0.05, 0.05);
  p.constraints.velocity_lower = V3(-0.005, -0.05, -0.05);
  if (!norm_limits) p.constraints.speed_limit = p.constraints.acceleration_limit = mpic::kInf;
  return p;
}

/// Cycle k's reference and force.
inline void streamInput(int k, double period, mpic::MpicInput& in) {
  using V3 = Eigen::Vector3d;
  const double t = k * period;
  in.holdReference(V3(0.03 * std::sin(t), 0.02 * std::cos(t), 0.0), V3(0.03 * std::cos(t), -0.02 * std::sin(t), 0.0),
                   V3::Zero());
  in.f_ext = V3(30.0 * (std::sin(0.5 * t) >= 0.0 ? 1.0 : -1.0), 10.0, 0.0);
}

}  // namespace mpic_test
