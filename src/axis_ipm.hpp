// Internal: one axis' QP of the MPIC (solver.split_axes) by a primal-dual interior point that works on the
// problem's own structure. In residual coordinates the axis QP is
//
//   min ½ Σ_k w_k r_k²   s.t.  s_{k+1} = Ā s_k + b (r_k − r0_k),  s_0 = 0,  lo_j <= c_jᵀ s_{k_j} <= hi_j,
//
// s = (p, v) the axis' prediction from a zero start (the rows' offsets are in their bounds), r_k the impedance
// residual of step k, Ā = A − b Γ the impedance law's own closed loop (u_k = r_k − r0_k − κ p_k − δ v_k). Each
// Newton step is a linear-quadratic problem in (Δr, Δs), solved by one Riccati recursion over the horizon: O(Np)
// per iteration with 2×2 matrices, where an active-set method on the condensed problem pays O(Np²) per change
// of its active set, and a long horizon makes many such changes. Mehrotra's predictor-corrector; the dynamics are
// met exactly (the states are a linear function of the residuals), so the only infeasibility is in the rows,
// and it falls by the step length each iteration (to zero after a full step).
//
// A warm solve leaves out the farther side of each two-sided row (where the last solution, moved one step, lies
// nearer the other): about half the sides, and the same answer wherever the solution meets them (the screened
// problem relaxes the full one); where it does not, the solve goes again from the same start with every side.
//
// The iteration count is nearly the same from cycle to cycle: its worst case is what it is for. It allocates
// nothing after construction.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <vector>

#include "qp_solver.hpp"
#include "step_cost.hpp"

namespace mpic {

class AxisInteriorPoint {
 public:
  /// A row's value on the prediction: cp p_step + cv v_step, step = 1…Np (rows step-major).
  struct Row {
    int step;
    double cp, cv;
  };
  AxisInteriorPoint(int Np, const std::vector<Row>& rows);

  /// The axis' model: period Ts, β (p⁺ = p + Ts v + β u), κ = K/M, δ = D/M and the residual weights w_k (Np).
  void setModel(double Ts, double beta, double kappa, double delta, const Eigen::Ref<const Eigen::VectorXd>& weights);

  /// Solves with the residual offsets r0 (Np: the residuals of Δu = 0) and the rows' bounds lo, hi (±inf or
  /// ±kQpInfinity: none); du (Np) gets the input increments. Solved: every row within 1e-10 of its bounds and
  /// the optimum to the tolerances of axis_ipm.cpp. Failed: no convergence in `max_iterations` (an infeasible set does
  /// that: the caller's exact method decides). OverBudget: the next iteration would not end within
  /// `time_limit_s`. du is written only when Solved. `warm_start`: from the last solve's iterate moved one step
  /// (else from IC).
  QpResult solve(const Eigen::Ref<const Eigen::VectorXd>& r0, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                 Eigen::Ref<Eigen::VectorXd> du, double time_limit_s, int max_iterations, bool warm_start = true);

  /// Sides of the last solution whose multiplier exceeds its slack (the active ones).
  int activeSides() const {
    int n = 0;
    for (int i = 0; i < sides_; ++i) n += z_[i] > t_[i];
    return n;
  }

  /// Warm solves whose screened solution broke a side the screen left out (solved on with every side).
  int screenMisses() const { return screen_misses_; }

  /// The estimate of an iteration's cost under a time limit (tests reach it to stand in for a preempted iteration).
  StepCost& iterationCost() { return iteration_cost_; }

 private:
  void simulate();  // s_ from r_
  /// Where a solve's multipliers start: at 1 (from IC), or from last_z_ moved one step (the receding horizon).
  enum class Start { Cold, Moved };
  /// The sides of this solve from the rows' bounds, z_ of each as `start` says; `screen`: of a row's two sides,
  /// only the nearer on s_ (the rows' values halfway between them: both).
  void buildSides(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, bool screen, Start start);
  bool droppedHold(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) const;  // on s_, to kPrimalTolerance
  /// dr_, ds_, dt_, dz_ for the complementarity target rc; `factor`: first the Riccati factors S_, G_ of the
  /// barrier's Hessian z/t (once per iteration, in the same backward pass).
  void direction(const Eigen::VectorXd& rc, bool factor);
  /// Mehrotra's iterations on the sides of this solve from the current r_, s_, t_, z_ until solved, out of
  /// iterations or out of time (res.outcome; res.iterations counts on).
  void iterate(std::chrono::steady_clock::time_point start, double time_limit_s, int max_iterations, double scale,
               QpResult& res);
  double stepLength(double tau) const;  // the largest step in (0, 1] that keeps t, z >= (1 − tau) t, z
  double stationarity();                // max |w r − ∂(zᵀd)/∂r| (the dual residual), relative

  int N_;
  std::vector<Row> rows_;
  double Ts_ = 0.0, beta_ = 0.0, kappa_ = 0.0, delta_ = 0.0;
  double a00_ = 1.0, a01_ = 0.0, a10_ = 0.0, a11_ = 1.0, b0_ = 0.0, b1_ = 0.0;  // Ā and b
  Eigen::VectorXd w_, r0_, r_, r_start_, dr_, S_, qr_;  // S_: 1 / (w + bᵀ P b) per step; G_ below: the gains K_k
  Eigen::Matrix2Xd s_, ds_, G_;                         // states at steps 0…N; gains Q_rs of steps 0…N−1
  // The finite sides this solve: value a·s_step − side_b >= 0 (a = ±(cp, cv)), in step order, side_begin_[k]
  // the first side of step k (k = 1…N, then N + 1 past the end).
  Eigen::Matrix2Xd side_a_;
  std::vector<int> side_step_, side_begin_, side_key_;  // side_key_: 2 row + (1 for an upper side)
  std::vector<int> row_begin_;                          // the first row of step k (k = 1…N + 1)
  std::vector<int> dropped_;                            // the keys of the sides the screen left out this solve
  Eigen::VectorXd last_z_;  // per key: the multiplier of the last solve (0: not a side of it)
  Eigen::VectorXd side_b_, d_, t_, z_, inv_t_, rp_, gamma_, dt_, dz_, rc_;
  int sides_ = 0;
  double most_ = 0.0;  // the last direction's most negative Δt/t or Δz/z
  int screen_misses_ = 0;
  bool solved_ = false;  // the last solve was solved or interrupted (its r_ and last_z_ start the next one)
  // The time an iteration takes, per unit of its work N + sides (the budget's estimate).
  StepCost iteration_cost_;
};

}  // namespace mpic
