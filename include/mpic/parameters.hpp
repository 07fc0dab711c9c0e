// Configuration of the impedance model and the MPIC: plain structs whose defaults are the
// experiment values of Wang et al. 2025, Sec. 5 (spec §8). Validated once, at configuration.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

namespace mpic {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// How the impedance state x = [p_c; v_c; f_ext] is advanced over one period Ts. The same model
/// predicts (MPIC) and integrates the command (spec §3), so a constraint proven on the prediction
/// holds on the command that is sent.
enum class Discretization {
  ZeroOrderHold,      //!< exact for a piecewise-constant a_c: p+ = p + Ts v + Ts²/2 a, v+ = v + Ts a
  ForwardEuler,       //!< the paper's prediction model (Eq. 7-8): p+ = p + Ts v, v+ = v + Ts a
  SemiImplicitEuler,  //!< the paper's command integrator (Eq. 6): v+ = v + Ts a, p+ = p + Ts v+
};

/// Translational impedance M (a_c - a_d) + D (v_c - v_d) + K (p_c - p_d) = f_ext (Eq. 5), diagonal.
struct ImpedanceParameters {
  Eigen::Vector3d M{5.0, 5.0, 5.0};                               //!< desired inertia per axis [kg]
  Eigen::Vector3d D{100.0, 100.0, 31.6};                          //!< desired damping per axis [N s/m]
  Eigen::Vector3d K{500.0, 500.0, 50.0};                          //!< desired stiffness per axis [N/m]
  double Ts = 0.002;                                              //!< sampling period of the impedance model [s]
  Discretization discretization = Discretization::ZeroOrderHold;  //!< predict + integrate model

  /// Throws MpicError naming the first invalid field; `prefix` is prepended to field names.
  void validate(const std::string& prefix = "impedance") const;
};

/// One half-space n·x <= d on the commanded position (or velocity), imposed on prediction steps 1…Np.
struct HalfSpace {
  Eigen::Vector3d n{1.0, 0.0, 0.0};  //!< outward normal, base frame (any non-zero length) [-]
  double d = 0.0;                    //!< offset: n·x <= d [m or m/s, · |n|]
};

/// Unit normals of a polytope inscribed in the unit ball, used for norm limits ‖x‖ <= r as the rows
/// n_i·x <= r·offset (spec §11): 6 (cube), 14 (cube + octahedron) or 26 (+ the 12 edge directions).
/// `offset` is 1 / (largest vertex norm of {n_i·x <= 1}), computed exactly, so the polytope lies inside the ball.
struct NormPolytope {
  std::vector<Eigen::Vector3d> normals;
  double offset = 1.0;
  explicit NormPolytope(int facets);
};

/// Bounds on the predicted commanded state (spec §5). ±inf leaves an axis free. Position and velocity
/// rows act on steps 1…Np, acceleration rows on the inputs of steps 0…Np−1.
struct ConstraintParameters {
  Eigen::Vector3d position_lower = Eigen::Vector3d::Constant(-kInf);  //!< p_c lower bound [m]
  Eigen::Vector3d position_upper = Eigen::Vector3d::Constant(kInf);   //!< p_c upper bound [m]
  Eigen::Vector3d velocity_lower = Eigen::Vector3d::Constant(-kInf);  //!< v_c lower bound [m/s]
  Eigen::Vector3d velocity_upper = Eigen::Vector3d::Constant(kInf);   //!< v_c upper bound [m/s]
  std::vector<HalfSpace> halfspaces;                                  //!< extra n·p_c <= d
  std::vector<HalfSpace> velocity_halfspaces;                         //!< extra n·v_c <= d
  /// ‖v_c‖ <= speed_limit (inscribed polytope); default: ISO 10218-1 reduced speed; inf = off [m/s]
  double speed_limit = 0.25;
  /// ‖a_c‖ <= acceleration_limit (inscribed polytope); inf = off [m/s²]
  double acceleration_limit = 10.0;
  int norm_facets = 14;  //!< facets of the polytopes for the two norm limits: 6, 14 or 26 [-]

  /// Number of QP rows per prediction step (finite axis bounds, half-spaces, norm-limit facets).
  int rowsPerStep() const;
  bool empty() const { return rowsPerStep() == 0; }
  /// Largest excess of a commanded state over every position and velocity bound, the norm limit on v
  /// included (0 when inside) [m or m/s]. The one definition used by the MPIC, the clamped law and the logs.
  double excess(const Eigen::Vector3d& p, const Eigen::Vector3d& v) const;
  /// Largest excess of p over the position bounds and half-spaces alone [m].
  double positionExcess(const Eigen::Vector3d& p) const;
  void validate(const std::string& prefix = "constraints") const;
};

/// QP solvers the MPIC can use; all solve the same condensed problem.
enum class QpBackend {
  qpOASES,     //!< online active set, hot-started with the constant Hessian kept factored
  Eiquadprog,  //!< Goldfarb-Idnani dual active set, inverse Cholesky factor supplied once
  ProxQP,      //!< proxsuite dense proximal augmented Lagrangian, warm-started
};

struct SolverParameters {
  QpBackend backend = QpBackend::qpOASES;  //!< which QP solver [-]
  int max_iterations = 1000;               //!< per solve: active-set changes or ProxQP iterations [-]
  double tolerance = 1e-10;                //!< ProxQP absolute tolerance on scaled rows [-]
  bool warm_start = true;                  //!< start from the previous cycle's solution [-]
  bool skip_when_inactive = true;          //!< skip the solver when the IC optimum violates nothing [-]
  bool soft_constraints = true;            //!< on an infeasible hard set, solve with exact-penalty slack [-]
  double soft_penalty = 1e6;               //!< L1 slack weight, relative to the largest eigenvalue of R [-]

  void validate(const std::string& prefix = "solver") const;
};

/// Everything an Mpic is configured from (spec §4-5).
struct MpicParameters {
  ImpedanceParameters impedance;  //!< the impedance model and its period
  int Np = 10;                    //!< prediction horizon = control horizon [steps]
  /// Weight of the residual of step k: residual_decay^k R, in (0, 1]; 1 weighs every step alike (the paper).
  /// The optimum is IC whenever nothing binds, whatever the value. With equal weights a force into a bound
  /// leaves a residual at the bound that the plan reduces by a running start: the command backs away from the
  /// bound, against the force, every cycle (0.45 mm under the paper's 20 N push; on a rigid surface a runaway
  /// to saturation). 0.95 removes it and leaves the Hessian as well conditioned as 1 does [-].
  double residual_decay = 0.95;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  //!< weight of the impedance residual [s^4/m^2]
  ConstraintParameters constraints;                 //!< bounds on the predicted command
  SolverParameters solver;                          //!< QP backend and its settings

  void validate() const;
};

const char* toString(Discretization d);
const char* toString(QpBackend b);
Discretization discretizationFromString(const std::string& s);
QpBackend qpBackendFromString(const std::string& s);

}  // namespace mpic
