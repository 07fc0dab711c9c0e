// Internal: the MPIC's soft problem (solver.soft_constraints) by a primal-dual interior point that works on the
// problem's stage structure, O(Np) per iteration. In residual coordinates (as axis_ipm.hpp, with the three axes
// together) the soft problem is
//
//   min Σ_k ½ r_kᵀ W_k r_k + Σ_j (ρ σ_j + ½ ε σ_j²)
//   s.t. s_{k+1} = Ā s_k + B (r_k − r0_k), s_0 = 0,
//        position rows j:  c_j + σ_j >= lo_j,  c_j − σ_j <= hi_j,  σ_j >= 0,
//        velocity and acceleration rows:  lo_j <= c_j <= hi_j,
//
// s_k = (p, v) the prediction from a zero start, r_k the impedance residual of step k (the inputs are
// u_k = r_k − r0_k − κ p_k − δ v_k), W_k the step's block of R̄ (full 3×3: R may couple the axes), c_j a row's value
// as the condensed problem's A row gives it: a position row of step k n·(p_k + cv v_k), a velocity row n·v_k, an
// acceleration row of step k n·u_{k−1}, so a function of (s_{k−1}, r_{k−1}). Each Newton step is a linear-quadratic
// problem over the horizon with 6 states and 3 inputs, solved by one Riccati recursion; a row's slack σ_j is
// eliminated in it row by row, and a stage's rows enter through a few 3×3 sums of n nᵀ. The dense dual active set
// pays O(n²) per change of its active set, and a cold soft optimum is a vertex of 100–200 active rows reached
// through hundreds of changes (up to ~8 ms at Np = 25); this solve is a nearly constant count of O(Np + rows)
// iterations; the velocity rows its stage's box implies (the speed limit's facets beside a box of mm/s) are left out
// of them (screen()). Its active set is then solved exactly (the polish), so the answer is the soft problem's to
// rounding, not to the interior point's tolerances. It allocates nothing after construction.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <vector>

#include "qp_solver.hpp"
#include "step_cost.hpp"

namespace mpic {

class SoftInteriorPoint {
 public:
  enum class Kind { Position, Velocity, Acceleration };
  /// A row of the condensed problem: its step k = 1…Np and kind (position rows are the soft ones).
  struct Row {
    int step;
    Kind kind;
  };
  SoftInteriorPoint(int Np, const std::vector<Row>& rows);

  /// The model: period Ts, β (p⁺ = p + Ts v + β u), κ = (K + K_e)/M, δ = (D + D_e)/M per axis, the residual weights
  /// W_k side by side (3 × 3Np), the L1 penalty ρ and the quadratic slack weight ε.
  void setModel(double Ts, double beta, const Eigen::Array3d& kappa, const Eigen::Array3d& delta,
                const Eigen::Matrix3Xd& weights, double penalty, double slack_weight);

  /// Solves with the residual offsets r0 (3Np: the residuals of Δu = 0); row j's value is scale_j dir_j·z, z its
  /// step's p + cv_j v, v or u of the zero-start prediction, and lo, hi its bounds (±inf or ±kQpInfinity: none) on
  /// that value. du (3Np) gets the input increments and slack (the rows' count) the slacks, 0 on the hard rows.
  /// Solved: the active set's exact solution (polished()), or the iterate with every side within 1e-10 of its bound
  /// and stationary to 1e-9. MaxIterations: out of `max_iterations` or of `work_limit` multiply-adds (counted from
  /// the sizes: workPerIteration()); OverBudget: the next iteration would not end within `time_limit_s` (inf:
  /// none); Failed: no convergence. du and slack are written only when Solved.
  QpResult solve(const Eigen::VectorXd& r0, const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir,
                 const Eigen::VectorXd& cv, const Eigen::VectorXd& scale, const Eigen::VectorXd& lo,
                 const Eigen::VectorXd& hi, Eigen::VectorXd& du, Eigen::VectorXd& slack, double work_limit,
                 int max_iterations, double time_limit_s);

  /// The multiply-adds one iteration counts: two passes over the stages and the rows.
  double workPerIteration() const;
  /// The last solve's answer is its active set's exact solution (else the interior point's iterate).
  bool polished() const { return polished_; }
  /// The active-set changes from the dual active set's cold start on the soft problem (every slack at 0, no row
  /// active) to the last Solved answer, the fewest that method can take to reach it: one per side held at a bound
  /// (its row added), two per row beyond one (its row added, its slack's bound dropped), three between crossed bounds.
  int changes() const { return changes_; }

