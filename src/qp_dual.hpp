// The project's own QP backend: a dual active-set method (Goldfarb and Idnani, "A numerically stable dual method
// for solving strictly convex quadratic programs", Math. Programming 27, 1983) written for the MPIC's condensed
// problem, which has a constant Hessian and few active rows per cycle:
//
// - The Hessian is factored once, H = L Lᵀ; the method starts from the unconstrained optimum (for the MPIC, IC)
//   and keeps J = L⁻ᵀ Q and the triangular R with Jᵀ N = [R; 0] for the active normals N.
// - Hot start: J, R and the active set depend on H and A only, not on the cycle's linear term or bounds, so they
//   are kept from the previous solve. The next one starts from the equality-constrained optimum on that set
//   (one pair of triangular solves) and drops the rows whose multipliers came out negative; when the active set
//   has not changed, that is the answer, checked in full.
// - Row products A x and Hessian products H x go through the caller's structured operator when it has one (the
//   MPIC's prediction: O(m) and O(n), not O(m n) and O(n²)); single rows of A are read from the matrix.
// - Screened passes: only a solve's first search for the most violated row evaluates every row. Later ones
//   evaluate only the rows that the distance x has moved since could have brought to a bound (‖a_r‖ ‖Δx‖ against
//   the row's slack there), a few of hundreds where the MPIC's rows are mostly far from theirs. Not where the row
//   product is cheap per row and has no rows on their own (the split axes': a full pass costs about a scan).
// - The iteration and time budgets: out of either, the solve returns at once. A step (an iteration, a drop, the
//   exact step of a hot start) begins only when its estimated cost fits in the time left, so the solve ends within
//   its limit and not one step after it: work counted in multiply-adds, times the largest rate measured over the
//   last steps of that kind.
//
// Rows lbA <= A x <= ubA and variable bounds lb <= x <= ub become one-sided constraints sᵀ(a x) >= s·bound with
// s = +1 for a lower side and -1 for an upper one. The solver allocates nothing after construction.
//
// Internal (src/): the class, with the kernels every step uses inline here; qp_dual.cpp holds the solve, and
// qp_dual_setup.cpp the construction, the factor of H and the rebuilds of J and R.
#pragma once

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "qp_solver.hpp"
#include "step_cost.hpp"

namespace mpic {
namespace dual {

constexpr double kPrimalTolerance = 1e-11;     // violation of a row (unit rows: [m/s²] of Δu) that counts
constexpr double kDualTolerance = 1e-12;       // negative multiplier of a hot-started row that counts
constexpr double kDependentTolerance = 1e-14;  // ‖z‖² / ‖n‖²: the new normal lies in the span of the active ones
constexpr long kRefreshChanges = 20000;        // J and R rebuilt after this many active-set changes (rounding drift)
constexpr int kPolishSteps = 2;                // exact steps on the final active set (then checked again)
constexpr int kSmallSize = 16;                 // variables up to which the kernels are plain loops (below)

/// a · b over n entries, a plain loop (the small kernels below).
inline double dot(const double* a, const double* b, int n) {
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += a[i] * b[i];
  return sum;
}

/// Whether every entry is finite: x · 0 is 0 for a finite entry and NaN otherwise.
inline bool finite(const Eigen::VectorXd& x) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) sum += x[i] * 0.0;
  return sum == 0.0;
}

/// How a settle ended: at the optimum on its active set, out of time, or out of active-set changes.
enum class Settled { Done, OutOfTime, OutOfChanges };

class DualActiveSet final : public QpSolver {
 public:
  DualActiveSet(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const SolverParameters& s, const RowProduct* rows);

  void updateMatrices(const Eigen::MatrixXd* H, const Eigen::MatrixXd* A) override;

  void updateHessian(const Eigen::MatrixXd& H, int n, const Eigen::MatrixXd* root) override;

  void forgetWorkingSet() override { restart(); }

  bool startAtLowerBounds(int begin) override;

  double leastChangeWork() const override { return changeWork(0.5 * n_); }  // max(n − q, q) is n/2 at the least

