// MPIC: the impedance law as the cost of a condensed QP in Δu over Np steps, with hard bounds on
// the predicted commanded position and velocity (spec §4-5; Wang et al. 2025, Sec. 3).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <limits>
#include <memory>
#include <vector>

#include "mpic/impedance.hpp"
#include "mpic/parameters.hpp"
#include "mpic/status.hpp"

namespace mpic {

class AxisInteriorPoint;
class SoftInteriorPoint;
struct StepCost;

class QpSolver;
enum class QpOutcome;

/// This cycle's values of the constraint rows configured in MpicParameters::constraints (spec §5). The rows
/// themselves are fixed at configuration: an axis has a position (velocity) row where either configured bound
/// on it is finite, each configured half-space has one; a value for an axis without a row is ignored, so
/// configure a far finite bound for a wall that appears later. A field left empty (0 columns) keeps the
/// configured values. One column applies to every step; Np columns are a preview over the horizon, column k−1
/// for step k (a wall whose motion is known). Levels may be ±inf (that side is free this cycle). A field with
/// the wrong shape, a NaN, or a normal that is zero or not finite is rejected (status invalid_input) and its
/// previous values are kept. Sized once (assign), nothing allocates.
struct ConstraintValues {
  Eigen::Matrix3Xd position_lower;              //!< (3, 1 or Np) [m]
  Eigen::Matrix3Xd position_upper;              //!< (3, 1 or Np) [m]
  Eigen::Matrix3Xd velocity_lower;              //!< (3, 1 or Np) [m/s]
  Eigen::Matrix3Xd velocity_upper;              //!< (3, 1 or Np) [m/s]
  Eigen::Matrix3Xd halfspace_normals;           //!< (3, halfspaces): this cycle's n of each n·p_c <= d, every step
  Eigen::MatrixXd halfspace_offsets;            //!< (halfspaces, 1 or Np): d [m · |n|]
  Eigen::Matrix3Xd velocity_halfspace_normals;  //!< (3, velocity_halfspaces): n of each n·v_c <= d
  Eigen::MatrixXd velocity_halfspace_offsets;   //!< (velocity_halfspaces, 1 or Np): d [m/s · |n|]

  /// Sizes every field for `constraints` with `columns` (1 or Np) and fills it with the configured values.
  void assign(const ConstraintParameters& constraints, int columns = 1);
  /// Empties every field: the configured values apply.
  void clear();
  /// Writes the values of steps 1…count (count <= Np) into steps[0…count−1], starting from `configured` for the
  /// fields left empty; a rejected field leaves its entries of `steps` as they were and the result is false.
  /// `steps` must have the configured number of half-spaces. Only the columns that steps 1…count take are checked
  /// (a controller's view of step 1 does not scan the whole preview), and only the fields of `groups`. No allocation.
  bool applyTo(const ConstraintParameters& configured, int Np, ConstraintParameters* steps, int count,
               unsigned groups = kAllGroups) const;
  /// The groups of fields applyTo can be limited to (bits): each level, and each kind of half-space (its normals
  /// with its offsets).
  static constexpr unsigned kPositionLower = 1u, kPositionUpper = 2u, kVelocityLower = 4u, kVelocityUpper = 8u,
                            kHalfSpaces = 16u, kVelocityHalfSpaces = 32u, kAllGroups = 63u;
  static constexpr int kGroups = 6;
};

/// How far inside its level the plan keeps each constraint row at steps 1…Np: constraint tightening (robust MPC's
/// "tube"), e.g. by what the arm's tracking of the command can miss (TrackingMargin). An axis' margin tightens both of
/// its levels (never past their midpoint), a half-space's its offset along the unit normal; a velocity margin takes at
/// most half a level's distance from standstill (the command keeps moving toward a bound it may approach). Every entry
/// finite and
/// >= 0; a field left empty (0 columns) is no margin, one column applies to every step, Np columns are step by step.
/// A margin that changes over the horizon is a bound that moves: the terminal braking rows follow it (applyValues).
/// When the tightened hard problem is infeasible the update drops every margin and solves again before it turns to
/// the soft problem (SolverInfo::margin_dropped). Zero margins leave the problem exactly as without.
struct RowMargins {
  Eigen::Matrix3Xd position;            //!< (3, 1 or Np): each axis' position rows [m]
  Eigen::MatrixXd halfspaces;           //!< (halfspaces, 1 or Np): along each half-space's unit normal [m]
  Eigen::Matrix3Xd velocity;            //!< (3, 1 or Np): each axis' velocity rows [m/s]
  Eigen::MatrixXd velocity_halfspaces;  //!< (velocity_halfspaces, 1 or Np): along the unit normal [m/s]