 private:
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Mat63 = Eigen::Matrix<double, 6, 3>;
  using Mat36 = Eigen::Matrix<double, 3, 6>;
  using Row3 = Eigen::Array<double, 1, Eigen::Dynamic>;
  enum Side { Lower = 0, Upper = 1, Slack = 2 };
  static constexpr double kPrimalTolerance = 1e-10;  // |d − t| of every side at the solution [A's unit rows]
  /// A stage's rows by kind: positions [pos, vel), velocities [vel, acc), accelerations [acc, end); of the velocity
  /// rows, those this solve screened out first, [vel, hard) (screen()), and the iterations work on [hard, end).
  struct Stage {
    int pos, vel, acc, end, hard;
  };
  /// order_'s velocity blocks for these bounds: each stage's rows its box implies first (stages_[k].hard after them).
  void screen(const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir, const Eigen::VectorXd& scale,
              const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);

  /// n_, cv_, c0_, the bounds and the sides of this solve's rows.
  void setRows(const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir, const Eigen::VectorXd& cv,
               const Eigen::VectorXd& scale, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);
  void startFromIc();  // the first iterate: IC, its slacks and sides' slacks, the multipliers
  void simulate();     // s_ from r_
  /// The solution's input increments (3Np) and slacks (the caller's rows).
  void writeSolution(Eigen::VectorXd& du, Eigen::VectorXd& slack) const;
  /// out = each row's value on (s, r) (with its constant where `constant`).
  void values(const Eigen::Matrix<double, 6, Eigen::Dynamic>& s, const Eigen::Matrix3Xd& r, bool constant,
              Eigen::VectorXd& out) const;
  void sideValues();  // c_ and every side's d_ from s_, r_, sigma_
  /// The Newton direction for the complementarity targets rc (3 × rows), and its most negative Δt/t or Δz/z;
  /// `factor`: the weights and the Riccati factors first (else those of the last call).
  double direction(const Eigen::Matrix3Xd& rc, bool factor);
  void rowWeights();  // each row's hc_ (its slack eliminated); on a soft row hdiff_, inv_alpha_
  void rowTargets(const Eigen::Matrix3Xd& rc);  // each row's gc_ (its slack eliminated), b0_
  /// dr_, ds_: the minimiser of Σ ½ Δrᵀ W Δr + (W r)ᵀ Δr + Σ_j ½ hc_j Δc_j² − gc_j Δc_j over the dynamics;
  /// `factor`: the Riccati factors from hc_ first (else those of the last call).
  void riccati(bool factor);
  /// Σ hc n nᵀ (with `factor`) and Σ gc n over rows begin…end−1.
  void blockSums(int begin, int end, bool factor, Eigen::Matrix3d& N, Eigen::Vector3d& g) const;
  double sideSteps(const Eigen::Matrix3Xd& rc);  // dsigma_, dt_, dz_ from dr_, ds_; the most negative Δt/t, Δz/z
  /// The largest step in (0, 1] keeping t, z >= (1 − tau) t, z, from the most negative Δt/t, Δz/z.
  static double stepLength(double most, double tau) { return most < 0.0 ? std::min(1.0, -tau / most) : 1.0; }
  void residuals(double& mu, double& primal);  // rp_, inv_t_ and the predictor's rc_; the mean gap, the largest |rp|
  double stationarity() const;                 // the dual residual, relative to its largest term
  /// The iterate's active set solved exactly (soft_ipm.cpp); false, the iterate as it was, where that is not a
  /// solution. `converged`: the iterate's rows and gap have converged (else a row may be beyond its bound by rounding
  /// alone, not by the interior point's tolerance, to be free).
  bool polish(bool converged);
  bool restore();  // the iterate before the polish; false
  enum class Mode : signed char { Free, AtLower, AtUpper, Crossed, OverLower, OverUpper };
  Mode role(int j) const;          // row j's role at the iterate: the side its multiplier takes, if any
  int countChanges() const;        // changes() from the roles (the polish's where it stood, else the iterate's)
  void setMode(int j, Mode mode);  // row j's role, its bound (a new free or over row: multiplier 0)
  /// The objective on the rows' roles from the interior point's iterate; false if it did not converge.
  bool activeSetSolve(bool converged);  // not `converged` (an early polish): given up where the misses stall
  /// Whether that is the soft problem's solution (the slacks then set); else the rows that break it revised.
  bool reviseActiveSet(double ctol);  // ctol: how far beyond its bound a row may end free or over

  int N_, m_;
  std::vector<int> order_;   // internal row j is the caller's row order_[j]: by stage, then kind (this solve's)
  std::vector<int> order0_;  // the same before screening: screen() starts from it, so that no solve depends on the last
  int kept_ = 0;             // the rows the iterations work on
  std::vector<Stage> stages_;
  std::vector<Kind> kind_;
  std::vector<int> stage_;  // row j's stage: its step (an acceleration row: the step before)
  Row3 soft_;               // 1 on a position row
  Eigen::Matrix3Xd n_;      // row j: scale dir (c = n·(p + cv v), n·v or n·u)
  Eigen::VectorXd cv_, c0_, lo_, hi_;
  Eigen::Array3Xd has_;  // 1 where row j has that side, else 0

