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

/// One half-space n·p_c <= d on the commanded position, imposed on prediction steps 1…Np.
struct HalfSpace {
  Eigen::Vector3d n{1.0, 0.0, 0.0};  //!< outward normal, base frame (any non-zero length) [-]
  double d = 0.0;                    //!< offset: n·p_c <= d [m · |n|]
};

/// Bounds on the predicted commanded state, steps 1…Np (spec §5). ±inf leaves an axis free.
struct ConstraintParameters {
  Eigen::Vector3d position_lower = Eigen::Vector3d::Constant(-kInf);  //!< p_c lower bound [m]
  Eigen::Vector3d position_upper = Eigen::Vector3d::Constant(kInf);   //!< p_c upper bound [m]
  Eigen::Vector3d velocity_lower = Eigen::Vector3d::Constant(-kInf);  //!< v_c lower bound [m/s]
  Eigen::Vector3d velocity_upper = Eigen::Vector3d::Constant(kInf);   //!< v_c upper bound [m/s]
  std::vector<HalfSpace> halfspaces;                                  //!< extra n·p_c <= d

  /// Number of QP rows per prediction step (finite axis bounds + half-spaces).
  int rowsPerStep() const;
  bool empty() const { return rowsPerStep() == 0; }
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
  ImpedanceParameters impedance;                    //!< the impedance model and its period
  int Np = 10;                                      //!< prediction horizon = control horizon [steps]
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