  void setWorkLimit(double multiply_adds) override { work_limit_ = multiply_adds; }

  QpResult solve(const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                 const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA, Eigen::VectorXd& x, double time_limit_s,
                 int max_iterations) override;

 private:
  /// solve() within the work limit: out of work, the outcome OverBudget that affordable() gives becomes
  /// MaxIterations (a bound on counted work, not on time: the same on every machine).
  QpResult solveWithin(const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                       const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA, Eigen::VectorXd& x, double time_limit_s,
                       int max_iterations);
  /// This solve's bounds into lo_, hi_ (±kQpInfinity as ±inf), and whether the variable bounds need checking.
  void takeBounds(const Eigen::VectorXd& lb, const Eigen::VectorXd& ub, const Eigen::VectorXd& lbA,
                  const Eigen::VectorXd& ubA);
  /// The factors rebuilt for new matrices, or against rounding drift when due and affordable.
  void refreshIfDue();
  /// H factored again (J0) where H_ or A_ was replaced since the last factor; J and R are left as they are.
  void factorIfStale();
  /// Goldfarb and Idnani's steps that make row p (side sp, violated by slack < 0) active, dropping the active rows
  /// whose multipliers reach 0 on the way: Solved once p is added, else why it stopped.
  QpOutcome addViolated(int p, int sp, double slack, int& iterations);
  /// First cost rates, before any step was measured: the best of a few products Jᵀ x, the fastest kernel of every
  /// step, per multiply-add. Optimistic on purpose: a step it refuses would not have fitted either, and the first
  /// measured steps replace it (the margin kStepMargin covers the first budgeted solve).
  void calibrate();

  /// H = L Lᵀ and J0 = L⁻ᵀ from H_. A trailing diagonal block (the soft problem's slack weights) is factored as such
  /// and only the leading block densely: O(lead³) instead of O(n³).
  void factor();

  /// J and R rebuilt from L⁻ᵀ for the current active set, rows re-added in order (one that became dependent on
  /// the others is left out).
  void refresh();

  /// An empty active set at x = 0, the factors from L⁻ᵀ: where a broken point leaves the solve.
  void restart();

  /// Row values of every constraint at x: A x, then x itself for the variable bounds.
  void evaluate(const Eigen::VectorXd& x) {
    if (m_ > 0) {
      if (rows_)
        rows_->multiply(x, Ax_);
      else
        Ax_.noalias() = A_ * x;
      values_.head(m_) = Ax_;
    }
    if (checked_ > m_) values_.tail(n_) = x;
  }

  /// The most violated row at x_ (p; -1 where none is by more than kPrimalTolerance), the active rows aside: every
  /// row's value (one pass of the row product), then one vectorized pass for the violations. They are kept, with
  /// x_, for screenedViolation.
  void fullViolation(int& p) {
    evaluate(x_);
    auto viol = viol_.head(checked_);
    viol = (lo_.head(checked_) - values_.head(checked_)).cwiseMax(values_.head(checked_) - hi_.head(checked_));
    for (int k = 0; k < q_; ++k)
      if (active_[k] < checked_) viol[active_[k]] = -kInf;
    Eigen::Index i = 0;
    p = viol.maxCoeff(&i) > kPrimalTolerance ? static_cast<int>(i) : -1;
    if (!screen_) return;
    for (int k = 0; k < q_; ++k)  // unmasked again: a row active here may be dropped before the next pass
      if (const int r = active_[k]; r < checked_) viol[r] = std::max(lo_[r] - values_[r], values_[r] - hi_[r]);
    screen_x_ = x_;
    screened_ = true;
    near_radius_ = -1.0;  // no near list for this pass yet
  }