  /// Sizes every field for `constraints` with `columns` (1 or Np), all zero.
  void assign(const ConstraintParameters& constraints, int columns);
  /// Empties every field: no margin.
  void clear();
};

namespace detail {
/// Shape of a per-cycle constraint field: 0 empty, 1 usable ((rows, 1 or Np), no NaN, finite entries sane; the
/// infinity that frees the side allowed, +inf for an upper level and −inf for a lower one), −1 rejected. The
/// entries are checked in the first `columns` columns only (all by default).
int constraintFieldShape(const Eigen::Ref<const Eigen::MatrixXd>& m, int rows, int Np, bool upper,
                         int columns = std::numeric_limits<int>::max());
/// Shape of half-space normals: 0 empty, 1 usable ((3, count), finite, sane, none zero), −1 rejected.
int normalsShape(const Eigen::Ref<const Eigen::MatrixXd>& n, int count);
}  // namespace detail

/// The environment the tool is in contact with, per axis (base frame): a spring and damper that the predicted force
/// follows over the horizon, f_{k+1} = f_k − K_e (p_{k+1} − p_k) − D_e (v_{k+1} − v_k) (spec §12), from the measured
/// force at step 0. Zero (the default): the force is held constant over the horizon, exactly the paper's MPIC. The
/// model enters the cost (each residual against its predicted force: the impedance's K + K_e and D + D_e on the plan's
/// state, the Hessian rebuilt when an axis' model moves by more than 1 %) and the force limit's rows
/// (ConstraintParameters::force_limit). The step-0 residual does not depend on the model, so an unconstrained plan is
/// the impedance law's on the measured force exactly. Stiffness and damping finite and in [0, 1e7]; else the input is
/// rejected (invalid_input) and the last model kept.
struct EnvironmentModel {
  Eigen::Vector3d stiffness = Eigen::Vector3d::Zero();  //!< K_e per axis [N/m]
  Eigen::Vector3d damping = Eigen::Vector3d::Zero();    //!< D_e per axis [N s/m]
};

/// One cycle's input. Column k of the reference is the reference at prediction step k (k = 0 is now).
struct MpicInput {
  Eigen::Vector3d f_ext = Eigen::Vector3d::Zero();  //!< external force, base frame [N]
  Eigen::Matrix3Xd p_d;                             //!< reference position over the horizon (3, Np) [m]
  Eigen::Matrix3Xd v_d;                             //!< reference velocity (3, Np) [m/s]
  Eigen::Matrix3Xd a_d;                             //!< reference acceleration (3, Np) [m/s²]
  /// This cycle's speed limit, if below constraints.speed_limit (which must be finite): ‖v_c‖ is brought
  /// under it as fast as the acceleration limit allows, never faster; below 0.1 mm/s: 0.1 mm/s (a standstill; at
  /// exactly 0 the active set degenerates); inf, NaN or above: the configured one [m/s]
  double speed_limit = kInf;
  /// This cycle's bound levels and half-spaces (default: the configured ones).
  ConstraintValues limits;
  /// How far inside those levels the plan keeps (default: none).
  RowMargins margins;
  /// The contact's spring and damper in the prediction (default: none, the force held constant).
  EnvironmentModel environment;

