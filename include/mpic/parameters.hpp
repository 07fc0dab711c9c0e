// Configuration of the impedance model and the MPIC: plain structs whose defaults are the experiment
// values of Wang et al. 2025, Sec. 5 (spec §8). Each struct's fields are one table (mpic/fields.hpp):
// F(type, name, default, range, unit, doc). Validated once, at configuration.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mpic/fields.hpp"

namespace mpic {

/// The paper's horizon (Sec. 5); the default of MpicParameters::Np and of the buffers sized by it [steps].
constexpr int kDefaultHorizon = 10;

/// How the impedance state x = [p_c; v_c; f_ext] is advanced over one period. The same model predicts
/// (MPIC) and integrates the command (spec §3), so a constraint proven on the prediction holds on the
/// command that is sent.
#define MPIC_DISCRETIZATION(E)                                                                             \
  E(ZeroOrderHold, "zoh", "exact for a piecewise-constant a_c: p+ = p + Ts v + Ts²/2 a, v+ = v + Ts a")    \
  E(ForwardEuler, "forward_euler", "the paper's prediction model (Eq. 7-8): p+ = p + Ts v, v+ = v + Ts a") \
  E(SemiImplicitEuler, "semi_implicit_euler", "the paper's command integrator (Eq. 6): v+ = v + Ts a, p+ = p + Ts v+")
MPIC_ENUM(Discretization, MPIC_DISCRETIZATION)

/// QP solvers the MPIC can use; all solve the same condensed problem.
#define MPIC_QP_BACKEND(E)                                                                               \
  E(qpOASES, "qpoases", "online active set, hot-started with the constant Hessian kept factored")        \
  E(Eiquadprog, "eiquadprog", "Goldfarb-Idnani dual active set, inverse Cholesky factor supplied once")  \
  E(Dual, "dual",                                                                                        \
    "the project's own dual active set: factors kept, hot-started from the last active set, structured " \
    "row products, interruptible")
MPIC_ENUM(QpBackend, MPIC_QP_BACKEND)

/// Translational impedance M (a_c - a_d) + D (v_c - v_d) + K (p_c - p_d) = f_ext (Eq. 5), diagonal. The ranges keep
/// K/M and D/M below 1e9: beyond them the condensed problem overflows (a stiffness of 1e302 N/m, set at run time,
/// gave a non-finite command).
struct ImpedanceParameters {
#define MPIC_IMPEDANCE_FIELDS(F)                                                                                      \
  F(Eigen::Vector3d, M, (Eigen::Vector3d(5.0, 5.0, 5.0)), Range::closed(1e-3, 1e6), "kg", "desired inertia per axis") \
  F(Eigen::Vector3d, D, (Eigen::Vector3d(100.0, 100.0, 31.6)), Range::openClosed(0, 1e6), "N s/m",                    \
    "desired damping per axis")                                                                                       \
  F(Eigen::Vector3d, K, (Eigen::Vector3d(500.0, 500.0, 50.0)), Range::openClosed(0, 1e6), "N/m",                      \
    "desired stiffness per axis")                                                                                     \
  F(Discretization, discretization, Discretization::ZeroOrderHold, Range{}, "",                                       \
    "the model that predicts and integrates")
  MPIC_FIELDS(ImpedanceParameters, MPIC_IMPEDANCE_FIELDS)
  static constexpr const char* kDoc = "M (a_c - a_d) + D (v_c - v_d) + K (p_c - p_d) = f_ext, diagonal (Eq. 5).";
  /// Throws MpicError naming the first invalid field; `prefix` is prepended to field names.
  void validate(const std::string& prefix = "") const {
    validateFields(*this, prefix);
  }
};

/// One half-space n·x <= d on the commanded position (or velocity), imposed on prediction steps 1…Np.
struct HalfSpace {
#define MPIC_HALFSPACE_FIELDS(F)                                                                              \
  F(Eigen::Vector3d, n, (Eigen::Vector3d(1.0, 0.0, 0.0)), Range::finite(), "", "outward normal (any length)") \
  F(double, d, 0.0, Range::finite(), "m or m/s, · |n|", "offset: n·x <= d")
  MPIC_FIELDS(HalfSpace, MPIC_HALFSPACE_FIELDS)
  static constexpr const char* kDoc = "n · x <= d on the commanded position or velocity, steps 1…Np.";
  void validate(const std::string& prefix = "") const;
};

/// Unit normals of a polytope inscribed in the unit ball, used for norm limits ‖x‖ <= r as the rows
/// n_i·x <= r·offset (spec §11): 6 (cube), 14 (cube + octahedron) or 26 (+ the 12 edge directions).
/// `offset` is 1 / (largest vertex norm of {n_i·x <= 1}), computed exactly, so the polytope lies inside the ball.
struct NormPolytope {
  std::vector<Eigen::Vector3d> normals;
  double offset = 1.0;
  explicit NormPolytope(int facets);
};

/// Bounds on the predicted commanded state (spec §5), base frame. ±inf leaves an axis free. Position and
/// velocity rows act on steps 1…Np, acceleration rows on the inputs of steps 0…Np−1.
struct ConstraintParameters {
#define MPIC_CONSTRAINT_FIELDS(F)                                                                                      \
  F(Eigen::Vector3d, position_lower, Eigen::Vector3d::Constant(-kInf), Range::unrestricted(), "m", "p_c lower bound")  \
  F(Eigen::Vector3d, position_upper, Eigen::Vector3d::Constant(kInf), Range::unrestricted(), "m", "p_c upper bound")   \
  F(Eigen::Vector3d, velocity_lower, Eigen::Vector3d::Constant(-kInf), Range::unrestricted(), "m/s",                   \
    "v_c lower bound")                                                                                                 \
  F(Eigen::Vector3d, velocity_upper, Eigen::Vector3d::Constant(kInf), Range::unrestricted(), "m/s", "v_c upper bound") \
  F(Eigen::Vector3d, force_limit, Eigen::Vector3d::Constant(kInf), Range::above(0).orInf(), "N",                       \
    "|f_k| <= this per axis on the contact force the environment model predicts (MpicInput::environment), steps "      \
    "1…Np: position rows whose levels follow the model (an axis with a finite one has them; free without contact)")    \
  F(std::vector<HalfSpace>, halfspaces, {}, Range{}, "m", "extra n·p_c <= d")                                          \
  F(std::vector<HalfSpace>, velocity_halfspaces, {}, Range{}, "m/s", "extra n·v_c <= d")                               \
  F(double, speed_limit, 0.25, Range::above(0).orInf(), "m/s",                                                         \
    "‖v_c‖ <= this (inscribed polytope); default: the reduced speed of ISO 10218-1")                                   \
  F(double, acceleration_limit, 10.0, Range::above(0).orInf(), "m/s²", "‖a_c‖ <= this (inscribed polytope)")           \
  F(int, norm_facets, 14, Range::closed(6, 26), "", "facets of the polytopes for the two norm limits: 6, 14 or 26")
  MPIC_FIELDS(ConstraintParameters, MPIC_CONSTRAINT_FIELDS)
  static constexpr const char* kDoc = "Bounds on the predicted commanded state, base frame; ±inf leaves an axis free.";