  /// The same as fullViolation from the violations it kept, where few rows need their value again: a row whose
  /// violation there was v_r moves by at most ‖a_r‖ δ with δ = ‖x_ − x_there‖, so one with v_r < −‖a_r‖ δ holds at
  /// x_ and is left out; the others (the rows near a bound: the active ones, those just dropped or just passed) get
  /// their value again, from the row product where it computes some rows on their own (the MPIC: from the
  /// prediction, a few multiply-adds a row), else from their row of A (support_ entries). The choice is
  /// fullViolation's up to the rounding of the row values. The list of near rows is made for twice the distance
  /// and kept while x stays within it. False, with nothing done, when no pass was made this solve or too many rows
  /// are near (more than half of them with the row product's values, an eighth with dot products; at least
  /// kSmallSize): a full pass is cheaper then, and it starts the screening afresh.
  bool screenedViolation(int& p) {
    if (!screened_) return false;
    const double delta = (x_ - screen_x_).norm();
    if (!(delta < kInf)) return false;
    if (!(delta <= near_radius_)) {
      // The near rows for twice this distance: the next passes, as long as x stays that close, take the same list
      // without a scan (a few rows more to evaluate, instead of m tests each pass).
      const double radius = 2.0 * delta;
      const int limit = std::max(checked_ / (some_ ? 2 : 8), kSmallSize);
      near_count_ = near_rows_ = 0;
      near_radius_ = -1.0;
      for (int r = 0; r < checked_; ++r)
        if (!(viol_[r] * inv_norm_[r] < -radius)) {  // a NaN violation is near
          if (near_count_ == limit) return false;
          near_[near_count_++] = r;
        }
      while (near_rows_ < near_count_ && near_[near_rows_] < m_) ++near_rows_;  // ascending: the bounds come last
      near_radius_ = radius;
    }
    if (some_)
      rows_->multiplySome(x_, near_.data(), near_rows_, values_);
    else
      for (int k = 0; k < near_rows_; ++k)
        values_[near_[k]] = dot(A_.row(near_[k]).data(), x_.data(), support_[near_[k]]);
    for (int k = near_rows_; k < near_count_; ++k) values_[near_[k]] = x_[near_[k] - m_];  // variable bounds
    double most = kPrimalTolerance;
    p = -1;
    for (int k = 0; k < near_count_; ++k) {
      const int r = near_[k];
      const double v = values_[r];
      const double viol = std::max(lo_[r] - v, v - hi_[r]);
      if (viol > most && !is_active_[r]) {
        most = viol;
        p = r;
      }
    }
    return true;
  }

  double level(int i, int s) const { return s > 0 ? lo_[i] : hi_[i]; }

  /// Where each row of A ends: entries from support_[i] on are zero (the MPIC: a row of step k reads the inputs
  /// of steps 0…k−1 only), so Jᵀ n reads that many rows of J.
  /// And the inverse norm of each row (screenedViolation; a variable bound's is 1, a zero row's inf).
  void supports() {
    for (int i = 0; i < m_; ++i) {
      int s = n_;
      while (s > 0 && A_(i, s - 1) == 0.0) --s;
      support_[i] = s;
      inv_norm_[i] = 1.0 / A_.row(i).norm();
    }
  }

  /// d_ = Jᵀ n_p for the normal of constraint i in np_.
  void project(int i) {
    if (i < m_) {
      const int s = support_[i];
      columnDots(0, n_, s, np_, d_, 1.0);
    } else {
      d_ = np_[i - m_] * J_.row(i - m_).transpose();
    }
  }

  /// n_p = s · (row i of A, or the unit vector of variable i − m).
  void normal(int i, int s) {
    if (i < m_) {
      np_ = s * A_.row(i).transpose();
    } else {
      np_.setZero();
      np_[i - m_] = s;
    }
  }

  /// x_ to the equality-constrained optimum on the active set, in one exact step from x_ itself; rows with a
  /// negative multiplier there leave the set first (most negative first), so that every multiplier is >= 0. Each
  /// drop is one of the solve's active-set changes. Unless Done, x_ stays as it was (the set is valid: the next
  /// solve goes on from it).
  Settled settle(const Eigen::VectorXd& g) {
    base(g);
    for (int drops = 0; q_ > 0; ++drops) {
      if (!affordable(drop_cost_, drops > 0, dropWork())) return Settled::OutOfTime;
      multipliers();
      int worst = -1;
      double most = -kDualTolerance;
      for (int k = 0; k < q_; ++k)
        if (u_[k] < most) {
          most = u_[k];
          worst = k;
        }
      if (worst < 0) break;
      if (changes_left_ <= 0) return Settled::OutOfChanges;
      drop(worst);
      --changes_left_;
      residuals();
    }
    for (int k = 0; k < q_; ++k) u_[k] = std::max(u_[k], 0.0);
    step();
    return Settled::Done;
  }