  explicit MpicInput(int Np = kDefaultHorizon);
  /// Fills every step with the same reference sample.
  void holdReference(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a);
};

/// Diagnostics of one update.
struct SolverInfo {
  int iterations = 0;          //!< solver iterations (active-set changes for qpOASES/eiquadprog)
  double work = 0.0;           //!< multiply-adds the dual's coupled and soft solves counted (solver.work_rate)
  double solve_time_us = 0.0;  //!< wall time of the whole update [µs]
  /// The update took longer than solver.time_budget_us: its command is the one decided, sent late (a backend that
  /// cannot be stopped within a step, qpOASES on a long coupled step, or a preempted process)
  bool over_time = false;
  bool solver_skipped = false;  //!< IC optimum was feasible; no QP solved
  bool used_soft = false;       //!< the exact-penalty problem was solved
  /// ... by the structured interior point (solver.soft_interior_point), not the dual active set
  bool soft_interior_point = false;
  /// The hard problem with the input's margins (MpicInput::margins) was infeasible: they were dropped and the
  /// problem solved again without them
  bool margin_dropped = false;
  bool split_axes = false;      //!< solved as one QP per axis (the rows that couple the axes held); see split_axes
  int interior_point_axes = 0;  //!< axes of the split solved by the structured interior point (interior_point_horizon)
  int active_constraints = 0;   //!< rows at their bound in the applied plan (tolerance 1e-9)
  double command_excess = 0.0;  //!< largest bound excess of the command sent (p_c, v_c) [m or m/s]
  double plan_excess = 0.0;     //!< largest bound excess over the predicted plan, steps 1…Np
  double residual_norm = 0.0;   //!< ‖r‖ of the applied plan: 0 when it is exactly IC [m/s²]
};

struct MpicOutput {
  CartesianCommand command;  //!< p_c, v_c after this cycle and the a_c that produced them
  Status status = Status::NotReset;
  SolverInfo info;
  Eigen::Matrix3Xd planned_p;  //!< predicted p_c at steps 1…Np (3, Np) [m]
  Eigen::Matrix3Xd planned_v;  //!< predicted v_c at steps 1…Np (3, Np) [m/s]
  Eigen::Matrix3Xd planned_a;  //!< planned a_c at steps 0…Np-1 (3, Np) [m/s²]
  Eigen::Matrix3Xd planned_f;  //!< predicted external force at steps 1…Np (3, Np): f_ext held without a model [N]

  explicit MpicOutput(int Np = kDefaultHorizon);
};

/// The model predictive impedance controller. Sizes, the Hessian and its factorisation and the
/// constraint matrix are fixed at construction; update() fills only the linear term and the bounds,
/// allocates nothing and never throws.
class Mpic {
 public:
  /// Validates (throws MpicError); `period` is the control period the impedance model is discretized with [s].
  explicit Mpic(const MpicParameters& params, double period = kDefaultPeriod);
  double period() const { return model_.period(); }
  ~Mpic();
  Mpic(const Mpic&) = delete;
  Mpic& operator=(const Mpic&) = delete;

  /// Starts from a commanded state, normally the measured TCP; a_prev is u_{-1} (Eq. 23). Returns the
  /// start's excess over the bounds (ConstraintParameters::excess; 0 inside) [m or m/s]: a start outside is
  /// accepted, and the command returns inside within the speed and acceleration limits (status solved_soft
  /// until it is inside).
  double reset(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c = Eigen::Vector3d::Zero(),
               const Eigen::Vector3d& a_prev = Eigen::Vector3d::Zero());
  Status update(const MpicInput& in, MpicOutput& out);
  /// Replaces the commanded state by one the arm can follow (the joint layer's feedback): the next cycle
  /// plans from it, so nothing winds up. Real-time safe.
  void correct(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c);
  /// One cycle of the controlled stop: the MPIC with no force and, as reference, braking along −v_c at the
  /// acceleration limit; so it brakes that hard where the bounds allow, and never across one. At rest it holds.
  /// `limits`: this cycle's constraint values (nullptr: those of the last update stay). Real-time safe.
  Status brake(MpicOutput& out, const ConstraintValues* limits = nullptr);
  /// New impedance gains M, D, K and residual weight R, reached linearly over `ramp_time` [s] (0: from the next
  /// update). The command's state p_c, v_c carries over, so nothing jumps; a_c stays within the acceleration
  /// limit. The Hessian, its factor and the residual map are rebuilt in place in each update of the ramp
  /// (allocation-free; the QP backends refactor). The discretization cannot change. Throws MpicError naming the
  /// field for an invalid value; otherwise real-time safe.
  void setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& R, double ramp_time = 0.0);
  void setImpedance(const ImpedanceParameters& impedance, double ramp_time = 0.0) {
    setImpedance(impedance, params_.R, ramp_time);
  }
  /// The share of a ramp's step each later update takes, in [0, 1] (default 1: the ramp as set; 0: it waits; NaN: 0):
  /// a ramp that stretches (the energy tank's, EnergyTank). Real-time safe.
  void setRampPace(double pace) { ramp_pace_ = pace >= 0.0 ? std::min(pace, 1.0) : 0.0; }
  /// The change of M and K one whole step of the running ramp makes (false, zeros: none running).
  bool rampStep(Eigen::Vector3d& dM, Eigen::Vector3d& dK) const;
  /// The bound levels and half-spaces of step k = 1…Np as applied in the last update.
  const ConstraintParameters& constraintsAt(int k) const { return steps_[k - 1]; }

  const MpicParameters& parameters() const { return params_; }
  const ImpedanceModel& model() const { return model_; }
  const CartesianCommand& command() const { return state_; }
  int horizon() const { return params_.Np; }
  MpicInput makeInput() const { return MpicInput(params_.Np); }
  MpicOutput makeOutput() const { return MpicOutput(params_.Np); }

