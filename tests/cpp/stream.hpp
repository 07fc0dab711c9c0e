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

/// Two MPICs fed the same inputs and, after every cycle, the same state (follow()): each cycle they solve exactly the
/// same problem, so their answers can be compared cycle by cycle.
struct Lockstep {
  Lockstep(const mpic::MpicParameters& pa, const mpic::MpicParameters& pb)
      : a(pa), b(pb), a_out(a.makeOutput()), b_out(b.makeOutput()) {}
  void reset(const Eigen::Vector3d& p, const Eigen::Vector3d& v = Eigen::Vector3d::Zero()) {
    a.reset(p, v);
    b.reset(p, v);
  }
  void update(const mpic::MpicInput& in) {
    a.update(in, a_out);
    b.update(in, b_out);
  }
  /// Both go on from the command of `out` (a_out or b_out).
  void follow(const mpic::MpicOutput& out) {
    a.correct(out.command.p, out.command.v);
    b.correct(out.command.p, out.command.v);
  }
  mpic::Mpic a, b;
  mpic::MpicOutput a_out, b_out;
};

}  // namespace mpic_test