  /// The work of a kind of step (an iteration, a drop in a settle, a whole settle; its cost a StepCost), counted in
  /// multiply-adds from n, m and the active set's size q at its start (an add's rotations grow with n − q, a drop's
  /// with q). Before any step of a kind was measured, its rate is the calibration's (construction).
  double iterationWork() const { return changeWork(std::max(n_ - q_, q_)); }
  /// An iteration's work where its rotations span `wider` columns (the larger of n − q and q).
  double changeWork(double wider) const { return n_ * (2.0 * n_ + 6.0 * wider) + 4.0 * m_; }
  double dropWork() const { return n_ * (8.0 * q_ + 1.0) + 2.0 * q_ * q_; }
  double settleWork() const { return n_ * (2.0 * n_ + 3.0 * q_) + q_ * q_ + m_; }
  double refreshWork() const { return n_ * (n_ + q_ * (3.0 * n_ + 1.0)); }

  /// Whether the time left covers one more step of that kind, of work `work`, with the margin kStepMargin: a step is
  /// begun only when it can end in time, so the solve returns within its limit, not one step after it. `measure`:
  /// the previous step of the kind ended here and its cost enters the rate. Rates carry over from solve to solve.
  bool affordable(StepCost& cost, bool measure, double work) {
    if (work_used_ + work > work_limit_) {
      out_of_work_ = true;
      return false;
    }
    work_used_ += work;
    if (!std::isfinite(time_limit_s_)) return true;  // no limit this solve: nothing to estimate (no clock read)
    const auto now = std::chrono::steady_clock::now();
    if (measure && cost.work > 0.0) cost.record(std::chrono::duration<double>(now - cost.begun).count() / cost.work);
    cost.begun = now;
    cost.work = work;
    return cost.affords(std::chrono::duration<double>(now - start_).count(), work, time_limit_s_);
  }

  /// settle() when its estimated cost fits in the time left; its cost measured.
  Settled timedSettle(const Eigen::VectorXd& g) {
    if (!affordable(settle_cost_, false, settleWork())) return Settled::OutOfTime;
    const Settled done = settle(g);
    if (done == Settled::Done) affordable(settle_cost_, true, 0.0);
    return done;
  }

  /// The base point of an exact step, x̄ = x_: its gradient H x̄ + g and v = b − Nᵀ x̄ over the active set (values_
  /// of the active rows set at x̄).
  void base(const Eigen::VectorXd& g) {
    for (int k = 0; k < q_; ++k) {  // the active rows' values only: q dot products instead of all m rows
      const int i = active_[k];
      values_[i] = i < m_ ? A_.row(i).dot(x_) : x_[i - m_];
    }
    if (!rows_ || !rows_->multiplyHessian(x_, grad_)) grad_.noalias() = H_ * x_;
    grad_ += g;
    residuals();
  }

  /// v = b − Nᵀ x̄ over the active set, from values_ at the base.
  void residuals() {
    for (int k = 0; k < q_; ++k) v_[k] = side_[k] * (level(active_[k], side_[k]) - values_[active_[k]]);
  }

  /// Multipliers of the equality-constrained optimum on the active set from the base: u = R⁻¹ (J₁ᵀ ∇ + R⁻ᵀ v), with
  /// w = R⁻ᵀ v kept in r_.
  void multipliers() {
    if (q_ == 0) return;
    r_.head(q_) = v_.head(q_);
    upperTransposeSolve(r_);
    columnDots(0, q_, n_, grad_, u_, 1.0);
    u_.head(q_) += r_.head(q_);
    upperSolve(u_);
  }