  /// Number of QP rows per prediction step (finite axis bounds, half-spaces, norm-limit facets).
  int rowsPerStep() const;
  bool empty() const {
    return rowsPerStep() == 0;
  }
  /// Largest excess of a commanded state over every position and velocity bound, the norm limit on v
  /// included (0 when inside) [m or m/s]. The one definition used by the MPIC, the clamped law and the logs.
  double excess(const Eigen::Vector3d& p, const Eigen::Vector3d& v) const;
  /// excess() with the half-spaces' 1/|n| given (one per half-space, in order; for a caller that keeps them).
  double excessWithInverseNorms(const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                const double* position_inverse_norms, const double* velocity_inverse_norms) const;
  /// Largest excess of p over the position bounds and half-spaces alone [m].
  double positionExcess(const Eigen::Vector3d& p) const;
  /// Largest excess of v over the velocity bounds, velocity half-spaces and the speed limit [m/s].
  double velocityExcess(const Eigen::Vector3d& v) const;
  void validate(const std::string& prefix = "") const;
};

struct SolverParameters {
#define MPIC_SOLVER_FIELDS(F)                                                                                      \
  F(QpBackend, backend, QpBackend::Dual, Range{}, "", "which QP solver")                                           \
  F(int, max_iterations, 1000, Range::atLeast(1), "",                                                              \
    "iteration budget of the hard QP (its per-axis solves together) and of the soft one: active-set changes")      \
  F(double, work_rate, 1e10, Range::above(0).orInf(), "1/s",                                                       \
    "work bound of one update's coupled and soft solves (the dual's): at most work_rate × period multiply-adds, " \
    "counted from the problem's sizes, not timed (the same on every machine); out of it, the fallback with "       \
    "status max_iterations, and the next update goes on from where the solve stopped (inf: none)")                 \
  F(double, time_budget_us, kInf, Range::above(0).orInf(), "µs",                                                   \
    "wall-time budget of one update's solves (qpoases and dual: the others cannot be interrupted); when it runs "  \
    "out, the previous plan shifted and completed by braking (every hard bound holds), status over_budget")        \
  F(double, time_budget_margin_us, 0.0, Range::atLeast(0), "µs",                                                   \
    "time kept back from time_budget_us for the machine's interruptions: one that comes after the solve's last "   \
    "check and lasts up to this long still leaves the update within the budget (0: none)")                         \
  F(bool, warm_start, true, Range{}, "", "start from the previous cycle's solution")                               \
  F(bool, skip_when_inactive, true, Range{}, "", "skip the solver when the IC optimum violates nothing")           \
  F(bool, split_axes, true, Range{}, "",                                                                           \
    "with a diagonal R, solve one QP per axis on its own bounds first (and half-spaces along that axis; the "      \
    "same answer, an active-set step about 1/9 of the work); the coupled QP when that plan breaks a row that "     \
    "couples the axes (half-space, norm limit), and at once after a cycle it decided with such a row active")      \
  F(int, interior_point_horizon, 50, Range::atLeast(0), "steps",                                                   \
    "from this Np on, the split axes are solved by the structured interior point (O(Np) per iteration, a nearly "  \
    "constant iteration count: the worst case near the median) after interior_point_after backend changes; "       \
    "an axis it does not solve (an infeasible one) goes to the backend; 0: never")                                 \
  F(int, interior_point_after, 8, Range::atLeast(0), "",                                                           \
    "the dual backend's active-set changes on an axis before the interior point takes it over and holds it (0: "   \
    "the interior point first, as with the other backends)")                                                       \
  F(int, interior_point_probe, 4, Range::atLeast(1), "cycles",                                                     \
    "how often the backend tries again (interior_point_after changes) on an axis the interior point holds")        \
  F(int, interior_point_first_horizon, 150, Range::atLeast(0), "steps",                                            \
    "from this Np on, the interior point first (interior_point_after unused: an active-set change costs O(Np²))")  \
  F(bool, soft_constraints, true, Range{}, "", "on an infeasible hard set, solve with exact-penalty slack")        \
  F(bool, soft_interior_point, true, Range{}, "",                                                                  \
    "solve the soft problem by the structured interior point (O(Np) per iteration, a nearly constant count), "     \
    "the dual active set where it does not converge; false: the dual active set alone")                            \
  F(double, soft_penalty, 1e6, Range::above(0), "", "L1 slack weight, relative to the largest eigenvalue of R")
  MPIC_FIELDS(SolverParameters, MPIC_SOLVER_FIELDS)
  static constexpr const char* kDoc = "QP backend and its settings.";
  void validate(const std::string& prefix = "") const;
};

/// Everything an Mpic is configured from (spec §4-5); the period is the controller's (Mpic's constructor).
struct MpicParameters {
  // residual_decay: with equal weights a force into a bound leaves a residual at the bound that the plan
  // reduces by a running start: the command backs away from the bound, against the force, every cycle
  // (0.45 mm under the paper's 20 N push; on a rigid surface a runaway to saturation). 0.95 removes it and
  // leaves the Hessian as well conditioned as 1 does. The optimum is IC whenever nothing binds, whatever it is.
#define MPIC_MPIC_FIELDS(F)                                                                                        \
  F(ImpedanceParameters, impedance, {}, Range{}, "", "the impedance model")                                        \
  F(int, Np, kDefaultHorizon, Range::closed(1, 200), "steps",                                                      \
    "prediction horizon = control horizon (the QP grows as (3 Np)²)")                                              \
  F(double, residual_decay, 0.95, Range::openClosed(0, 1), "",                                                     \
    "weight of step k's residual: residual_decay^k R; 1 weighs every step alike (the paper)")                      \
  F(Eigen::Matrix3d, R, Eigen::Matrix3d::Identity(), Range::finite(), "s⁴/m²", "weight of the impedance residual") \
  F(ConstraintParameters, constraints, {}, Range{}, "", "bounds on the predicted command")                         \
  F(SolverParameters, solver, {}, Range{}, "", "QP backend and its settings")
  MPIC_FIELDS(MpicParameters, MPIC_MPIC_FIELDS)
  static constexpr const char* kDoc = "Everything an Mpic is configured from; defaults are the paper's values.";
  void validate(const std::string& prefix = "") const;
};

}  // namespace mpic