  // The condensed QP, for inspection and cross-checks: min ½ Δuᵀ H Δu + gᵀ Δu, lower <= A Δu <= upper.
  // Rows of A are scaled to unit norm; g and the bounds are those of the last update.
  const Eigen::MatrixXd& hessian() const { return H_; }
  const Eigen::VectorXd& gradient() const { return g_; }
  const Eigen::MatrixXd& constraintMatrix() const { return A_; }
  const Eigen::VectorXd& constraintLower() const {
    completeOffsets();
    return lbA_;
  }
  const Eigen::VectorXd& constraintUpper() const {
    completeOffsets();
    return ubA_;
  }
  /// Residual map r = T Δu + r0 of the last update (Sec. 3.1).
  const Eigen::MatrixXd& residualMatrix() const { return T_; }
  const Eigen::VectorXd& residualOffset() const { return r0_; }
  /// The soft problem as its last solve saw it (solver.soft_constraints; empty without): z = [Δu; s], one slack per
  /// position row, min ½ zᵀ Hs z + gsᵀ z s.t. lower <= z <= upper, lowerA <= As z <= upperA (mpic_soft.cpp).
  const Eigen::MatrixXd& softHessian() const { return Hs_; }
  const Eigen::VectorXd& softGradient() const { return soft_g_; }
  const Eigen::MatrixXd& softConstraintMatrix() const { return As_; }
  const Eigen::VectorXd& softLower() const { return soft_lb_; }
  const Eigen::VectorXd& softUpper() const { return soft_ub_; }
  const Eigen::VectorXd& softConstraintLower() const { return soft_lbA_; }
  const Eigen::VectorXd& softConstraintUpper() const { return soft_ubA_; }

 private:
  friend struct MpicRowsProbe;  // tests/cpp/test_dual.cpp: the structured row products against A
  enum class RowKind { Position, Velocity, Acceleration };
  // Where a row's values come from: an axis bound or half-space `index` (set every cycle from the input), the
  // speed polytope (hi set every cycle from the speed limit) or the acceleration polytope (fixed).
  enum class Origin { AxisPosition, HalfSpace, AxisVelocity, VelocityHalfSpace, Speed, Acceleration };
  struct Row {          // one constraint row of the prediction and its limits
    int step;           // prediction step k = 1…Np (acceleration rows: the input u_{k−1})
    RowKind kind;       // Position: w·(p_k + cv v_k); Velocity: w·v_k; Acceleration: w·u_{k−1}
    Eigen::Vector3d w;  // row direction
    double cv;          // velocity coefficient of a position row (terminal braking rows) [s]
    double scale;       // 1/‖row of A‖
    Origin origin;
    int index;  // axis or half-space number
    bool onAxis() const { return origin == Origin::AxisPosition || origin == Origin::AxisVelocity; }  // one axis
    // The one axis the row reads (-1: more than one): an axis row's, or a half-space's whose direction at
    // configuration has one non-zero component (a wall x <= c written as a half-space, PFL along an axis), in that
    // axis' own QP (the split) with its component lane_w. lane_now: the same while the direction is the one the
    // axis' QP was built with (lane_dir), else -1 (the row is free in that QP, and couples the axes meanwhile).
    int lane = -1, lane_now = -1;
    double lane_w = 0.0;
    Eigen::Vector3d lane_dir = Eigen::Vector3d::Zero();
  };