  Eigen::Array3d kappa_ = Eigen::Array3d::Zero(), delta_ = Eigen::Array3d::Zero();
  // The step s⁺ = A s + B r: A's blocks are diagonal, diag(a_pp), diag(a_pv); diag(a_vp), diag(a_vv), and B = (β I;
  // Ts I); the Riccati recursion works on them block by block (a dense 6 × 6 product costs 4–6× more).
  Eigen::Array3d a_pp_ = Eigen::Array3d::Ones(), a_pv_ = Eigen::Array3d::Zero(), a_vp_ = Eigen::Array3d::Zero(),
                 a_vv_ = Eigen::Array3d::Ones();
  double beta_ = 0.0, ts_ = 0.0;
  // κ κᵀ, κ δᵀ, δ δᵀ: K X K is X's entries times κ_i κ_j (K = diag κ), and so on.
  Eigen::Matrix3d kk_ = Eigen::Matrix3d::Zero(), kd_ = Eigen::Matrix3d::Zero(), dd_ = Eigen::Matrix3d::Zero();
  Vec6 next(const Vec6& s, const Eigen::Vector3d& r) const {  // A s + B r
    Vec6 out;
    out << (a_pp_ * s.head<3>().array() + a_pv_ * s.tail<3>().array() + beta_ * r.array()).matrix(),
        (a_vp_ * s.head<3>().array() + a_vv_ * s.tail<3>().array() + ts_ * r.array()).matrix();
    return out;
  }
  Vec6 adjoint(const Vec6& x) const {  // Aᵀ x
    Vec6 out;
    out << (a_pp_ * x.head<3>().array() + a_vp_ * x.tail<3>().array()).matrix(),
        (a_pv_ * x.head<3>().array() + a_vv_ * x.tail<3>().array()).matrix();
    return out;
  }
  Eigen::Vector3d inputAdjoint(const Vec6& x) const { return beta_ * x.head<3>() + ts_ * x.tail<3>(); }  // Bᵀ x
  template <int Rows>
  Eigen::Matrix<double, Rows, 6> timesA(const Eigen::Matrix<double, Rows, 6>& X) const {  // X A
    Eigen::Matrix<double, Rows, 6> out;
    out.template leftCols<3>() = X.template leftCols<3>() * a_pp_.matrix().asDiagonal() +
                                 X.template rightCols<3>() * a_vp_.matrix().asDiagonal();
    out.template rightCols<3>() = X.template leftCols<3>() * a_pv_.matrix().asDiagonal() +
                                  X.template rightCols<3>() * a_vv_.matrix().asDiagonal();
    return out;
  }
  Mat6 adjointTimes(const Mat6& X) const {  // Aᵀ X
    Mat6 out;
    out.topRows<3>() = a_pp_.matrix().asDiagonal() * X.topRows<3>() + a_vp_.matrix().asDiagonal() * X.bottomRows<3>();
    out.bottomRows<3>() =
        a_pv_.matrix().asDiagonal() * X.topRows<3>() + a_vv_.matrix().asDiagonal() * X.bottomRows<3>();
    return out;
  }
  double rho_ = 1.0, eps_ = 1.0;
  Eigen::Matrix3Xd W_, r0_, r_, dr_, l_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> s_, ds_;
  std::vector<Mat36> gain_;               // L_k: Δr_k = L_k Δs_k + l_k
  std::vector<Eigen::Matrix3d> hrr_inv_;  // (R_k + Bᵀ P B)⁻¹ per stage
  Eigen::VectorXd sigma_, c_, dc_, dsigma_, hc_, gc_, inv_alpha_, b0_;
  Eigen::VectorXd hdiff_;  // a soft row's h_lower − h_upper (h = z / t), for its targets and its steps
  Eigen::Array3Xd d_, t_, inv_t_, z_, rp_, dt_, dz_;
  Eigen::Matrix3Xd rc_;
  double sides_ = 0.0;
  // The polish: each row's role in the active set, its bound there and its multiplier (z_lower − z_upper).
  std::vector<Mode> mode_;
  Eigen::VectorXd y_, bound_, sigma_keep_;
  Eigen::Matrix3Xd r_keep_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> s_keep_;
  double polished_work_ = 0.0, polish_work_limit_ = 0.0;  // the last polish's work, and what it may count
  bool polished_ = false;
  int changes_ = 0;
  StepCost iteration_cost_;  // the time an iteration takes per unit of its work (the time limit's estimate)
};

}  // namespace mpic
