// The split axes (solver.split_axes): with M, D, K and R diagonal the condensed problem separates by axis but for
// the rows that couple the axes (half-spaces, the norm polytopes). Each axis with rows gets its own small QP (or, at
// long horizons, its own interior point); their answer is the full one when it meets the coupled rows, and one axis
// infeasible makes the full problem infeasible. The products are the condensed problem's recursions on one lane.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"
#include "mpic/mpic.hpp"
#include "mpic_internal.hpp"

namespace mpic {

using namespace mpic_internal;

// The per-axis products are the recursions of multiplyRows and hessianTimes on one lane, in scalars.
void Mpic::multiplyAxisRows(const AxisProblem& ax, const Eigen::VectorXd& x, Eigen::VectorXd& out) const {
  const int nr = static_cast<int>(ax.rows.size());
  const int* step = ax.row_step.data();
  const double* cp = ax.row_p.data();
  const double* cv = ax.row_v.data();
  double u = 0.0, p = 0.0, v = 0.0;
  int j = 0;
  for (int k = 1; k <= params_.Np; ++k) {
    u += x[k - 1];
    model_.integrate(p, v, u);
    for (; j < nr && step[j] == k; ++j) out[j] = cp[j] * p + cv[j] * v;  // rows are step-major
  }
}

void Mpic::axisHessianTimes(int axis, const Eigen::VectorXd& x, Eigen::VectorXd& Hx) const {
  // T x on the lane, weighted by R̄'s diagonal (R is diagonal when the axes are split), then Tᵀ by the adjoint
  // pass of residualTransposeTimes.
  const int Np = params_.Np;
  const double Ts = model_.period(), beta = model_.beta(), kappa = kappa_[axis], delta = delta_[axis];
  double u = 0.0, p = 0.0, v = 0.0;
  for (int k = 0; k < Np; ++k) {
    u += x[k];
    axis_r_[k] = Rblk_(axis, 3 * k + axis) * (u + kappa * p + delta * v);
    model_.integrate(p, v, u);
  }
  double mp = 0.0, mv = 0.0, sum = 0.0;
  for (int k = Np - 1; k >= 0; --k) {
    const double yk = axis_r_[k];
    sum += yk + beta * mp + Ts * mv;
    Hx[k] = sum;
    mv += delta * yk + Ts * mp;
    mp += kappa * yk;
  }
}

void Mpic::buildAxisProblems() {
  const int Np = params_.Np;
  axes_.clear();
  axis_r_.setZero(Np);
  if (!params_.solver.split_axes || m_ == 0) return;
  // With M, D, K diagonal the residual map is per axis, so H = Tᵀ R̄ T is block diagonal by axis exactly when R
  // is diagonal; the axis rows read one axis each. Their QPs are then a relaxation of the full one (the rows that
  // couple the axes left out): a solution of theirs that meets the coupled rows is the full problem's optimum,
  // and one of them infeasible makes the full problem infeasible.
  axes_.reserve(3);
  for (int i = 0; i < 3; ++i) {
    AxisProblem ax;
    ax.axis = i;
    for (int r = 0; r < m_; ++r)
      if (rows_[r].lane == i) ax.rows.push_back(r);
    if (ax.rows.empty()) continue;  // IC on this axis
    const int nr = static_cast<int>(ax.rows.size());
    ax.H.setZero(Np, Np);
    ax.root.setZero(Np, Np);
    ax.A.setZero(nr, Np);
    for (int j = 0; j < nr; ++j)
      for (int l = 0; l < Np; ++l) ax.A(j, l) = A_(ax.rows[j], 3 * l + i);
    ax.g.setZero(Np);
    ax.x.setZero(Np);
    ax.lb.setConstant(Np, -kInf);
    ax.ub.setConstant(Np, kInf);
    ax.lbA.resize(nr);
    ax.ubA.resize(nr);
    for (int j = 0; j < nr; ++j) {
      ax.lbA[j] = lbA_[ax.rows[j]];
      ax.ubA[j] = ubA_[ax.rows[j]];
    }
    ax.r0.setZero(Np);
    // The row values (p + cv v or v, times the row's scale) as coefficients of the axis' p_k and v_k: fixed, since
    // an axis row's direction is (a half-space's may move, but it is no axis row).
    ax.row_step.resize(nr);
    ax.row_p.resize(nr);
    ax.row_v.resize(nr);
    std::vector<AxisInteriorPoint::Row> rows;
    for (int j = 0; j < nr; ++j) {
      const int r = ax.rows[j];
      const bool position = rows_[r].kind == RowKind::Position;
      const double w = rows_[r].lane_w * scale_[r];  // an axis row's w is 1
      ax.row_step[j] = rows_[r].step;
      ax.row_p[j] = position ? w : 0.0;
      ax.row_v[j] = position ? cv_[r] * w : w;
      rows.push_back(AxisInteriorPoint::Row{ax.row_step[j], ax.row_p[j], ax.row_v[j]});
    }
    if (params_.solver.interior_point_horizon > 0 && Np >= params_.solver.interior_point_horizon)
      ax.ipm = std::make_unique<AxisInteriorPoint>(Np, rows);
    axes_.push_back(std::move(ax));
  }
  updateAxisHessians();
  for (std::size_t s = 0; s < axes_.size(); ++s) {
    AxisProblem& ax = axes_[s];
    ax.op = std::make_unique<AxisOperator>(*this, s);
    ax.solver = makeQpSolver(ax.H, ax.A, ax.lb, ax.ub, ax.lbA, ax.ubA, params_.solver, ax.op.get());
  }
}

void Mpic::updateAxisHessians() {
  const Eigen::Matrix3d& R = params_.R;
  separable_ = offDiagonalZero(R);
  for (AxisProblem& ax : axes_) {
    for (int l = 0; l < params_.Np; ++l)
      for (int k = 0; k < params_.Np; ++k) ax.H(k, l) = H_(3 * k + ax.axis, 3 * l + ax.axis);
    if (ax.ipm) {
      for (int k = 0; k < params_.Np; ++k) ax.r0[k] = Rbar_(3 * k + ax.axis, 3 * k + ax.axis);  // the weights
      ax.ipm->setModel(model_.period(), model_.beta(), kappa_[ax.axis], delta_[ax.axis], ax.r0);
    }
  }
}

bool Mpic::icMeetsAxis(const AxisProblem& ax) const {
  bool holds = true;
  for (std::size_t j = 0; j < ax.rows.size() && holds; ++j) {
    const int r = ax.rows[j];
    holds = rows_[r].lane_now != ax.axis || (values_[r] >= row_lo_[r] && values_[r] <= row_hi_[r]);
  }
  return holds;
}

void Mpic::loadAxis(AxisProblem& ax) const {
  const int i = ax.axis, nr = static_cast<int>(ax.rows.size());
  for (int k = 0; k < params_.Np; ++k) ax.g[k] = g_[3 * k + i];
  for (int j = 0; j < nr; ++j) {  // a half-space turned away from the axis is free here (and checked after)
    const int r = ax.rows[j];
    const bool own = rows_[r].lane_now == i;
    ax.lbA[j] = own ? lbA_[r] : -kInf;
    ax.ubA[j] = own ? ubA_[r] : kInf;
  }
}

QpOutcome Mpic::solveAxes(const SolveClock& clock, int& iterations, int& interior_point_axes, bool ic_values) {
  // The axes share the hard problem's iteration budget: together they are one solve of it.
  // du_ holds the start the coupled solve would get (IC, or zero without warm_start); each axis takes its lane.
  for (AxisProblem& ax : axes_)
    for (int k = 0; k < params_.Np; ++k) ax.x[k] = du_[3 * k + ax.axis];
  du_ = ic_;
  // The dual's changes on an axis before the interior point takes it (below): the other backends take the interior
  // point first, their solves not being hot-started changes (eiquadprog solves cold, ProxQP counts outer iterations,
  // qpOASES' capped hot starts measured slow); from interior_point_first_horizon on, so does the dual.
  const int after =
      params_.solver.backend == QpBackend::Dual && params_.Np < params_.solver.interior_point_first_horizon
          ? params_.solver.interior_point_after
          : 0;
  for (AxisProblem& ax : axes_) {
    const int i = ax.axis;
    // values_ of the IC plan (the skip check's): an axis whose rows it meets has IC as its own optimum.
    if (ic_values && icMeetsAxis(ax)) {
      if (ax.held > 0) {  // an axis the interior point held is free of its rows: the backend's again, from scratch
        ax.held = 0;
        ax.solver->forgetWorkingSet();
      }
      continue;
    }
    loadAxis(ax);
    const int left = params_.solver.max_iterations - iterations;
    if (left <= 0) return QpOutcome::MaxIterations;
    // With the interior point (Np >= interior_point_horizon), below interior_point_first_horizon: the backend,
    // hot-started (usually done in a change or two), gets interior_point_after active-set changes; out of them, the
    // interior point takes the axis and holds it, the backend trying again every interior_point_probe cycles from
    // its own working set (from an empty one once the interior point's solution has fewer active sides than that, or
    // IC meets the axis' rows). A bound pressed for many cycles is then the interior point's, and an axis whose active
    // set stands still (a vertex) the backend's, done in no change. From interior_point_first_horizon on the interior
    // point first: a change costs O(Np²) there, too much to try. An axis the interior point does not solve (an
    // infeasible one) goes back to the backend, which decides it exactly.
    QpResult res{QpOutcome::Failed, 0};
    const bool held = ax.held > 0, probe = held && ax.held >= params_.solver.interior_point_probe;
    if (!ax.ipm || (after > 0 && (!held || probe))) {
      const bool capped = ax.ipm && after < left;
      res = ax.solver->solve(ax.g, ax.lb, ax.ub, ax.lbA, ax.ubA, ax.x, clock.remaining(), capped ? after : left);
      iterations += res.iterations;
      if (!(capped && res.outcome == QpOutcome::MaxIterations)) {
        if (res.outcome != QpOutcome::Solved) return res.outcome;
        for (int k = 0; k < params_.Np; ++k) du_[3 * k + i] = ax.x[k];
        ax.held = 0;
        continue;
      }
    }
    for (int k = 0; k < params_.Np; ++k) ax.r0[k] = r0_[3 * k + i];
    res = ax.ipm->solve(ax.r0, ax.lbA, ax.ubA, ax.x, clock.remaining(),
                        std::min(params_.solver.max_iterations - iterations, kInteriorPointIterations),
                        params_.solver.warm_start);
    iterations += res.iterations;
    interior_point_axes += res.outcome == QpOutcome::Solved;
    if (res.outcome == QpOutcome::Solved && after > 0) {
      ax.held = probe ? 1 : ax.held + 1;  // cycles since it took the axis or the backend last tried
      if (ax.ipm->activeSides() < after) {
        ax.held = 0;
        ax.solver->forgetWorkingSet();
      }
    }
    if (res.outcome == QpOutcome::OverBudget) return res.outcome;
    if (res.outcome != QpOutcome::Solved) {
      const int rest = params_.solver.max_iterations - iterations;
      if (rest <= 0) return QpOutcome::MaxIterations;
      res = ax.solver->solve(ax.g, ax.lb, ax.ub, ax.lbA, ax.ubA, ax.x, clock.remaining(), rest);
      iterations += res.iterations;
      if (res.outcome != QpOutcome::Solved) return res.outcome;
      ax.held = 0;
    }
    for (int k = 0; k < params_.Np; ++k) du_[3 * k + i] = ax.x[k];
  }
  return QpOutcome::Solved;  // an axis without rows, or whose rows IC meets: IC
}

}  // namespace mpic