  /// x_ moves to the equality-constrained optimum: x̄ + J₁ w − J₂ J₂ᵀ ∇ (multipliers() gave w).
  void step() {
    columnDots(q_, n_, n_, grad_, d_, -1.0);
    combine(q_, n_, d_, z_, false);  // z = −J₂ J₂ᵀ ∇
    combine(0, q_, r_, z_, true);    // + J₁ w
    x_ += z_;
  }

  // The dense kernels of an iteration. Up to kSmallSize variables as plain column loops (contiguous: J and R are
  // column-major): at the split axes' sizes (n = Np) a fraction of the code and the instructions of the general
  // BLAS-like kernels, which matters most when the solve runs with cold caches (a control loop between its
  // cycles); beyond it those kernels, whose blocking wins (measured with the loops: +6 % instructions per update
  // at Np = 25, +19 % at Np = 100).

  /// out_j = sign · J_jᵀ x over J's first `rows` rows, j in [begin, end).
  void columnDots(int begin, int end, int rows, const Eigen::VectorXd& x, Eigen::VectorXd& out, double sign) const {
    if (n_ > kSmallSize) {
      out.segment(begin, end - begin).noalias() =
          sign * (J_.block(0, begin, rows, end - begin).transpose() * x.head(rows));
      return;
    }
    for (int j = begin; j < end; ++j) out[j] = sign * dot(J_.col(j).data(), x.data(), rows);
  }

  /// z = Σ_{j in [begin, end)} c_j J_j (add: z += that).
  void combine(int begin, int end, const Eigen::VectorXd& c, Eigen::VectorXd& z, bool add) const {
    if (n_ > kSmallSize) {
      if (add)
        z.noalias() += J_.middleCols(begin, end - begin) * c.segment(begin, end - begin);
      else
        z.noalias() = J_.middleCols(begin, end - begin) * c.segment(begin, end - begin);
      return;
    }
    double* __restrict out = z.data();
    if (!add) std::fill(out, out + n_, 0.0);
    for (int j = begin; j < end; ++j) {
      const double* __restrict col = J_.col(j).data();
      const double cj = c[j];
      for (int r = 0; r < n_; ++r) out[r] += cj * col[r];
    }
  }

  /// b ← R⁻¹ b over the leading q_ entries (R upper triangular).
  void upperSolve(Eigen::VectorXd& b) const {
    if (n_ > kSmallSize) {
      R_.topLeftCorner(q_, q_).triangularView<Eigen::Upper>().solveInPlace(b.head(q_));
      return;
    }
    double* __restrict y = b.data();
    for (int j = q_ - 1; j >= 0; --j) {
      const double* __restrict col = R_.col(j).data();
      const double yj = y[j] / col[j];
      y[j] = yj;
      for (int i = 0; i < j; ++i) y[i] -= yj * col[i];
    }
  }

  /// b ← R⁻ᵀ b over the leading q_ entries.
  void upperTransposeSolve(Eigen::VectorXd& b) const {
    if (n_ > kSmallSize) {
      R_.topLeftCorner(q_, q_).transpose().triangularView<Eigen::Lower>().solveInPlace(b.head(q_));
      return;
    }
    for (int i = 0; i < q_; ++i) b[i] = (b[i] - dot(R_.col(i).data(), b.data(), i)) / R_(i, i);
  }

  /// Adds constraint (i, s) with multiplier u, d_ = Jᵀ n_i: Givens rotations zero d below position q, applied to J.
  void add(int i, int s, double u) {
    for (int j = n_ - 1; j > q_; --j) {
      const double a = d_[j - 1], b = d_[j];
      if (b == 0.0) continue;
      const double h = length(a, b), c = a / h, sn = b / h;
      d_[j - 1] = h;
      d_[j] = 0.0;
      rotate(J_.col(j - 1), J_.col(j), c, sn);
    }
    R_.col(q_).head(q_ + 1) = d_.head(q_ + 1);
    active_[q_] = i;
    side_[q_] = static_cast<signed char>(s);
    u_[q_] = u;
    is_active_[i] = 1;
    ++q_;
    ++changes_;
  }