  /// The seconds a solve has left of the update's time budget (mpic_internal.hpp).
  struct SolveClock;
  // Configuration (mpic_condensed.cpp, mpic_rows.cpp, mpic_soft.cpp): the whole problem, then its parts in order.
  void buildCondensedProblem();
  void buildPrediction();    // T, H (buildResidualMap) and the prediction matrices Ap_, Av_, cp_u_
  void collectRows();        // rows_ and their configured limits, step-major
  void indexRows();          // A's rows, where each step's groups begin, the rows' axes, the polytopes' scales
  void buildLevelRecords();  // steps_ and applyValues' records of the last values
  void buildSoftProblem();   // Hs_, As_ and the soft backend (solver.soft_constraints)
  // One update (mpic.cpp): the inputs, then the solves in turn, else the fallback.
  /// The force and the reference (false: one rejected, the last kept), a ramp step, this cycle's limit values.
  bool takeInputs(const MpicInput& in);
  /// The split axes, the coupled QP, the soft problem in turn; use_plan false when none gave a plan.
  Status solveConstrained(SolveClock& clock, MpicOutput& out, bool& use_plan);
  /// The split axes, then (unless they decided) the coupled QP: the hard problem's outcome, its plan in du_.
  QpOutcome solveHard(SolveClock& clock, MpicOutput& out);
  Status solveSoft(SolveClock& clock, MpicOutput& out, bool& use_plan);
  /// The soft problem by its structured interior point (soft_ipm.hpp); false where it did not solve it (the dual
  /// active set then does).
  bool solveSoftInteriorPoint(SolveClock& clock, MpicOutput& out, int max_iterations);
  /// The last plan shifted by a step and completed by braking (or braking alone), applied.
  void fallbackPlan(MpicOutput& out);
  /// Row r's levels (and direction) from its step's values; true if its row of A changed.
  bool rewriteRow(int r);
  /// The backends' A (and the soft problem's) after rows changed direction.
  void refreshRowMatrices();
  /// H from T's structure: the ramp's per-cycle rebuild (buildResidualMap(true)).
  void buildStructuredHessian();
  /// T, w, TtR and H of the current impedance and R, in place (no allocation after the first call).
  void buildResidualMap(bool structured = false);  // structured: H from T's structure (the ramp's per-cycle rebuild)
  void buildHessianRoot();  // Hroot_ = T⁻¹ L̄⁻ᵀ, a square root of H⁻¹ (a ramp's backends)
  /// Row r of A from its direction, scaled to unit norm.
  void setMatrixRow(int r);
  /// This cycle's levels and half-spaces into steps_, the margins into margins_ (nullptr: those applied stay), and
  /// both into the rows; false if a field was rejected.
  bool applyValues(const ConstraintValues& values, const RowMargins* margins);
  /// The margins into margins_ (a rejected field: zero); the row groups (level_rows_) whose margins changed, as bits.
  unsigned applyMargins(const RowMargins& margins);
  /// The tightened hard problem was infeasible: the rows without their margins (their bounds rewritten); false if
  /// there was no margin to drop.
  bool dropMargins();
  /// Row r's margin at its step (0 without), and at the step before.
  double rowMargin(const Row& row, int step) const;
  /// One step of a running impedance ramp (rebuilds the problem's matrices).
  void stepImpedanceRamp();
  /// H, its factor or root and the axes' and the soft problem's Hessians from this impedance and environment model.
  void refreshHessian();
  /// The environment model of the input: the model in use replaced where it moved by more than 1 % (true: the cost
  /// changed, refreshHessian due), and this cycle's contact-force levels; false in `valid` if it was rejected.
  bool applyEnvironment(const EnvironmentModel& env, bool& valid);
  void fillLinearTerms(double speed_limit);
  void fillSoftBounds();
  /// `predicted`: the last predict() was of du (planIsFeasible), so its prediction and row values are reused.
  void applyPlan(const Eigen::VectorXd& du, MpicOutput& out, bool predicted = false);
  void updateInverseNorms();  // of steps_' half-spaces
  /// Predicted p_k, v_k (k = 1…Np) and u_k (k = 0…Np−1) of a plan into pred_p_, pred_v_, pred_u_ (and pred_z_),
  /// and every row's value on it into values_.
  void predict(const Eigen::VectorXd& du);
  /// Which rows rowValues computes: all; not the polytope rows of the steps it finds clear (clear_); none of the
  /// polytope rows.
  enum class RowSet { All, SkipClear, NotPolytope };
  /// Every row's physical value from the predicted [p_k; v_k; u_{k−1}] of each step (column k−1 of z), of `set`.
  void rowValues(const Eigen::Matrix<double, 9, Eigen::Dynamic>& z, Eigen::VectorXd& out, RowSet set) const;
  /// The polytope rows' offsets, lbA_ and ubA_ of this cycle, which fillLinearTerms leaves to a solve that needs them
  /// (the coupled and the soft problem, and the inspection accessors).
  void completeOffsets() const;
  /// lbA_, ubA_ of rows begin…end−1 from their levels and offsets.
  void rowBounds(int begin, int end) const;
  /// Every row within `tolerance` [m, m/s or m/s²] of its bounds (predict, then checkRows).
  /// `until_infeasible`: check_ only as far as the first step with a row out of bounds (see checkRows).
  bool planIsFeasible(const Eigen::VectorXd& du, double tolerance, bool until_infeasible = false);
  /// check_ of the last predict(): see RowCheck. `until_infeasible`: stop after the first step with a row out of
  /// its bounds (feasible is then false and the rest of check_ partial).
  void checkRows(double tolerance, bool until_infeasible = false);
  /// row_z_'s first `steps` columns: the prediction (p_k, v_k, u_{k−1}) of du alone, from a zero start.
  void predictZeroStart(const Eigen::Ref<const Eigen::VectorXd>& du, int steps) const;
  /// A du from the prediction of du alone (zero start), O(Np + m) instead of O(m n): the dual backend's rows.
  void multiplyRows(const Eigen::Ref<const Eigen::VectorXd>& du, Eigen::VectorXd& out) const;
  /// The same for the `count` rows in `rows` only (ascending), the other entries of out as they are.
  void multiplySomeRows(const Eigen::VectorXd& du, const int* rows, int count, Eigen::VectorXd& out) const;
  // The residual map's products by recursions over the horizon (O(n), equal to T_, T_⁻¹, T_ᵀ to rounding):
  template <typename In, typename Out>
  void residualTimes(const In& du, Out&& out) const;                        // out = T du
  void residualSolve(const Eigen::VectorXd& r, Eigen::VectorXd& du) const;  // T du = r
  template <typename Out>
  void residualTransposeTimes(const Eigen::VectorXd& y, Out&& out) const;  // out = Tᵀ y
  void weightResidual(Eigen::VectorXd& r) const;                           // r ← R̄ r
  /// Hx.head(n) = H x = Tᵀ R̄ T x.
  void hessianTimes(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::VectorXd& Hx) const;
  class RowOperator;
  class AxisOperator;
  /// One axis' own QP (solver.split_axes): its Np inputs and its axis rows, the sub-matrices of H and A.
  struct AxisProblem {
    int axis = 0;
    std::vector<int> rows;         // its rows of the full problem, in order
    std::vector<int> row_step;     // their steps k, and their values' coefficients of p_k and v_k
    Eigen::VectorXd row_p, row_v;  // (multiplyAxisRows)
    Eigen::MatrixXd H, A, root;    // root: Hroot_'s lane, a square root of H⁻¹ while R is diagonal (a ramp)
    Eigen::VectorXd g, lb, ub, lbA, ubA, x;
    std::unique_ptr<AxisOperator> op;
    std::unique_ptr<QpSolver> solver;
    Eigen::VectorXd r0;                      // its lane of the residual offsets (the interior point's input)
    std::unique_ptr<AxisInteriorPoint> ipm;  // solver.interior_point_horizon reached
    int held = 0;  // cycles since the interior point took the axis or the backend last tried (0: the backend's)
    AxisProblem();
    AxisProblem(AxisProblem&&) noexcept;
    ~AxisProblem();
  };
  void buildAxisProblems();
  /// The per-axis sub-Hessians from H_, and whether H is block diagonal by axis (R diagonal).
  void updateAxisHessians();
  /// Every axis' own QP, the solutions (IC on an axis without rows) into du_; the first outcome that is not
  /// Solved, else Solved, within what `clock` leaves; `interior_point_axes` counts
  /// the axes the interior point solved.
  /// `ic_values`: values_ hold the IC plan's rows (the skip check ran), so an axis whose rows IC meets is not
  /// solved.
  /// The IC plan's values (values_) meet every row the axis owns now.
  bool icMeetsAxis(const AxisProblem& ax) const;
  /// The axis' gradient and row bounds from the full problem's (a row turned away from the axis free).
  void loadAxis(AxisProblem& ax) const;
  QpOutcome solveAxes(const SolveClock& clock, int& iterations, int& interior_point_axes, bool ic_values);
  /// Row values of axis i's rows for its inputs x (its lane of Δu), scaled as A's: O(Np + rows).
  void multiplyAxisRows(const AxisProblem& ax, const Eigen::VectorXd& x, Eigen::VectorXd& out) const;
  /// Axis i's block of H times x, by the structured product on the full lanes.
  void axisHessianTimes(int axis, const Eigen::VectorXd& x, Eigen::VectorXd& Hx) const;

