// Internal: the MPIC's soft problem (solver.soft_constraints) by a primal-dual interior point that works on the
// problem's stage structure, O(Np) per iteration. In residual coordinates (as axis_ipm.hpp, with the three axes
// together) the soft problem is
//
//   min Σ_k ½ r_kᵀ W_k r_k + Σ_j (ρ σ_j + ½ ε σ_j²)
//   s.t. s_{k+1} = Ā s_k + B (r_k − r0_k), s_0 = 0,
//        position rows j:  c_j + σ_j >= lo_j,  c_j − σ_j <= hi_j,  σ_j >= 0,
//        velocity and acceleration rows:  lo_j <= c_j <= hi_j,
//
// s_k = (p, v) per axis the prediction from a zero start, r_k the impedance residual of step k (the inputs are
// u_k = r_k − r0_k − κ p_k − δ v_k), W_k the step's block of R̄ (full 3×3: R may couple the axes), c_j a row's value
// as the condensed problem's A row gives it: a position or velocity row of step k reads s_k, an acceleration row of
// step k reads u_{k−1}, so (s_{k−1}, r_{k−1}). Each Newton step is a linear-quadratic problem over the horizon with
// 6 states and 3 inputs, solved by one Riccati recursion; a row's slack σ_j is eliminated in it row by row. The
// dense dual active set pays O(n²) per change of its active set, and a cold soft optimum is a vertex of 100–200
// active rows reached through hundreds of changes (up to ~8 ms at Np = 25); this solve is a nearly constant count
// of O(Np) iterations. It allocates nothing after construction.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <vector>

#include "qp_solver.hpp"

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
  /// step's (p + cv_j v), v or u of the zero-start prediction, and lo, hi its bounds (±inf or ±kQpInfinity: none) on
  /// that value. du (3Np) gets the input increments and slack (the rows' count) the slacks, 0 on the hard rows.
  /// Solved: every side within 1e-10 of its bound, the optimum to this file's tolerances. MaxIterations: out of
  /// `max_iterations` or of `work_limit` multiply-adds (counted from the sizes, see workPerIteration()); Failed: no
  /// convergence (not a number). du and slack are written only when Solved.
  QpResult solve(const Eigen::VectorXd& r0, const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir,
                 const Eigen::VectorXd& cv, const Eigen::VectorXd& scale, const Eigen::VectorXd& lo,
                 const Eigen::VectorXd& hi, Eigen::VectorXd& du, Eigen::VectorXd& slack, double work_limit,
                 int max_iterations);

  /// The multiply-adds one iteration counts: two passes over the stages and the rows.
  double workPerIteration() const;

 private:
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Mat63 = Eigen::Matrix<double, 6, 3>;
  using Mat36 = Eigen::Matrix<double, 3, 6>;
  enum Side { Lower = 0, Upper = 1, Slack = 2 };

  /// a_, e_, c0_, the bounds and the sides of this solve's rows.
  void setRows(const Eigen::Matrix<double, Eigen::Dynamic, 3>& dir, const Eigen::VectorXd& cv,
               const Eigen::VectorXd& scale, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);
  void simulate();      // s_ from r_
  void rowValues();     // c_, and every side's d_ from s_, r_, sigma_
  /// The Newton direction for the complementarity targets rc (3 × rows); `factor`: the Riccati factors first.
  void direction(const Eigen::Matrix3Xd& rc, bool factor);
  void rowTerms(const Eigen::Matrix3Xd& rc);  // h_, gamma_, then each row's hc_, gc_ (its slack eliminated)
  /// dr_, ds_: the minimiser of Σ ½ Δrᵀ W Δr + (W r)ᵀ Δr + Σ_j ½ hc_j Δc_j² − gc_j Δc_j over the dynamics;
  /// `factor`: the Riccati factors from hc_ first (else those of the last call).
  void riccati(bool factor);
  void sideSteps(const Eigen::Matrix3Xd& rc);  // dsigma_, dt_, dz_ from dr_, ds_
  double stepLength(double tau) const;  // the largest step in (0, 1] keeping t, z >= (1 − tau) t, z
  double stationarity() const;          // the dual residual, relative to its largest term
  /// The converged iterate's active set solved exactly (soft_ipm.cpp); false, the iterate as it was, where that
  /// is not a solution.
  bool polish();
  bool restore();  // the iterate before the polish; false
  enum class Mode : signed char { Free, AtLower, AtUpper, Crossed, OverLower, OverUpper };
  void setMode(int j, Mode mode);  // row j's role, its bound (a new free or over row: multiplier 0)
  /// The objective on the rows' roles from the interior point's iterate; false if it did not converge.
  bool activeSetSolve();
  /// Whether that is the soft problem's solution (the slacks then set); else the rows that break it revised.
  bool reviseActiveSet();
  void valuesOnly();  // c_ from s_, r_

  int N_, m_;
  std::vector<int> stage_;              // row j's stage: its step (an acceleration row: the step before)
  std::vector<int> order_, stage_begin_;  // the rows by stage; order_[stage_begin_[k]…stage_begin_[k+1]) at stage k
  std::vector<char> soft_;
  std::vector<Kind> kind_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> a_;  // row j: c_j = a_jᵀ s + e_jᵀ r + c0_j at its stage
  Eigen::Matrix3Xd e_;
  Eigen::VectorXd c0_, lo_, hi_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> has_;  // 1 where row j has that side, else 0

  Mat6 A_ = Mat6::Identity();
  Mat63 B_ = Mat63::Zero();
  Eigen::Array3d kappa_ = Eigen::Array3d::Zero(), delta_ = Eigen::Array3d::Zero();
  double Ts_ = 0.0, beta_ = 0.0, rho_ = 1.0, eps_ = 1.0;
  Eigen::Matrix3Xd W_, r0_, r_, dr_, l_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> s_, ds_;
  std::vector<Mat36> gain_;                 // L_k: Δr_k = L_k Δs_k + l_k
  std::vector<Eigen::Matrix3d> hrr_inv_;  // (R_k + Bᵀ P B)⁻¹ per stage
  Eigen::VectorXd sigma_, c_, dsigma_, hc_, gc_, alpha_, b0_;
  Eigen::Matrix3Xd d_, t_, z_, rp_, rc_, dt_, dz_, h_, gamma_;
  double sides_ = 0.0;
  // The polish: each row's role in the active set, its bound there and its multiplier (z_lower − z_upper).
  std::vector<Mode> mode_;
  Eigen::VectorXd y_, bound_, sigma_keep_;
  Eigen::Matrix3Xd r_keep_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> s_keep_;
  double polished_work_ = 0.0;
  bool polished_ = false;

 public:
  /// The last solve's solution is its active set's exact solution (else the interior point's own iterate).
  bool polished() const { return polished_; }
};

}  // namespace mpic
