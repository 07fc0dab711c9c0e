// Internal: one interface over the QP backends. The Hessian H and the row matrix A are set at construction
// and may be replaced (same sizes) by updateMatrices; each solve takes the linear term and the bounds. Entries
// of the bound vectors that are infinite at construction stay infinite (the structure is fixed); a finite side
// may become infinite in a solve (free this time). Solves allocate nothing.
#pragma once

#include <Eigen/Core>
#include <memory>

#include "mpic/parameters.hpp"

namespace mpic {

enum class QpOutcome { Solved, Infeasible, MaxIterations, OverBudget, Failed };

struct QpResult {
  QpOutcome outcome = QpOutcome::Failed;
  int iterations = 0;
  double work = 0.0;  // the multiply-adds its steps count (the dual: from the problem's sizes; the others: 0)
};

/// min ½ xᵀ H x + gᵀ x  s.t.  lb <= x <= ub,  lbA <= A x <= ubA
class QpSolver {
 public:
  virtual ~QpSolver() = default;
  /// `time_limit_s`: wall time the solve may take (inf: none); only an interruptible backend honours it.
  /// `max_iterations` (>= 1): the iterations it may take (active-set changes).
  virtual QpResult solve(const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                         const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA, Eigen::VectorXd& x,
                         double time_limit_s, int max_iterations) = 0;
  /// New values of H and/or A (nullptr: unchanged), same sizes; the next solve uses them, hot-started from the
  /// previous working set where the backend can. No allocation.
  virtual void updateMatrices(const Eigen::MatrixXd* H, const Eigen::MatrixXd* A) = 0;
  /// The new Hessian H, of which only the leading n×n block differs from the last one (n = H.rows(): all of it;
  /// the soft problem's slack weights stay through an impedance ramp), with `root` (optional) a square root of
  /// that block's inverse, root rootᵀ = H₁₁⁻¹ (the MPIC's T⁻¹ R̄^-½, O(Np²) where a factor is O(Np³)). A backend
  /// that keeps its own copy replaces just that block, and one that factors H takes the root instead. Default: the
  /// whole of H, as updateMatrices.
  virtual void updateHessian(const Eigen::MatrixXd& H, int /*n*/, const Eigen::MatrixXd* /*root*/) {
    updateMatrices(&H, nullptr);
  }
  /// The multiply-adds the next solves may count (inf: no bound); out of them a solve returns MaxIterations at once,
  /// its working set valid. Only a backend that counts its work honours it (the dual). Default: nothing.
  virtual void setWorkLimit(double /*multiply_adds*/) {}
  /// Forgets the working set: the next solve starts from the unconstrained optimum. Default: nothing to forget.
  virtual void forgetWorkingSet() {}
  /// The next solve starts with the lower bounds of variables begin…n−1 active and nothing else (the soft problem's
  /// slacks at 0: its unconstrained optimum puts them at −penalty/weight, ~1e10, where the rounding of every later
  /// step is larger than the bounds' tolerance). Only where H is diagonal on that block; false: not offered (the
  /// working set is as it was).
  virtual bool startAtLowerBounds(int /*begin*/) { return false; }
  /// The least work one active-set change counts (the multiply-adds setWorkLimit bounds), whatever the active set;
  /// 0 where the backend counts none.
  virtual double leastChangeWork() const { return 0.0; }
};

/// A x for the caller's row matrix A, computed the way the caller knows best (the MPIC: from its prediction, O(m)
/// instead of O(m n)). Must agree with A to rounding; allocates nothing.
class RowProduct {
 public:
  virtual ~RowProduct() = default;
  virtual void multiply(const Eigen::VectorXd& x, Eigen::VectorXd& Ax) const = 0;
  /// H x the same way, where the caller has a structured product (the MPIC: Tᵀ R̄ T x by recursions over the
  /// horizon, O(n) instead of O(n²)); false: the solver multiplies by its own copy of H. Must agree with the H the
  /// solver was given to rounding.
  virtual bool multiplyHessian(const Eigen::VectorXd& /*x*/, Eigen::VectorXd& /*Hx*/) const { return false; }
  /// Some rows of A x the same way: (A x)_r into Ax[r] for the `count` rows r in `rows` (ascending, each < A's
  /// rows), the other entries of Ax as they are; false, with nothing done: not offered (the solver uses its rows of
  /// A, one dot product each). Must agree with A to rounding.
  virtual bool multiplySome(const Eigen::VectorXd& /*x*/, const int* /*rows*/, int /*count*/,
                            Eigen::VectorXd& /*Ax*/) const {
    return false;
  }
};

/// Finite stand-in for ±inf where a backend wants one (qpOASES' INFTY).
constexpr double kQpInfinity = 1e20;

std::unique_ptr<QpSolver> makeQpOases(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A,
                                      const SolverParameters& settings);
std::unique_ptr<QpSolver> makeEiquadprog(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const Eigen::VectorXd& lb,
                                         const Eigen::VectorXd& ub, const Eigen::VectorXd& lbA,
                                         const Eigen::VectorXd& ubA, const SolverParameters& settings);

/// The project's own dual active set (qp_dual.cpp); `rows` (may be null: A is used) must outlive the solver.
std::unique_ptr<QpSolver> makeDualActiveSet(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A,
                                            const SolverParameters& settings, const RowProduct* rows);

inline std::unique_ptr<QpSolver> makeQpSolver(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A,
                                              const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
                                              const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA,
                                              const SolverParameters& settings, const RowProduct* rows = nullptr) {
  switch (settings.backend) {
    case QpBackend::qpOASES: return makeQpOases(H, A, settings);
    case QpBackend::Eiquadprog: return makeEiquadprog(H, A, lb, ub, lbA, ubA, settings);
    case QpBackend::Dual: return makeDualActiveSet(H, A, settings, rows);
  }
  return nullptr;
}

}  // namespace mpic