  MpicParameters params_;
  ImpedanceModel model_;
  int n_;  // 3 Np decision variables
  int m_;  // constraint rows

  std::vector<Row> rows_;
  std::vector<int> soft_rows_;                 // rows that get a slack in the soft problem (position, half-space)
  std::vector<ConstraintParameters> steps_;    // the levels and half-spaces of steps 1…Np this cycle
  Eigen::MatrixXd inv_norm_p_, inv_norm_v_;    // 1/|n| of their (velocity) half-spaces (count, Np)
  Eigen::MatrixXd T_, TtR_, H_, A_, Ap_, Av_;  // Ap_, Av_: p_k, v_k of Δu per axis (Np, Np)
  Eigen::MatrixXd Hroot_;                      // buildHessianRoot (an impedance ramp)
  Eigen::VectorXd decay_pow_;                  // residual_decay^k, k < Np
  Eigen::VectorXd root_col_;                   // its first columns (T⁻¹'s, per axis)
  Eigen::MatrixXd Rbar_, Hs_, As_, Ht_;        // Rbar_: step weights; Hs_, As_: the soft problem
  Eigen::Matrix3Xd Rblk_;  // R̄'s diagonal blocks side by side (3 × 3Np): what the per-cycle products read
  Eigen::VectorXd cp_u_;   // p_k offset coefficient on u_{-1}, per step (Np)
  Eigen::VectorXd w_;      // G 1: residual coefficient of u_{-1} per step (per axis, 3 Np)
  // (K + K_e)/M, (D + D_e)/M per axis: the plan's state coefficients in the residual (the reference's are K/M, D/M)
  Eigen::Array3d kappa_ = Eigen::Array3d::Zero(), delta_ = Eigen::Array3d::Zero();
  // The environment model in use (EnvironmentModel), and this cycle's contact-force levels on p_c per axis, the whole
  // way to the limit (±inf: free); forceLevel gives each step's.
  Eigen::Vector3d env_k_ = Eigen::Vector3d::Zero(), env_d_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_lo_ = Eigen::Vector3d::Constant(-kInf), force_hi_ = Eigen::Vector3d::Constant(kInf);
  /// The contact-force level of axis i at step k (upper or lower): the share min(k / 20, 1/2) of the way from p_0 to
  /// the level of the limit (back from beyond it min(k / 4, 1/2)). A force beyond the limit now need not be back within
  /// it at step 1 (the hard problem would be infeasible, the soft one brake at the acceleration limit and chatter),
  /// only as fast as braking at 90 % of the acceleration limit from p_0, v_0 brings it back.
  double forceLevel(int i, int step, bool upper) const;
  bool force_moved_ = false;        // a contact-force level is set, or was last cycle: the position rows to rewrite
  mutable Eigen::VectorXd hess_r_;  // hessianTimes' T x
  Eigen::VectorXd g_, r0_, du_, resid_, free_lb_, free_ub_;
  mutable Eigen::VectorXd lbA_, ubA_, offset_;  // the polytope rows' completed on demand (completeOffsets)
  mutable bool offsets_complete_ = true;
  Eigen::Matrix<double, 9, Eigen::Dynamic> free_z_;  // the free response (Δu = 0) of this cycle, as pred_z_
  Eigen::Matrix3Xd pred_p_, pred_v_, pred_u_;
  double brake_accel_ = kInf;  // deceleration every acceleration row admits in any direction [m/s²]
  double speed_offset_ = 1.0;  // facet distance of the speed polytope per m/s of limit
  Eigen::VectorXd soft_g_, soft_lb_, soft_ub_, soft_lbA_, soft_ubA_, soft_x_;
  Eigen::Matrix3Xd plan_u_;  // applied plan of absolute inputs, for the fallback
  int plan_valid_steps_ = 0;