  /// Removes the k-th active constraint: its column of R goes, and rotations of the rows (and of J's columns)
  /// restore R's triangle.
  void drop(int k) {
    ++changes_;
    is_active_[active_[k]] = 0;
    for (int j = k; j + 1 < q_; ++j) {
      R_.col(j).head(j + 2) = R_.col(j + 1).head(j + 2);
      active_[j] = active_[j + 1];
      side_[j] = side_[j + 1];
      u_[j] = u_[j + 1];
    }
    --q_;
    R_.col(q_).setZero();
    for (int j = k; j < q_; ++j) {
      const double a = R_(j, j), b = R_(j + 1, j);
      if (b == 0.0) continue;
      const double h = length(a, b), c = a / h, sn = b / h;
      R_(j, j) = h;
      R_(j + 1, j) = 0.0;
      for (int col = j + 1; col < q_; ++col) {
        const double x = R_(j, col), y = R_(j + 1, col);
        R_(j, col) = c * x + sn * y;
        R_(j + 1, col) = -sn * x + c * y;
      }
      rotate(J_.col(j), J_.col(j + 1), c, sn);
    }
  }

  /// √(a² + b²) for a Givens rotation, b != 0: the plain formula, and where a² + b² under- or overflowed (entries
  /// of 1e-170 arise in a nearly dependent active set, 174 rows at Np = 200: 0/0 had turned J into NaN) the scaled one.
  static double length(double a, double b) {
    const double h2 = a * a + b * b;
    return h2 >= std::numeric_limits<double>::min() && h2 < kInf ? std::sqrt(h2) : std::hypot(a, b);
  }

  template <typename Col>
  static void rotate(Col&& a, Col&& b, double c, double s) {
    for (Eigen::Index r = 0; r < a.size(); ++r) {
      const double x = a[r], y = b[r];
      a[r] = c * x + s * y;
      b[r] = -s * x + c * y;
    }
  }

  static constexpr double kInf = std::numeric_limits<double>::infinity();

  int n_, m_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> A_;  // row-major: rows are read one by one
  const RowProduct* rows_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::MatrixXd H_, J_, J0_, R_;
  Eigen::VectorXd lo_, hi_, values_, viol_, Ax_, x_, grad_, d_, z_, r_, u_, v_, np_;
  Eigen::VectorXd inv_norm_, screen_x_;  // 1/‖a_r‖; the x of the last full pass, whose violations viol_ keeps
  std::vector<int> active_, saved_, support_, near_;
  std::vector<signed char> side_, saved_side_, is_active_;
  std::chrono::steady_clock::time_point start_;  // of this solve, and its time limit [s]
  double time_limit_s_ = kInf;
  double work_limit_ = kInf;  // multiply-adds a solve may count (setWorkLimit), and those this solve has
  double work_used_ = 0.0;
  bool out_of_work_ = false;
  StepCost iteration_cost_, drop_cost_, settle_cost_;  // of one iteration, one drop in a settle, a whole settle
  StepCost refresh_cost_;                              // of J and R rebuilt for the active set
  int q_ = 0;
  int lead_ = 0;           // size of H's leading dense block (the rest is diagonal)
  bool stale_ = false;     // H_ or A_ replaced since the factors were made
  bool rooted_ = false;    // and J0_ given with H_ (updateHessian): no factor to make
  int checked_ = 0;        // constraints 0…checked_−1 can be violated this solve
  long changes_ = 0;       // active-set changes since J and R were last built from the factor
  int changes_left_ = 0;   // of this solve's max_iterations
  bool screened_ = false;  // a full pass was made this solve (fullViolation): viol_ and screen_x_ hold
  bool some_ = false;      // the row product computes some rows on their own (RowProduct::multiplySome)
  bool screen_ = false;    // passes are screened: with no row product (A x is O(m n)) or with some rows on their own
  int near_count_ = 0;     // rows in near_ (screenedViolation), of them rows of A
  int near_rows_ = 0;
  double near_radius_ = -1.0;  // near_ holds every row within this distance of its bound at screen_x_ (< 0: none)
};

}  // namespace dual
}  // namespace mpic