  // Row r's physical value on its step's prediction: dir_(r)·(p + cv_(r) v), dir_(r)·v or dir_(r)·u by its kind (A's
  // row is that times scale_(r)); step_begin_[3(k−1) + kind] is the first row of that kind at step k.
  Eigen::Matrix<double, Eigen::Dynamic, 3> dir_;
  Eigen::VectorXd cv_, scale_, values_;
  std::vector<int> row_z_at_;        // where row r's vector (p_k, v_k or u_{k−1}) starts in a 9 × Np prediction
  Eigen::VectorXd row_lo_, row_hi_;  // each row's physical limits this cycle [m], [m/s] or [m/s²], ±inf allowed
  std::vector<int> step_begin_;
  // The norm polytopes' rows of each step: speed_facets_ rows closing its velocity group, accel_facets_ its
  // acceleration group (0 without that limit); their least scale per step; clear_[2(k−1)], clear_[2(k−1) + 1]: the
  // last predict() left step k's speed, acceleration rows uncomputed.
  int speed_facets_ = 0, accel_facets_ = 0;
  Eigen::VectorXd speed_scale_, accel_scale_;
  mutable std::vector<char> clear_;
  /// What checkRows found on the last predict(): every row within its tolerance (feasible) and within
  /// kActiveTolerance per unit row (holds), whether a row that couples the axes is active, how many rows are.
  struct RowCheck {
    bool feasible = true, holds = true, coupled_active = false;
    int active = 0;
  };
  RowCheck check_;
  Eigen::Matrix<double, 9, Eigen::Dynamic> pred_z_;
  mutable Eigen::Matrix<double, 9, Eigen::Dynamic> row_z_;  // multiplyRows' prediction
  std::unique_ptr<RowOperator> row_operator_, soft_operator_;
  mutable Eigen::VectorXd soft_Ax_;  // the soft operator's A Δu
  std::unique_ptr<QpSolver> hard_, soft_;
  // solver.soft_interior_point: the soft problem's structured interior point, and its rows' bounds, its
  // solution's increments and slacks.
  std::unique_ptr<SoftInteriorPoint> soft_ipm_;
  Eigen::VectorXd ipm_lo_, ipm_hi_, ipm_du_, ipm_slack_;
  std::vector<AxisProblem> axes_;        // solver.split_axes: the axes that have rows
  bool separable_ = false;               // H is block diagonal by axis now (R diagonal)
  bool skip_split_ = false;              // the last plan was the coupled QP's, a coupled row active
  Eigen::VectorXd ic_;                   // this cycle's unconstrained optimum (IC)
  mutable Eigen::VectorXd axis_r_;       // axisHessianTimes' weighted residual (Np)
  MpicInput brake_in_;                   // the stop's reference, sized once
  std::unique_ptr<StepCost> tail_cost_;  // the update's work after its last solve (time budget's reserve)

  CartesianCommand state_;
  Eigen::Vector3d last_f_;
  Eigen::Matrix3Xd last_pd_, last_vd_, last_ad_;
  bool reset_ = false;
  long updates_ = 0;          // update() calls
  double work_limit_ = kInf;  // solver.work_rate × period: multiply-adds of one update's coupled and soft solves
  long soft_kept_at_ = -2;    // the last update whose soft solve left a working set to go on from
  long soft_ipm_at_ = -2;     // the last update whose soft problem the interior point solved
  long soft_dual_at_ = -2;    // the last update whose soft problem the dual active set solved
  double lambda_max_R_ = 1.0;
  bool hessian_couples_ = true;  // H_ may have non-zero blocks between two axes (R is not diagonal or was not)
  Eigen::Matrix3d lambda_R_ = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());  // its R
  // A running impedance change: from ramp_from_ to ramp_to_ in ramp_cycles_ steps, ramp_done_ so far (a share per
  // update: ramp_pace_).
  ImpedanceParameters ramp_from_, ramp_to_;
  Eigen::Matrix3d ramp_R_from_, ramp_R_to_;
  int ramp_cycles_ = 0;
  double ramp_done_ = 0.0, ramp_pace_ = 1.0;
  // One field of the constraint values applyValues applied last, in storage sized at construction for its largest
  // shape (a field too large for it is not kept: the next call is applied in full).
  struct AppliedField {
    Eigen::VectorXd data;
    Eigen::Index rows = -1, cols = -1;  // -1: nothing kept
    template <typename M>
    bool equals(const M& m) const {
      return rows == m.rows() && cols == m.cols() && std::equal(m.data(), m.data() + m.size(), data.data());
    }
    template <typename M>
    void keep(const M& m) {
      const bool fits = m.size() <= data.size();
      if (fits) std::copy(m.data(), m.data() + m.size(), data.data());
      rows = fits ? m.rows() : -1;
      cols = fits ? m.cols() : -1;
    }
  };
  std::array<AppliedField, 8> applied_;  // ConstraintValues' fields in their order
  // What applyTo returned for each group of fields (ConstraintValues::kPositionLower…) when it was last applied, and
  // the rows each group sets: the axis position rows (both levels), the axis velocity rows, the half-spaces', the
  // velocity half-spaces'.
  std::array<bool, ConstraintValues::kGroups> group_valid_{};
  std::array<std::vector<int>, 4> level_rows_;
  // The margins of steps 1…Np (MpicInput::margins) as applied, sized at construction (zero: none), whether they
  // apply this cycle (dropMargins), and applyMargins' record of the last input (RowMargins' fields in order).
  RowMargins margins_;
  bool margins_on_ = true;
  std::array<bool, 4> margins_valid_{true, true, true, true};
  std::array<AppliedField, 4> applied_margins_;
  bool braking_ = false;            // inside brake(): the constraint values stay as they are
  bool configured_levels_ = false;  // steps_ and the rows hold the configured levels (no per-cycle value applied)
};

}  // namespace mpic
