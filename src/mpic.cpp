#include "mpic/mpic.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "axis_ipm.hpp"
#include "mpic/errors.hpp"
#include "qp_solver.hpp"
#include "step_cost.hpp"

namespace mpic {

MpicInput::MpicInput(int Np) : p_d(3, Np), v_d(3, Np), a_d(3, Np) {
  p_d.setZero();
  v_d.setZero();
  a_d.setZero();
}

void MpicInput::holdReference(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a) {
  p_d.colwise() = p;
  v_d.colwise() = v;
  a_d.colwise() = a;
}

void ConstraintValues::assign(const ConstraintParameters& c, int columns) {
  const int nh = static_cast<int>(c.halfspaces.size()), nv = static_cast<int>(c.velocity_halfspaces.size());
  position_lower = c.position_lower.replicate(1, columns);
  position_upper = c.position_upper.replicate(1, columns);
  velocity_lower = c.velocity_lower.replicate(1, columns);
  velocity_upper = c.velocity_upper.replicate(1, columns);
  halfspace_normals.resize(3, nh);
  halfspace_offsets.resize(nh, columns);
  for (int h = 0; h < nh; ++h) {
    halfspace_normals.col(h) = c.halfspaces[h].n;
    halfspace_offsets.row(h).setConstant(c.halfspaces[h].d);
  }
  velocity_halfspace_normals.resize(3, nv);
  velocity_halfspace_offsets.resize(nv, columns);
  for (int h = 0; h < nv; ++h) {
    velocity_halfspace_normals.col(h) = c.velocity_halfspaces[h].n;
    velocity_halfspace_offsets.row(h).setConstant(c.velocity_halfspaces[h].d);
  }
}

void ConstraintValues::clear() {
  position_lower.resize(3, 0);
  position_upper.resize(3, 0);
  velocity_lower.resize(3, 0);
  velocity_upper.resize(3, 0);
  halfspace_normals.resize(3, 0);
  halfspace_offsets.resize(0, 0);
  velocity_halfspace_normals.resize(3, 0);
  velocity_halfspace_offsets.resize(0, 0);
}

MpicOutput::MpicOutput(int Np) : planned_p(3, Np), planned_v(3, Np), planned_a(3, Np) {
  planned_p.setZero();
  planned_v.setZero();
  planned_a.setZero();
}

namespace {
constexpr double kActiveTolerance = 1e-9;    // normalised rows: [m/s²] of Δu along the row
constexpr double kFeasibleTolerance = 1e-9;  // physical excess a solved plan may show [m, m/s]
constexpr double kSoftSlackWeight = 1e-4;    // quadratic slack weight, relative to λmax(R)
constexpr double kTailCap = 4.0;  // a measured tail of the update counts as at most this many times their median
constexpr int kInteriorPointIterations = 60;  // of one axis' interior point before the backend takes the axis
// A step's norm-polytope rows are clear (left uncomputed by the checks) when the norm is below their level by this
// much per unit row: every facet then holds with that margin and none is active (kActiveTolerance).
constexpr double kClearMargin = 1e-6;
// The least speed limit a cycle may ask for [m/s]: at exactly 0 every facet of the speed polytope passes through
// the origin, all are active at once at every step and the active set degenerates (solves of 1.7 ms measured
// with a person standing next to the arm); 0.1 mm/s is a standstill for any arm.
constexpr double kStandstillSpeed = 1e-4;

/// A diagonal weight: the axes' problems separate, and H has no block between two axes.
bool offDiagonalZero(const Eigen::Matrix3d& R) {
  return R(0, 1) == 0.0 && R(0, 2) == 0.0 && R(1, 0) == 0.0 && R(1, 2) == 0.0 && R(2, 0) == 0.0 && R(2, 1) == 0.0;
}
}  // namespace

Mpic::Mpic(const MpicParameters& params, double period)
    : params_((params.validate(), params)), model_(params.impedance, period), n_(3 * params.Np), m_(0) {
  tail_cost_ = std::make_unique<StepCost>();
  buildCondensedProblem();
  last_f_.setZero();
  last_pd_.setZero(3, params_.Np);
  last_vd_.setZero(3, params_.Np);
  last_ad_.setZero(3, params_.Np);
  plan_u_.setZero(3, params_.Np);
  brake_in_ = MpicInput(params_.Np);
}

namespace detail {
int constraintFieldShape(const Eigen::Ref<const Eigen::MatrixXd>& m, int rows, int Np, bool upper, int columns) {
  if (m.cols() == 0) return 0;
  if (m.rows() != rows || (m.cols() != 1 && m.cols() != Np)) return -1;
  // One pass: every entry within the sanity limit or the infinity that frees the side (+inf for an upper level, −inf
  // for a lower one: the other admits nothing). A NaN fails both.
  const double free_side = upper ? kInf : -kInf;
  const auto a = m.leftCols(std::min<Eigen::Index>(m.cols(), std::max(columns, 1))).array();
  return (a.abs() <= kInputSanityLimit || a == free_side).all() ? 1 : -1;
}

int normalsShape(const Eigen::Ref<const Eigen::MatrixXd>& n, int count) {
  if (n.cols() == 0) return 0;
  if (n.rows() != 3 || n.cols() != count || !n.allFinite() || n.cwiseAbs().maxCoeff() > kInputSanityLimit) return -1;
  for (int h = 0; h < count; ++h)
    if (!(n.col(h).norm() > 1e-12)) return -1;
  return 1;
}
}  // namespace detail

bool ConstraintValues::applyTo(const ConstraintParameters& cs, int Np, ConstraintParameters* steps, int count,
                               unsigned groups) const {
  bool valid = true;
  const auto axis = [&](unsigned group, const Eigen::Matrix3Xd& m, Eigen::Vector3d ConstraintParameters::*field,
                        bool upper) {
    if (!(groups & group)) return;
    const int shape = detail::constraintFieldShape(m, 3, Np, upper, count);
    if (shape < 0) valid = false;
    for (int k = 0; k < count && shape >= 0; ++k)
      steps[k].*field = shape == 0 ? cs.*field : Eigen::Vector3d(m.col(std::min<Eigen::Index>(k, m.cols() - 1)));
  };
  axis(kPositionLower, position_lower, &ConstraintParameters::position_lower, false);
  axis(kPositionUpper, position_upper, &ConstraintParameters::position_upper, true);
  axis(kVelocityLower, velocity_lower, &ConstraintParameters::velocity_lower, false);
  axis(kVelocityUpper, velocity_upper, &ConstraintParameters::velocity_upper, true);
  const auto half = [&](unsigned group, const Eigen::Matrix3Xd& normals, const Eigen::MatrixXd& offsets,
                        std::vector<HalfSpace> ConstraintParameters::*field) {
    if (!(groups & group)) return;
    const std::vector<HalfSpace>& conf = cs.*field;
    const int n = static_cast<int>(conf.size());
    const int sn = detail::normalsShape(normals, n), so = detail::constraintFieldShape(offsets, n, Np, true, count);
    if (sn < 0 || so < 0) valid = false;
    for (int k = 0; k < count; ++k) {
      std::vector<HalfSpace>& hs = steps[k].*field;
      for (int h = 0; h < n; ++h) {
        if (sn == 0) hs[h].n = conf[h].n;
        if (sn == 1) hs[h].n = normals.col(h);
        if (so == 0) hs[h].d = conf[h].d;
        if (so == 1) hs[h].d = offsets(h, std::min<Eigen::Index>(k, offsets.cols() - 1));
      }
    }
  };
  half(kHalfSpaces, halfspace_normals, halfspace_offsets, &ConstraintParameters::halfspaces);
  half(kVelocityHalfSpaces, velocity_halfspace_normals, velocity_halfspace_offsets,
       &ConstraintParameters::velocity_halfspaces);
  return valid;
}

bool Mpic::applyValues(const ConstraintValues& in) {
  // No value given this cycle nor the last: every step keeps the configured levels, and the rows theirs.
  const bool none = in.position_lower.size() == 0 && in.position_upper.size() == 0 && in.velocity_lower.size() == 0 &&
                    in.velocity_upper.size() == 0 && in.halfspace_normals.size() == 0 &&
                    in.halfspace_offsets.size() == 0 && in.velocity_halfspace_normals.size() == 0 &&
                    in.velocity_halfspace_offsets.size() == 0;
  if (none && configured_levels_) return true;
  // Only the fields that differ from the last call's are applied again, and only the rows they set are rewritten:
  // a controller passes every field every cycle, most often unchanged, or with a few that move (a keep-out's offsets,
  // a wall). Compared entry by entry; a NaN never equals itself, so a rejected field is rejected again.
  const auto fields = [&](const auto& f) {  // f(i, field i) for every field
    f(0, in.position_lower);
    f(1, in.position_upper);
    f(2, in.velocity_lower);
    f(3, in.velocity_upper);
    f(4, in.halfspace_normals);
    f(5, in.halfspace_offsets);
    f(6, in.velocity_halfspace_normals);
    f(7, in.velocity_halfspace_offsets);
  };
  static constexpr std::array<unsigned, 8> kGroupOf{
      ConstraintValues::kPositionLower,      ConstraintValues::kPositionUpper,     ConstraintValues::kVelocityLower,
      ConstraintValues::kVelocityUpper,      ConstraintValues::kHalfSpaces,        ConstraintValues::kHalfSpaces,
      ConstraintValues::kVelocityHalfSpaces, ConstraintValues::kVelocityHalfSpaces};
  unsigned changed = 0;  // groups
  bool normals_changed = false;
  fields([&](int i, const auto& m) {
    if (applied_[i].equals(m)) return;
    changed |= kGroupOf[i];
    normals_changed = normals_changed || i == 4 || i == 6;
  });
  const auto allValid = [&] { return std::all_of(group_valid_.begin(), group_valid_.end(), [](bool v) { return v; }); };
  if (changed == 0) return allValid();
  configured_levels_ = none;
  for (int g = 0; g < ConstraintValues::kGroups; ++g)
    if (changed & (1u << g))
      group_valid_[g] = in.applyTo(params_.constraints, params_.Np, steps_.data(), params_.Np, 1u << g);
  if (normals_changed) updateInverseNorms();
  fields([&](int i, const auto& m) {
    if (changed & kGroupOf[i]) applied_[i].keep(m);
  });
  // The rows take their levels from their step; a half-space whose normal moved rewrites its rows of A.
  // A terminal row w·(p_Np + c v_Np) (braking from the plan's end stays inside) is written relative to a bound
  // that moves inward at the end of the preview: w·(p_Np − b) + c (w·v_Np − ḃ) <= 0, i.e. its level shifted by
  // c ḃ with ḃ the preview's last rate, so braking to the wall's own speed stays behind it (recursive feasibility
  // for a wall that goes on at that speed). A bound moving outward is not followed beyond the horizon.
  const int Np = params_.Np;
  const double Ts = model_.period();
  const auto tighten = [&](double level, double previous, double cv, bool upper) {
    if (cv == 0.0 || Np < 2 || !std::isfinite(level) || !std::isfinite(previous)) return level;
    const double rate = (level - previous) / Ts;
    return upper ? level + cv * std::min(rate, 0.0) : level + cv * std::max(rate, 0.0);
  };
  bool matrix_changed = false;
  const auto rewrite = [&](int r) {
    Row& row = rows_[r];
    const ConstraintParameters& s = steps_[row.step - 1];
    const ConstraintParameters& before = steps_[std::max(row.step - 2, 0)];
    const HalfSpace* h = nullptr;
    switch (row.origin) {
      case Origin::AxisPosition:
        row_lo_[r] = tighten(s.position_lower[row.index], before.position_lower[row.index], row.cv, false);
        row_hi_[r] = tighten(s.position_upper[row.index], before.position_upper[row.index], row.cv, true);
        break;
      case Origin::AxisVelocity:
        row_lo_[r] = s.velocity_lower[row.index];
        row_hi_[r] = s.velocity_upper[row.index];
        break;
      case Origin::HalfSpace: h = &s.halfspaces[row.index]; break;
      case Origin::VelocityHalfSpace: h = &s.velocity_halfspaces[row.index]; break;
      default: break;
    }
    if (!h) return;
    row_hi_[r] = row.origin == Origin::HalfSpace ? tighten(h->d, before.halfspaces[row.index].d, row.cv, true) : h->d;
    if (h->n != row.w) {
      row.w = h->n;
      setMatrixRow(r);
      matrix_changed = true;
      if (row.lane >= 0) row.lane_now = row.w == row.lane_dir ? row.lane : -1;
    }
  };
  static constexpr std::array<unsigned, 4> kRowGroups{
      ConstraintValues::kPositionLower | ConstraintValues::kPositionUpper,
      ConstraintValues::kVelocityLower | ConstraintValues::kVelocityUpper, ConstraintValues::kHalfSpaces,
      ConstraintValues::kVelocityHalfSpaces};
  for (std::size_t g = 0; g < level_rows_.size(); ++g)
    if (changed & kRowGroups[g])
      for (const int r : level_rows_[g]) rewrite(r);
  if (matrix_changed) {
    hard_->updateMatrices(nullptr, &A_);
    if (soft_) {
      As_.topLeftCorner(m_, n_) = A_;
      for (std::size_t j = 0; j < soft_rows_.size(); ++j)
        As_.block(m_ + static_cast<int>(j), 0, 1, n_) = A_.row(soft_rows_[j]);
      soft_->updateMatrices(nullptr, &As_);
    }
  }
  return allValid();
}

// The rows of the hard problem (A Δu) or of the soft one ([A Δu − S s; A_soft Δu + s], z = [Δu; s]), from the
// prediction.
class Mpic::RowOperator final : public RowProduct {
 public:
  RowOperator(const Mpic& mpic, bool soft) : mpic_(mpic), soft_(soft) {}
  void multiply(const Eigen::VectorXd& x, Eigen::VectorXd& Ax) const override {
    if (!soft_) return mpic_.multiplyRows(x, Ax);
    mpic_.multiplyRows(x.head(mpic_.n_), mpic_.soft_Ax_);
    Ax.head(mpic_.m_) = mpic_.soft_Ax_;
    for (std::size_t j = 0; j < mpic_.soft_rows_.size(); ++j) {
      const int r = mpic_.soft_rows_[j];
      const double s = x[mpic_.n_ + static_cast<int>(j)];
      Ax[r] -= s;
      Ax[mpic_.m_ + static_cast<int>(j)] = mpic_.soft_Ax_[r] + s;
    }
  }
  bool multiplySome(const Eigen::VectorXd& x, const int* rows, int count, Eigen::VectorXd& Ax) const override {
    if (soft_) return false;  // the soft rows' slacks: the solver's rows of A (the soft problem is solved rarely)
    mpic_.multiplySomeRows(x, rows, count, Ax);
    return true;
  }
  bool multiplyHessian(const Eigen::VectorXd& x, Eigen::VectorXd& Hx) const override {
    // The soft problem's Hessian is [H 0; 0 w I] (the slack weights).
    mpic_.hessianTimes(x.head(mpic_.n_), Hx);
    if (soft_)
      Hx.tail(x.size() - mpic_.n_) =
          mpic_.Hs_.diagonal().tail(x.size() - mpic_.n_).cwiseProduct(x.tail(x.size() - mpic_.n_));
    return true;
  }

 private:
  const Mpic& mpic_;
  bool soft_;
};

// One axis' rows and Hessian block for its own QP (solver.split_axes), from the full problem's prediction.
class Mpic::AxisOperator final : public RowProduct {
 public:
  AxisOperator(const Mpic& mpic, std::size_t slot) : mpic_(mpic), slot_(slot) {}
  void multiply(const Eigen::VectorXd& x, Eigen::VectorXd& Ax) const override {
    mpic_.multiplyAxisRows(mpic_.axes_[slot_], x, Ax);
  }
  bool multiplyHessian(const Eigen::VectorXd& x, Eigen::VectorXd& Hx) const override {
    mpic_.axisHessianTimes(mpic_.axes_[slot_].axis, x, Hx);
    return true;
  }

 private:
  const Mpic& mpic_;
  std::size_t slot_;  // in axes_ (the vector does not move after construction)
};

Mpic::AxisProblem::AxisProblem() = default;
Mpic::AxisProblem::AxisProblem(AxisProblem&&) noexcept = default;
Mpic::AxisProblem::~AxisProblem() = default;

Mpic::~Mpic() = default;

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

template <typename TimeLeft>
QpOutcome Mpic::solveAxes(const TimeLeft& time_left, int& iterations, int& interior_point_axes, bool ic_values) {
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
    const int i = ax.axis, nr = static_cast<int>(ax.rows.size());
    // values_ of the IC plan (the skip check's): an axis whose rows it meets has IC as its own optimum.
    bool ic_holds = ic_values;
    for (int j = 0; j < nr && ic_holds; ++j) {
      const int r = ax.rows[j];
      ic_holds = rows_[r].lane_now != i || (values_[r] >= row_lo_[r] && values_[r] <= row_hi_[r]);
    }
    if (ic_holds) {
      if (ax.held > 0) {  // an axis the interior point held is free of its rows: the backend's again, from scratch
        ax.held = 0;
        ax.solver->forgetWorkingSet();
      }
      continue;
    }
    for (int k = 0; k < params_.Np; ++k) ax.g[k] = g_[3 * k + i];
    for (int j = 0; j < nr; ++j) {  // a half-space turned away from the axis is free here (and checked after)
      const int r = ax.rows[j];
      const bool own = rows_[r].lane_now == i;
      ax.lbA[j] = own ? lbA_[r] : -kInf;
      ax.ubA[j] = own ? ubA_[r] : kInf;
    }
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
      res = ax.solver->solve(ax.g, ax.lb, ax.ub, ax.lbA, ax.ubA, ax.x, time_left(), capped ? after : left);
      iterations += res.iterations;
      if (!(capped && res.outcome == QpOutcome::MaxIterations)) {
        if (res.outcome != QpOutcome::Solved) return res.outcome;
        for (int k = 0; k < params_.Np; ++k) du_[3 * k + i] = ax.x[k];
        ax.held = 0;
        continue;
      }
    }
    for (int k = 0; k < params_.Np; ++k) ax.r0[k] = r0_[3 * k + i];
    res = ax.ipm->solve(ax.r0, ax.lbA, ax.ubA, ax.x, time_left(),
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
      res = ax.solver->solve(ax.g, ax.lb, ax.ub, ax.lbA, ax.ubA, ax.x, time_left(), rest);
      iterations += res.iterations;
      if (res.outcome != QpOutcome::Solved) return res.outcome;
      ax.held = 0;
    }
    for (int k = 0; k < params_.Np; ++k) du_[3 * k + i] = ax.x[k];
  }
  return QpOutcome::Solved;  // an axis without rows, or whose rows IC meets: IC
}

void Mpic::checkRows(double tolerance, bool until_infeasible) {
  // One pass over the rows of the last predict(): whether every one is within `tolerance` [m, m/s or m/s²] of its
  // bounds (a NaN fails) and within kActiveTolerance per unit row, how many are active (kActiveTolerance per unit
  // row), and whether one that couples the axes is. The polytope rows of a clear step hold and are not active.
  // `until_infeasible`: stop after the first step with a row out of its bounds (the rest of check_ is then partial).
  bool feasible = true, holds = true, coupled = false;
  int active = 0;
  const auto rows = [&](int begin, int end) {
    for (int r = begin; r < end; ++r) {
      const double v = values_[r], lo = row_lo_[r], hi = row_hi_[r], s = scale_[r];
      feasible = feasible && v <= hi + tolerance && v >= lo - tolerance;
      const double up = (hi - v) * s, down = (v - lo) * s;  // ±inf where a side is free
      holds = holds && up >= -kActiveTolerance && down >= -kActiveTolerance;
      if (up < kActiveTolerance || down < kActiveTolerance) {
        ++active;
        coupled = coupled || rows_[r].lane_now < 0;
      }
    }
  };
  const int S = speed_facets_;
  for (int k = 0; k < params_.Np; ++k) {
    const int* b = &step_begin_[3 * k];
    rows(b[0], clear_[2 * k] ? b[2] - S : b[2]);
    if (!clear_[2 * k + 1]) rows(b[2], b[3]);
    if (until_infeasible && !feasible) break;
  }
  check_ = {feasible, holds, coupled, active};
}

void Mpic::predictZeroStart(const Eigen::Ref<const Eigen::VectorXd>& du, int steps) const {
  Eigen::Vector3d u = Eigen::Vector3d::Zero(), p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
  for (int k = 0; k < steps; ++k) {
    u += du.segment<3>(3 * k);
    model_.integrate(p, v, u);
    row_z_.col(k) << p, v, u;
  }
}

void Mpic::multiplyRows(const Eigen::Ref<const Eigen::VectorXd>& du, Eigen::VectorXd& out) const {
  predictZeroStart(du, params_.Np);
  rowValues(row_z_, out, RowSet::All);
  out.array() *= scale_.array();
}

void Mpic::multiplySomeRows(const Eigen::VectorXd& du, const int* rows, int count, Eigen::VectorXd& out) const {
  if (count == 0) return;
  // The prediction of du up to the last step a row reads (rows ascending: the last row's), then each row from its
  // step's column: rowValues' formulas, one row at a time.
  predictZeroStart(du, rows_[rows[count - 1]].step);
  const double* d0 = dir_.col(0).data();
  const double* d1 = dir_.col(1).data();
  const double* d2 = dir_.col(2).data();
  const double* z = row_z_.data();
  for (int i = 0; i < count; ++i) {
    const int r = rows[i];
    const double* x = z + row_z_at_[r];  // p_k, v_k or u_{k−1}
    double value = d0[r] * x[0] + d1[r] * x[1] + d2[r] * x[2];
    if (cv_[r] != 0.0) value += cv_[r] * (d0[r] * x[3] + d1[r] * x[4] + d2[r] * x[5]);  // a terminal row: + c v_Np
    out[r] = value * scale_[r];
  }
}

namespace {
/// f(r) for r in [begin, end). A step's group has a few rows (a box's, a few half-spaces'), where a vectorized loop's
/// set-up costs more than its rows (measured: 65 instructions a group, for two or three rows): up to four are
/// written out, more go through the loop.
template <typename F>
inline void forRows(int begin, int end, F&& f) {
  switch (end - begin) {
    case 4: f(begin + 3); [[fallthrough]];
    case 3: f(begin + 2); [[fallthrough]];
    case 2: f(begin + 1); [[fallthrough]];
    case 1: f(begin); [[fallthrough]];
    case 0: return;
    default:
      for (int r = begin; r < end; ++r) f(r);
  }
}
}  // namespace

void Mpic::rowValues(const Eigen::Matrix<double, 9, Eigen::Dynamic>& z, Eigen::VectorXd& out, RowSet set) const {
  // Plain loops over each step's groups (dir_ is column-major: one array per coordinate), vectorized across a group's
  // rows (the pointers do not alias): at a few rows per group a fraction of the cost of Eigen's segment expressions.
  // RowSet::SkipClear leaves a step's norm-polytope rows as they are where ‖v_k‖ (‖u_k‖) is so far below their level
  // that every facet holds and none is active (clear_, read by checkRows): the stream's usual case, and most of the
  // rows. RowSet::NotPolytope leaves every polytope row as it is.
  const double* __restrict d0 = dir_.col(0).data();
  const double* __restrict d1 = dir_.col(1).data();
  const double* __restrict d2 = dir_.col(2).data();
  const double* __restrict cv = cv_.data();
  double* __restrict o = out.data();
  const int S = speed_facets_;
  for (int k = 0; k < params_.Np; ++k) {
    const double* x = z.col(k).data();   // p, v, u
    const int* b = &step_begin_[3 * k];  // this step's position, velocity and acceleration rows, then the next step
    const double p0 = x[0], p1 = x[1], p2 = x[2], v0 = x[3], v1 = x[4], v2 = x[5], u0 = x[6], u1 = x[7], u2 = x[8];
    forRows(b[0], b[1], [&](int r) {
      o[r] = d0[r] * p0 + d1[r] * p1 + d2[r] * p2 + cv[r] * (d0[r] * v0 + d1[r] * v1 + d2[r] * v2);
    });
    bool clear_v = set == RowSet::NotPolytope, clear_a = clear_v;
    if (set == RowSet::SkipClear) {  // a NaN state is never clear
      // The level of a block: that of its first row (all of a step's speed rows share λ_k's; the acceleration rows
      // theirs).
      clear_v = S > 0 && (row_hi_[b[2] - S] - std::sqrt(v0 * v0 + v1 * v1 + v2 * v2)) * speed_scale_[k] > kClearMargin;
      clear_a = accel_facets_ > 0 &&
                (row_hi_[b[2]] - std::sqrt(u0 * u0 + u1 * u1 + u2 * u2)) * accel_scale_[k] > kClearMargin;
      clear_[2 * k] = clear_v;
      clear_[2 * k + 1] = clear_a;
    }
    const int v_end = clear_v ? b[2] - S : b[2];  // the speed rows close the velocity group
    forRows(b[1], v_end, [&](int r) { o[r] = d0[r] * v0 + d1[r] * v1 + d2[r] * v2; });
    if (!clear_a)
      for (int r = b[2]; r < b[3]; ++r) o[r] = d0[r] * u0 + d1[r] * u1 + d2[r] * u2;
  }
}

// The residual map r = T Δu + r0 per axis is T = G Φ (Φ: the running sum u_k = Σ_{j<=k} Δu_j; G: r_k = u_k + κ p_k
// + δ v_k on the prediction from a zero start, κ = K/M, δ = D/M). So T, T⁻¹ and Tᵀ act by one pass over the horizon,
// O(Np) per axis instead of the dense O(Np²), and they equal the matrices T_, T_⁻¹ and T_ᵀ to rounding.
template <typename In, typename Out>
void Mpic::residualTimes(const In& du, Out&& out) const {
  Eigen::Vector3d u = Eigen::Vector3d::Zero(), p = u, v = u;
  for (int k = 0; k < params_.Np; ++k) {
    u += du.template segment<3>(3 * k);
    out.template segment<3>(3 * k) = u.array() + kappa_ * p.array() + delta_ * v.array();
    model_.integrate(p, v, u);
  }
}

void Mpic::residualSolve(const Eigen::VectorXd& r, Eigen::VectorXd& du) const {
  Eigen::Vector3d prev = Eigen::Vector3d::Zero(), p = prev, v = prev;
  for (int k = 0; k < params_.Np; ++k) {
    const Eigen::Vector3d u = r.segment<3>(3 * k).array() - kappa_ * p.array() - delta_ * v.array();
    du.segment<3>(3 * k) = u - prev;
    prev = u;
    model_.integrate(p, v, u);
  }
}

template <typename Out>
void Mpic::residualTransposeTimes(const Eigen::VectorXd& y, Out&& out) const {
  // (Gᵀ y)_j = y_j + Σ_{k>j} (κ c(k, j) + δ Ts) y_k through the adjoint state (μp, μv) of the prediction, then Φᵀ:
  // the running sum from the end.
  const double Ts = model_.period(), beta = model_.beta();
  Eigen::Array3d mp = Eigen::Array3d::Zero(), mv = mp, sum = mp;
  for (int k = params_.Np - 1; k >= 0; --k) {
    const Eigen::Array3d yk = y.segment<3>(3 * k).array();
    sum += yk + beta * mp + Ts * mv;
    out.template segment<3>(3 * k) = sum;
    mv += delta_ * yk + Ts * mp;
    mp += kappa_ * yk;
  }
}

void Mpic::weightResidual(Eigen::VectorXd& r) const {
  for (int k = 0; k < params_.Np; ++k) r.segment<3>(3 * k) = Rblk_.middleCols<3>(3 * k) * r.segment<3>(3 * k);
}

void Mpic::hessianTimes(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::VectorXd& Hx) const {
  residualTimes(x, hess_r_);
  weightResidual(hess_r_);
  residualTransposeTimes(hess_r_, Hx.head(n_));
}

void Mpic::buildResidualMap(bool structured) {
  const int Np = params_.Np;
  const double Ts = model_.period();
  const double beta = model_.beta();
  const auto& imp = params_.impedance;
  // Coefficient of u_j in p_k (j < k): p_k = p_0 + k Ts v_0 + Σ_j c(k, j) u_j, v_k = v_0 + Ts Σ_{j<k} u_j.
  auto c = [&](int k, int j) { return j < k ? beta + Ts * Ts * (k - 1 - j) : 0.0; };
  // Residual r_k = u_k + Γ x_k − (a_d,k + Γ x_d,k), k = 0…Np−1 (Eq. 14-16), as T Δu + r0: r = G u + ... with G
  // lower triangular, G(k, j) = δ_kj + κ c(k, j) + δ Ts (j < k), and T = G Φ with Φ the cumulative sum (Eq. 23).
  for (int i = 0; i < 3; ++i) {
    kappa_[i] = imp.K[i] / imp.M[i];
    delta_[i] = imp.D[i] / imp.M[i];
  }
  // T's lane of each axis is Toeplitz, T(3k+i, 3l+i) = t_i(k − l) with t_i(d) = 1 + Σ_{j=1..d} G(j, 0) (G(k, l)
  // depends on k − l): the first column once, in O(Np), then copied along the diagonals.
  for (int i = 0; i < 3; ++i) {
    const double kappa = kappa_[i], delta = delta_[i];
    double acc = 0.0;
    for (int d = 0; d < Np; ++d) {
      acc += d == 0 ? 1.0 : kappa * c(d, 0) + delta * Ts;
      w_[3 * d + i] = acc;  // G Φ applied to u_{-1}: Σ_j G(k, j) = t_i(k)
    }
    for (int l = 0; l < Np; ++l)
      for (int k = l; k < Np; ++k) T_(3 * k + i, 3 * l + i) = w_[3 * (k - l) + i];
  }
  for (int k = 0; k < Np; ++k) {
    decay_pow_[k] = std::pow(params_.residual_decay, k);
    Rblk_.middleCols<3>(3 * k) = decay_pow_[k] * params_.R;
    Rbar_.block<3, 3>(3 * k, 3 * k) = Rblk_.middleCols<3>(3 * k);
  }
  // H = Tᵀ R̄ T (Eq. 28; strictly convex: T has an identity diagonal).
  if (!structured) {
    // At configuration: the dense products (54 Np³ multiply-adds, once).
    const Eigen::Matrix3d& R = params_.R;
    hessian_couples_ = !offDiagonalZero(R);  // else the products leave the blocks between two axes exactly zero
    TtR_.noalias() = T_.transpose() * Rbar_;
    H_.noalias() = TtR_ * T_;
    Ht_ = H_.transpose();
    H_ += Ht_;
    H_ *= 0.5;
  } else {
    // In an impedance ramp, every cycle: from the structure. T is lower triangular per axis, T(3k+i, 3l+i) =
    // t_i(k, l) for l <= k, and R̄ block diagonal, so H(3a+i, 3b+j) = Σ_{k >= max(a, b)} t_i(k, a) R_k(i, j)
    // t_j(k, b): about 1.5 Np³ multiply-adds, symmetric by construction, equal to the dense products to rounding
    // (Mpic.HessianEqualsTheDenseProduct). TtR_ holds t_i(k, a) R_k(i, j) at (3a+i, 3k+j). Configuration keeps
    // the dense products: the rounding difference alone made the ProxQP backend stop converging on a bound that
    // jumps (MovingBounds.ABoundThatJumpsInwardIsMetWithinTheAccelerationLimit), its warm start being that fragile.
    const Eigen::Matrix3d& R = params_.R;
    if (offDiagonalZero(R)) {
      // A diagonal R (the usual one): the blocks that couple two axes are zero, and T's lane of axis i is
      // Toeplitz, t(k − l) (T = G Φ and both are), with R_k = decay^k R. So, for b <= a, H_i(a, b) = Σ_{k >= a}
      // t(k − a) R_k t(k − b) = decay^a Ĥ(a, b) with Ĥ(a, b) = Ĥ(a + 1, b + 1) + t(N − 1 − a) R_{N−1−a} t(N − 1 − b)
      // (N = Np): each diagonal from its last entry up, O(Np²) against the sums' O(Np³). Every term is positive
      // (t >= 0, as κ, δ > 0): the recurrence adds without cancelling, equal to the sums to rounding.
      if (hessian_couples_) H_.setZero();
      hessian_couples_ = false;
      for (int i = 0; i < 3; ++i) {
        const auto t = [&](int d) { return T_(3 * d + i, i); };
        for (int d = 0; d < Np; ++d) {  // the diagonal a − b = d
          double h = 0.0;
          for (int a = Np - 1, b = Np - 1 - d; b >= 0; --a, --b) {
            h += (t(Np - 1 - a) * Rblk_(i, 3 * (Np - 1 - a) + i)) * t(Np - 1 - b);
            H_(3 * a + i, 3 * b + i) = H_(3 * b + i, 3 * a + i) = decay_pow_[a] * h;
          }
        }
      }
    } else {
      hessian_couples_ = true;
      for (int a = 0; a < Np; ++a)
        for (int k = a; k < Np; ++k)
          for (int i = 0; i < 3; ++i) {
            const double t = T_(3 * k + i, 3 * a + i);
            for (int j = 0; j < 3; ++j) TtR_(3 * a + i, 3 * k + j) = t * Rblk_(i, 3 * k + j);
          }
      for (int a = 0; a < Np; ++a)
        for (int b = 0; b <= a; ++b)
          for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
              double sum = 0.0;
              for (int k = a; k < Np; ++k) sum += TtR_(3 * a + i, 3 * k + j) * T_(3 * k + j, 3 * b + j);
              H_(3 * a + i, 3 * b + j) = sum;
              H_(3 * b + j, 3 * a + i) = sum;
            }
    }
  }
  hess_r_.setZero(n_);
  if (!(params_.R == lambda_R_)) {  // an impedance ramp that keeps R: not again every cycle
    lambda_R_ = params_.R;
    lambda_max_R_ = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(params_.R).eigenvalues().maxCoeff();
  }
}

void Mpic::buildHessianRoot() {
  // J0 = T⁻¹ L̄⁻ᵀ with R̄ = L̄ L̄ᵀ: J0 J0ᵀ = T⁻¹ R̄⁻¹ T⁻ᵀ = (Tᵀ R̄ T)⁻¹ = H⁻¹. T⁻¹ is lower triangular Toeplitz per axis
  // (T = G Φ is: both factors are), so its columns are shifts of the first, τ_i(d) at d = k − l; L̄⁻ᵀ is block
  // diagonal, decay^(−l/2) L_R⁻ᵀ at block l. So J0(3k+i, 3l+j) = τ_i(k − l) decay^(−l/2) (L_R⁻ᵀ)_ij: O(Np²).
  const int Np = params_.Np;
  hess_r_.setZero(n_);
  hess_r_.head<3>().setOnes();
  residualSolve(hess_r_, root_col_);  // τ_i(k) at 3k + i
  hess_r_.setZero(n_);
  const Eigen::Matrix3d LinvT = Eigen::Matrix3d(params_.R.llt().matrixL())
                                    .transpose()
                                    .triangularView<Eigen::Upper>()
                                    .solve(Eigen::Matrix3d::Identity());
  for (int l = 0; l < Np; ++l) {  // (the blocks above the diagonal stay zero, as configured)
    const double s = 1.0 / std::sqrt(decay_pow_[l]);
    for (int k = l; k < Np; ++k)
      for (int i = 0; i < 3; ++i) {
        const double tau = root_col_[3 * (k - l) + i] * s;
        for (int j = 0; j < 3; ++j) Hroot_(3 * k + i, 3 * l + j) = tau * LinvT(i, j);
      }
  }
}

void Mpic::setMatrixRow(int r) {
  Row& row = rows_[r];
  const int Np = params_.Np;
  for (int l = 0; l < Np; ++l) {
    double s = 0.0;
    switch (row.kind) {
      case RowKind::Position: s = Ap_(row.step - 1, l) + row.cv * Av_(row.step - 1, l); break;
      case RowKind::Velocity: s = Av_(row.step - 1, l); break;
      case RowKind::Acceleration: s = l < row.step ? 1.0 : 0.0; break;
    }
    A_.block<1, 3>(r, 3 * l) = s * row.w.transpose();
  }
  row.scale = 1.0 / A_.row(r).norm();  // unit rows: conditioning, and one penalty scale for all
  A_.row(r) *= row.scale;
  dir_.row(r) = row.w.transpose();  // the row's value from its step's prediction (rowValues)
  cv_[r] = row.cv;
  scale_[r] = row.scale;
}

void Mpic::buildCondensedProblem() {
  const int Np = params_.Np;
  const double Ts = model_.period();
  const double beta = model_.beta();
  auto c = [&](int k, int j) { return j < k ? beta + Ts * Ts * (k - 1 - j) : 0.0; };  // as in buildResidualMap

  T_.setZero(n_, n_);
  w_.setZero(n_);
  Rbar_.setZero(n_, n_);
  Rblk_.setZero(3, n_);
  TtR_.setZero(n_, n_);
  H_.setZero(n_, n_);
  Ht_.setZero(n_, n_);
  Hroot_.setZero(n_, n_);
  root_col_.setZero(n_);
  decay_pow_.setZero(Np);
  buildResidualMap();

  // Predicted p_k, v_k at steps k = 1…Np as functions of Δu (Eq. 25), the same for every axis.
  Ap_.setZero(Np, Np);
  Av_.setZero(Np, Np);
  cp_u_.setZero(Np);
  for (int k = 1; k <= Np; ++k) {
    for (int j = 0; j < k; ++j) cp_u_[k - 1] += c(k, j);
    for (int l = 0; l < k; ++l) {
      double s = 0.0;
      for (int j = l; j < k; ++j) s += c(k, j);
      Ap_(k - 1, l) = s;
      Av_(k - 1, l) = Ts * (k - l);
    }
  }

  // Rows, step-major. Position rows whose Δu coefficients vanish (forward Euler, step 1: p_1 is fixed
  // by the current state) carry no decision and are left out of the QP.
  const auto& cs = params_.constraints;
  const NormPolytope poly(cs.norm_facets);
  const bool speed = std::isfinite(cs.speed_limit), accel = std::isfinite(cs.acceleration_limit);
  const double r_v = cs.speed_limit * poly.offset, r_a = cs.acceleration_limit * poly.offset;
  brake_accel_ = accel ? r_a : kInf;
  speed_offset_ = poly.offset;
  // With both norm limits, position rows get a terminal twin w·(p_Np + c v_Np) within the same limits,
  // c = v_max / a_brake: braking from the end of any admissible plan at a_brake then stays inside, and so
  // does the shifted plan completed by one braking step (recursive feasibility under the acceleration limit).
  const double c_term = speed && accel ? cs.speed_limit / r_a : 0.0;
  const auto positionDecided = [&](int k, double cv) {
    return (Ap_.row(k - 1) + cv * Av_.row(k - 1)).cwiseAbs().maxCoeff() > 0.0;
  };
  rows_.clear();
  std::vector<double> lo, hi;  // each row's physical limits, in row order
  const auto add = [&](const Row& row, double l, double h) {
    rows_.push_back(row);
    lo.push_back(l);
    hi.push_back(h);
  };
  for (int k = 1; k <= Np; ++k) {
    const int n_terms = k == Np && c_term > 0.0 ? 2 : 1;
    for (int t = 0; t < n_terms; ++t) {
      const double cv = t == 0 ? 0.0 : c_term;
      if (!positionDecided(k, cv)) continue;
      for (int i = 0; i < 3; ++i)
        if (std::isfinite(cs.position_lower[i]) || std::isfinite(cs.position_upper[i]))
          add({k, RowKind::Position, Eigen::Vector3d::Unit(i), cv, 1.0, Origin::AxisPosition, i}, cs.position_lower[i],
              cs.position_upper[i]);
      for (std::size_t h = 0; h < cs.halfspaces.size(); ++h)
        add({k, RowKind::Position, cs.halfspaces[h].n, cv, 1.0, Origin::HalfSpace, static_cast<int>(h)}, -kInf,
            cs.halfspaces[h].d);
    }
    for (int i = 0; i < 3; ++i)
      if (std::isfinite(cs.velocity_lower[i]) || std::isfinite(cs.velocity_upper[i]))
        add({k, RowKind::Velocity, Eigen::Vector3d::Unit(i), 0.0, 1.0, Origin::AxisVelocity, i}, cs.velocity_lower[i],
            cs.velocity_upper[i]);
    for (std::size_t h = 0; h < cs.velocity_halfspaces.size(); ++h)
      add({k, RowKind::Velocity, cs.velocity_halfspaces[h].n, 0.0, 1.0, Origin::VelocityHalfSpace, static_cast<int>(h)},
          -kInf, cs.velocity_halfspaces[h].d);
    if (speed)
      for (const auto& n : poly.normals) add({k, RowKind::Velocity, n, 0.0, 1.0, Origin::Speed, 0}, -kInf, r_v);
    if (accel)
      for (const auto& n : poly.normals)
        add({k, RowKind::Acceleration, n, 0.0, 1.0, Origin::Acceleration, 0}, -kInf, r_a);
  }
  m_ = static_cast<int>(rows_.size());
  row_lo_ = Eigen::Map<const Eigen::VectorXd>(lo.data(), m_);
  row_hi_ = Eigen::Map<const Eigen::VectorXd>(hi.data(), m_);
  A_.setZero(m_, n_);
  dir_.setZero(m_, 3);
  cv_.setZero(m_);
  scale_.setZero(m_);
  values_.setZero(m_);
  // Rows are step-major and, within a step, position, velocity, acceleration rows: the first row of each group.
  step_begin_.assign(3 * Np + 1, m_);
  for (int r = m_ - 1; r >= 0; --r) step_begin_[3 * (rows_[r].step - 1) + static_cast<int>(rows_[r].kind)] = r;
  for (int i = 3 * Np - 1; i >= 0; --i) step_begin_[i] = std::min(step_begin_[i], step_begin_[i + 1]);
  row_z_at_.resize(m_);
  for (int r = 0; r < m_; ++r) row_z_at_[r] = 9 * (rows_[r].step - 1) + 3 * static_cast<int>(rows_[r].kind);
  for (int r = 0; r < m_; ++r) setMatrixRow(r);
  // Each row's axis, if it reads one (Row::lane): the axis rows, and the half-spaces whose direction has one
  // non-zero component (the norm polytopes' facets stay with the coupled QP: their level is shared by the step).
  for (int r = 0; r < m_; ++r) {
    Row& row = rows_[r];
    row.lane = -1;
    if (row.onAxis()) {
      row.lane = row.index;
      row.lane_w = 1.0;
    } else if (row.origin == Origin::HalfSpace || row.origin == Origin::VelocityHalfSpace) {
      int nonzero = 0, axis = 0;
      for (int i = 0; i < 3; ++i)
        if (row.w[i] != 0.0) {
          ++nonzero;
          axis = i;
        }
      if (nonzero == 1) {
        row.lane = axis;
        row.lane_w = row.w[axis];
      }
    }
    row.lane_now = row.lane;
    row.lane_dir = row.w;
  }
  // The norm polytopes' rows of each step: the last speed_facets_ of its velocity group and its whole acceleration
  // group (checked here: rowValues, checkRows and fillLinearTerms rely on it), with the least scale of each block.
  speed_facets_ = speed ? static_cast<int>(poly.normals.size()) : 0;
  accel_facets_ = accel ? static_cast<int>(poly.normals.size()) : 0;
  speed_scale_.setConstant(Np, kInf);
  accel_scale_.setConstant(Np, kInf);
  clear_.assign(2 * Np, 0);
  for (int k = 0; k < Np; ++k) {
    const int* b = &step_begin_[3 * k];
    for (int r = b[2] - speed_facets_; r < b[2]; ++r) {
      if (rows_[r].origin != Origin::Speed) throw std::logic_error("Mpic: the speed rows are out of place");
      speed_scale_[k] = std::min(speed_scale_[k], scale_[r]);
    }
    if (b[3] - b[2] != accel_facets_) throw std::logic_error("Mpic: the acceleration rows are out of place");
    for (int r = b[2]; r < b[3]; ++r) accel_scale_[k] = std::min(accel_scale_[k], scale_[r]);
  }
  steps_.assign(Np, cs);
  inv_norm_p_.setZero(static_cast<Eigen::Index>(cs.halfspaces.size()), Np);
  inv_norm_v_.setZero(static_cast<Eigen::Index>(cs.velocity_halfspaces.size()), Np);
  updateInverseNorms();
  {  // applyValues' record of the last values: room for every field at Np columns
    const Eigen::Index nh = static_cast<Eigen::Index>(cs.halfspaces.size()),
                       nv = static_cast<Eigen::Index>(cs.velocity_halfspaces.size());
    const std::array<Eigen::Index, 8> capacity{3 * Np, 3 * Np, 3 * Np, 3 * Np, 3 * nh, nh * Np, 3 * nv, nv * Np};
    for (std::size_t i = 0; i < applied_.size(); ++i) applied_[i] = AppliedField{Eigen::VectorXd::Zero(capacity[i])};
    group_valid_.fill(true);
    for (auto& rows : level_rows_) rows.clear();
    for (int r = 0; r < m_; ++r) {
      const Origin o = rows_[r].origin;
      const int g = o == Origin::AxisPosition        ? 0
                    : o == Origin::AxisVelocity      ? 1
                    : o == Origin::HalfSpace         ? 2
                    : o == Origin::VelocityHalfSpace ? 3
                                                     : -1;
      if (g >= 0) level_rows_[static_cast<std::size_t>(g)].push_back(r);
    }
  }
  offset_.setZero(m_);
  pred_p_.setZero(3, Np);
  pred_v_.setZero(3, Np);
  pred_u_.setZero(3, Np);
  pred_z_.setZero(9, Np);
  free_z_.setZero(9, Np);

  g_.setZero(n_);
  r0_.setZero(n_);
  resid_.setZero(n_);
  du_.setZero(n_);
  lbA_.resize(m_);
  ubA_.resize(m_);
  // The sides that exist: both of an axis row (a per-cycle value may set or free either), the upper of a
  // half-space or norm-limit row.
  for (int r = 0; r < m_; ++r) {
    const bool axis = rows_[r].onAxis();
    lbA_[r] = axis || std::isfinite(row_lo_[r]) ? 0.0 : -kInf;
    ubA_[r] = axis || std::isfinite(row_hi_[r]) ? 0.0 : kInf;
  }
  ic_.setZero(n_);
  if (m_ == 0) return;

  free_lb_.setConstant(n_, -kInf);
  free_ub_.setConstant(n_, kInf);
  row_z_.setZero(9, Np);
  row_operator_ = std::make_unique<RowOperator>(*this, false);
  hard_ = makeQpSolver(H_, A_, free_lb_, free_ub_, lbA_, ubA_, params_.solver, row_operator_.get());
  buildAxisProblems();

  if (params_.solver.soft_constraints) {
    // Velocity rows stay hard, relaxed only as far as braking at the acceleration limit needs (without an
    // acceleration limit nothing is relaxed: a_c is free, v_1 = v_0 + Ts a_0); acceleration rows stay hard
    // (u = 0 meets them); position rows get one slack each with an exact L1 penalty. The soft problem is
    // therefore always feasible and returns the least position excess the velocity bounds allow.
    // z = [Δu; s]:  rows r: A_r Δu − s_j <= ub_r (velocity rows: lb_r <= A_r Δu <= ub_r),
    //               rows m + j: A_r Δu + s_j >= lb_r,  s >= 0.
    soft_rows_.clear();
    for (int r = 0; r < m_; ++r)
      if (rows_[r].kind == RowKind::Position) soft_rows_.push_back(r);
    const int ms = static_cast<int>(soft_rows_.size());
    const int ns = n_ + ms;
    Hs_.setZero(ns, ns);
    Hs_.topLeftCorner(n_, n_) = H_;
    Hs_.bottomRightCorner(ms, ms).diagonal().setConstant(kSoftSlackWeight * lambda_max_R_);
    As_.setZero(m_ + ms, ns);
    As_.topLeftCorner(m_, n_) = A_;
    for (int j = 0; j < ms; ++j) {
      As_(soft_rows_[j], n_ + j) = -1.0;
      As_.block(m_ + j, 0, 1, n_) = A_.row(soft_rows_[j]);
      As_(m_ + j, n_ + j) = 1.0;
    }
    soft_g_.setZero(ns);
    soft_g_.tail(ms).setConstant(params_.solver.soft_penalty * lambda_max_R_);
    soft_lb_.resize(ns);
    soft_ub_.setConstant(ns, kInf);
    soft_lb_.head(n_).setConstant(-kInf);
    soft_lb_.tail(ms).setZero();
    soft_lbA_.resize(m_ + ms);
    soft_ubA_.setConstant(m_ + ms, kInf);
    fillSoftBounds();
    soft_x_.setZero(ns);
    soft_Ax_.setZero(m_);
    soft_operator_ = std::make_unique<RowOperator>(*this, true);
    soft_ = makeQpSolver(Hs_, As_, soft_lb_, soft_ub_, soft_lbA_, soft_ubA_, params_.solver, soft_operator_.get());
  }
}

void Mpic::fillSoftBounds() {
  const int ms = static_cast<int>(soft_rows_.size());
  soft_lbA_.head(m_) = lbA_;
  soft_ubA_.head(m_) = ubA_;
  if (std::isfinite(brake_accel_) && reset_) {
    // The braking plan from v_0 meets every acceleration row; velocity rows are widened to admit it.
    Eigen::Vector3d v = state_.v;
    for (int k = 0; k < params_.Np; ++k) {
      v += model_.period() * model_.brakingInput(v, brake_accel_);
      pred_v_.col(k) = v;
    }
    for (int r = 0; r < m_; ++r) {
      const Row& row = rows_[r];
      if (row.kind != RowKind::Velocity) continue;
      const double vb = row.w.dot(pred_v_.col(row.step - 1));
      if (std::isfinite(row_hi_[r]) && vb > row_hi_[r]) soft_ubA_[r] = (vb - offset_[r]) * row.scale;
      if (std::isfinite(row_lo_[r]) && vb < row_lo_[r]) soft_lbA_[r] = (vb - offset_[r]) * row.scale;
    }
  }
  for (int j = 0; j < ms; ++j) {
    soft_lbA_[soft_rows_[j]] = -kInf;
    soft_lbA_[m_ + j] = lbA_[soft_rows_[j]];
  }
}

double Mpic::reset(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c, const Eigen::Vector3d& a_prev) {
  state_.p = p_c;
  state_.v = v_c;
  state_.a = a_prev;
  last_f_.setZero();
  last_pd_.colwise() = p_c;
  last_vd_.colwise() = v_c;
  last_ad_.setZero();
  plan_valid_steps_ = 0;
  reset_ = true;
  return params_.constraints.excess(p_c, v_c);
}

void Mpic::correct(const Eigen::Vector3d& p_c, const Eigen::Vector3d& v_c) {
  state_.p = p_c;
  state_.v = v_c;
  plan_valid_steps_ = 0;
}

Status Mpic::brake(MpicOutput& out, const ConstraintValues* limits) {
  MpicInput& in = brake_in_;
  in.f_ext.setZero();
  CartesianCommand x = state_;
  for (int k = 0; k < params_.Np; ++k) {
    in.p_d.col(k) = x.p;
    in.v_d.col(k) = x.v;
    in.a_d.col(k) = model_.brakingInput(x.v, brake_accel_);
    model_.integrate(x.p, x.v, in.a_d.col(k));
  }
  const bool limits_ok = !limits || m_ == 0 || applyValues(*limits);
  braking_ = true;  // the values are applied above (or kept), not from the stop's own input
  Status status = update(in, out);
  braking_ = false;
  if (!limits_ok && isSolved(status)) status = out.status = Status::InvalidInput;
  return status;
}

void Mpic::setImpedance(const ImpedanceParameters& impedance, const Eigen::Matrix3d& R, double ramp_time) {
  // Checked without allocating when valid (the field validators build their names as strings).
  const auto within = [](const Eigen::Vector3d& x, double lo, double hi) {
    return x.allFinite() && x.minCoeff() >= lo && x.maxCoeff() <= hi;
  };
  if (!(within(impedance.M, 1e-3, 1e6) && within(impedance.D, 1e-300, 1e6) && within(impedance.K, 1e-300, 1e6)))
    impedance.validate("impedance");  // the field ranges (parameters.hpp): throws naming the field
  if (impedance.discretization != params_.impedance.discretization)
    detail::fail("impedance.discretization", toString(impedance.discretization),
                 std::string("must stay ") + toString(params_.impedance.discretization) +
                     " (the prediction's structure is fixed at configuration)");
  if (!R.allFinite() || (R - R.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + R.cwiseAbs().maxCoeff()))
    detail::fail("R", R.cwiseAbs().maxCoeff(), "must be finite and symmetric [s⁴/m²]");
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(R).eigenvalues().minCoeff();
  if (!(lmin > 0.0)) detail::fail("R", lmin, "must be positive definite (smallest eigenvalue shown) [s⁴/m²]");
  if (!(std::isfinite(ramp_time) && ramp_time >= 0.0))
    detail::fail("ramp_time", ramp_time, "must be finite and >= 0 [s]");
  ramp_from_ = params_.impedance;
  ramp_R_from_ = params_.R;
  ramp_to_ = impedance;
  ramp_R_to_ = R;
  ramp_cycles_ = std::max(1, static_cast<int>(std::ceil(ramp_time / model_.period() - 1e-9)));
  ramp_done_ = 0;
}

void Mpic::stepImpedanceRamp() {
  ++ramp_done_;
  const double s = static_cast<double>(ramp_done_) / ramp_cycles_;
  ImpedanceParameters& imp = params_.impedance;
  imp.M = ramp_from_.M + s * (ramp_to_.M - ramp_from_.M);
  imp.D = ramp_from_.D + s * (ramp_to_.D - ramp_from_.D);
  imp.K = ramp_from_.K + s * (ramp_to_.K - ramp_from_.K);
  params_.R = ramp_R_from_ + s * (ramp_R_to_ - ramp_R_from_);
  if (ramp_done_ == ramp_cycles_) {  // exactly the target at the end
    imp = ramp_to_;
    params_.R = ramp_R_to_;
  }
  model_.retune(imp);  // within the validated ends' ranges, as their interpolation is
  buildResidualMap(true);
  if (m_ == 0) return;
  // The dual backend takes a square root of H⁻¹ from the structure instead of factoring H (O(Np²) against
  // O(Np³)); the others refactor.
  const bool rooted = params_.solver.backend == QpBackend::Dual;
  if (rooted) buildHessianRoot();
  hard_->updateHessian(H_, n_, rooted ? &Hroot_ : nullptr);
  updateAxisHessians();
  for (AxisProblem& ax : axes_) {
    const bool axis_root = rooted && separable_;  // the axis' lane of H⁻¹'s root is its own H's then
    if (axis_root)
      for (int l = 0; l < params_.Np; ++l)
        for (int k = 0; k < params_.Np; ++k) ax.root(k, l) = Hroot_(3 * k + ax.axis, 3 * l + ax.axis);
    ax.solver->updateHessian(ax.H, params_.Np, axis_root ? &ax.root : nullptr);
  }
  if (soft_) {
    // The slack weights change only with λmax(R): else only H's block is new, a small part of the whole (the soft
    // problem has a slack per position row, the reach sphere's half-spaces included).
    const int ms = static_cast<int>(soft_rows_.size());
    const double slack = kSoftSlackWeight * lambda_max_R_;
    const bool same_slacks = ms == 0 || Hs_(n_, n_) == slack;
    Hs_.topLeftCorner(n_, n_) = H_;
    Hs_.bottomRightCorner(ms, ms).diagonal().setConstant(slack);
    soft_g_.tail(ms).setConstant(params_.solver.soft_penalty * lambda_max_R_);
    if (same_slacks)
      soft_->updateHessian(Hs_, n_, rooted ? &Hroot_ : nullptr);
    else
      soft_->updateMatrices(&Hs_, nullptr);
  }
}

void Mpic::fillLinearTerms(double speed_limit) {
  const auto& imp = params_.impedance;
  const double Ts = model_.period();
  const Eigen::Vector3d& p0 = state_.p;
  const Eigen::Vector3d& v0 = state_.v;
  const Eigen::Vector3d& um = state_.a;
  // The speed rows of this cycle: a lower limit is met as fast as braking along −v_0 at the acceleration limit
  // allows (that plan scales v_0 by λ_k = 1 − k Ts a / ‖v_0‖, so rows n·v_k <= λ_k max_n n·v_0 stay feasible),
  // never above the configured one.
  const double v_max = params_.constraints.speed_limit;
  const double target =
      speed_offset_ * (speed_limit < v_max ? std::max(speed_limit, kStandstillSpeed) : v_max);  // NaN: v_max
  const double v0_norm = v0.norm();
  double m0 = 0.0;
  for (int r = step_begin_[2] - speed_facets_; r < step_begin_[2]; ++r) m0 = std::max(m0, rows_[r].w.dot(v0));
  for (int k = 0; k < params_.Np; ++k)
    for (int i = 0; i < 3; ++i) {
      const double kappa = kappa_[i], delta = delta_[i];
      const double ref = last_ad_(i, k) + kappa * last_pd_(i, k) + delta * last_vd_(i, k);
      r0_[3 * k + i] =
          w_[3 * k + i] * um[i] + kappa * (p0[i] + k * Ts * v0[i]) + delta * v0[i] - last_f_[i] / imp.M[i] - ref;
    }
  resid_ = r0_;  // g = Tᵀ R̄ r0
  weightResidual(resid_);
  residualTransposeTimes(resid_, g_);
  // The rows' offsets: their values on the free response (Δu = 0) p_k = p0 + k Ts v0 + c_k u₋₁, v_k = v0 + k Ts u₋₁.
  // The polytope rows' (most of the rows) only when a solve needs them: completeOffsets().
  for (int k = 1; k <= params_.Np; ++k)
    free_z_.col(k - 1) << p0 + k * Ts * v0 + cp_u_[k - 1] * um, v0 + k * Ts * um, um;
  rowValues(free_z_, offset_, RowSet::NotPolytope);
  // Every speed row of step k has the level of λ_k: set per step.
  const double per_step = v0_norm > 0.0 ? Ts * brake_accel_ / v0_norm : kInf;
  for (int k = 1; k <= params_.Np && speed_facets_ > 0; ++k) {
    const double lambda = v0_norm > 0.0 ? std::max(0.0, 1.0 - k * per_step) : 0.0;
    const double level = std::min(speed_offset_ * v_max, std::max(target, lambda * m0));
    const int end = step_begin_[3 * (k - 1) + 2];
    for (int r = end - speed_facets_; r < end; ++r) row_hi_[r] = level;
  }
  // A missing side stays infinite: ±inf − offset times a positive scale.
  offsets_complete_ = speed_facets_ == 0 && accel_facets_ == 0;
  if (offsets_complete_) {
    lbA_ = (row_lo_ - offset_).cwiseProduct(scale_);
    ubA_ = (row_hi_ - offset_).cwiseProduct(scale_);
    return;
  }
  for (int k = 0; k < params_.Np; ++k) rowBounds(step_begin_[3 * k], step_begin_[3 * k + 2] - speed_facets_);
}

void Mpic::rowBounds(int begin, int end) const {
  for (int r = begin; r < end; ++r) {
    lbA_[r] = (row_lo_[r] - offset_[r]) * scale_[r];
    ubA_[r] = (row_hi_[r] - offset_[r]) * scale_[r];
  }
}

void Mpic::completeOffsets() const {
  // The polytope rows' offsets and bounds of this cycle (fillLinearTerms left them), on the free response; the
  // other rows' offsets come out the same again.
  if (offsets_complete_) return;
  rowValues(free_z_, offset_, RowSet::All);
  for (int k = 0; k < params_.Np; ++k) {
    const int b = step_begin_[3 * k + 2];
    rowBounds(b - speed_facets_, b + accel_facets_);
  }
  offsets_complete_ = true;
}

void Mpic::predict(const Eigen::VectorXd& du) {
  Eigen::Vector3d u = state_.a, p = state_.p, v = state_.v;
  for (int k = 0; k < params_.Np; ++k) {
    u += du.segment<3>(3 * k);
    model_.integrate(p, v, u);
    pred_u_.col(k) = u;
    pred_p_.col(k) = p;
    pred_v_.col(k) = v;
    pred_z_.col(k) << p, v, u;
  }
  rowValues(pred_z_, values_, RowSet::SkipClear);
}

bool Mpic::planIsFeasible(const Eigen::VectorXd& du, double tolerance, bool until_infeasible) {
  predict(du);
  checkRows(tolerance, until_infeasible);
  return check_.feasible;
}

void Mpic::updateInverseNorms() {
  for (int k = 0; k < params_.Np; ++k) {
    const ConstraintParameters& c = steps_[k];
    for (std::size_t h = 0; h < c.halfspaces.size(); ++h)
      inv_norm_p_(static_cast<Eigen::Index>(h), k) = 1.0 / c.halfspaces[h].n.norm();
    for (std::size_t h = 0; h < c.velocity_halfspaces.size(); ++h)
      inv_norm_v_(static_cast<Eigen::Index>(h), k) = 1.0 / c.velocity_halfspaces[h].n.norm();
  }
}

void Mpic::applyPlan(const Eigen::VectorXd& du, MpicOutput& out, bool predicted) {
  if (!predicted) {
    predict(du);
    checkRows(0.0);
  }
  plan_u_ = pred_u_;
  out.planned_a = pred_u_;
  out.planned_p = pred_p_;
  out.planned_v = pred_v_;
  double plan_excess = 0.0;
  for (int k = 0; k < params_.Np; ++k)
    plan_excess =
        std::max(plan_excess, steps_[k].excessWithInverseNorms(pred_p_.col(k), pred_v_.col(k),
                                                               inv_norm_p_.col(k).data(), inv_norm_v_.col(k).data()));
  state_.a = plan_u_.col(0);
  model_.integrate(state_.p, state_.v, state_.a);
  out.command = state_;
  out.info.plan_excess = plan_excess;
  out.info.command_excess = steps_[0].excess(state_.p, state_.v);
  residualTimes(du, resid_);
  resid_ += r0_;
  out.info.residual_norm = resid_.norm();
  out.info.active_constraints = check_.active;
  plan_valid_steps_ = params_.Np;
}

Status Mpic::update(const MpicInput& in, MpicOutput& out) {
  const auto t0 = std::chrono::steady_clock::now();
  out.info = SolverInfo{};
  if (out.planned_p.cols() != params_.Np) out = MpicOutput(params_.Np);  // allocates: size outputs once
  if (!reset_) {
    out.command = state_;
    return out.status = Status::NotReset;
  }
  const int Np = params_.Np;
  bool valid = detail::acceptSample(in.f_ext, last_f_);
  if (in.p_d.cols() == Np && in.v_d.cols() == Np && in.a_d.cols() == Np) {
    valid = detail::acceptSample(in.p_d, last_pd_) && valid;
    valid = detail::acceptSample(in.v_d, last_vd_) && valid;
    valid = detail::acceptSample(in.a_d, last_ad_) && valid;
  } else {
    valid = false;
  }
  if (ramp_done_ < ramp_cycles_) stepImpedanceRamp();
  if (m_ > 0 && !braking_) valid = applyValues(in.limits) && valid;
  fillLinearTerms(in.speed_limit);

  Status status = Status::SolvedUnconstrained;
  resid_ = -r0_;
  residualSolve(resid_, du_);  // unconstrained optimum T Δu = −r0: every residual zero, i.e. IC (spec §4)
  ic_ = du_;
  bool use_plan = true;
  std::optional<std::chrono::steady_clock::time_point> tail_begun;  // when the last solve returned (under a budget)
  // The check of IC stops at its first step out of bounds: a solve follows, and checks its own plan in full.
  if (m_ > 0 && !(params_.solver.skip_when_inactive && planIsFeasible(du_, 0.0, true))) {
    if (!params_.solver.warm_start) du_.setZero();
    // What is left of the time budget for a solve, from the start of this update [s]. A reserve is kept for the work
    // after the last solve (checking and applying the plan, or the fallback), so that the whole update stays within
    // the budget: the larger of the work before the solve (the same row passes over the prediction) and the
    // measured tails of the last cycles (tail_cost_: their largest, with the solvers' margin; a preempted tail
    // counts as kTailCap times their median at most, so it cannot take the whole budget for kStepWindow cycles).
    // The margin (solver.time_budget_margin_us) is kept back on top, for an interruption of the machine after the
    // last check.
    const double budget_s = params_.solver.time_budget_us * 1e-6;
    const double reserve_s = std::max(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                                      kStepMargin * tail_cost_->rate) +
                             params_.solver.time_budget_margin_us * 1e-6;
    auto remaining = [&] {
      if (!std::isfinite(budget_s)) return kInf;  // no budget: no clock read
      return budget_s - reserve_s - std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    const auto solved = [&] {  // a solve returned: the tail begins
      if (std::isfinite(budget_s)) tail_begun = std::chrono::steady_clock::now();
    };
    auto failed = [](QpOutcome o) {
      return o == QpOutcome::OverBudget      ? Status::OverBudget
             : o == QpOutcome::MaxIterations ? Status::MaxIterations
                                             : Status::Infeasible;
    };
    // First the axes on their own where the problem separates (their answer is the full one when it meets the
    // rows that couple the axes; one axis infeasible, the full problem is too), else or then the coupled QP.
    QpOutcome outcome = QpOutcome::Failed;
    if (separable_ && !axes_.empty() && !skip_split_) {
      outcome =
          solveAxes(remaining, out.info.iterations, out.info.interior_point_axes, params_.solver.skip_when_inactive);
      solved();
      if (outcome == QpOutcome::Solved && du_.allFinite() && planIsFeasible(du_, kFeasibleTolerance) && check_.holds)
        out.info.split_axes = true;
      else if (outcome == QpOutcome::Solved)
        outcome = QpOutcome::Failed;  // a coupled row broken: the coupled QP decides
      if (!out.info.split_axes) out.info.interior_point_axes = 0;
    }
    if (!out.info.split_axes && outcome != QpOutcome::OverBudget && outcome != QpOutcome::Infeasible &&
        outcome != QpOutcome::MaxIterations) {
      const int hard_left = params_.solver.max_iterations - out.info.iterations;  // shared with the axes
      completeOffsets();
      const QpResult res = hard_left > 0 ? hard_->solve(g_, free_lb_, free_ub_, lbA_, ubA_, du_, remaining(), hard_left)
                                         : QpResult{QpOutcome::MaxIterations, 0};
      solved();
      out.info.iterations += res.iterations;
      outcome = res.outcome;
      if (outcome == QpOutcome::Solved && !(du_.allFinite() && planIsFeasible(du_, kFeasibleTolerance)))
        outcome = QpOutcome::Failed;
    }
    status = Status::Solved;
    if (outcome != QpOutcome::Solved) {
      // The soft problem is always feasible: try it whenever the hard one gave nothing and time is left.
      if (soft_ && outcome != QpOutcome::OverBudget && remaining() > 0.0) {
        completeOffsets();
        fillSoftBounds();
        soft_g_.head(n_) = g_;
        const QpResult sres = soft_->solve(soft_g_, soft_lb_, soft_ub_, soft_lbA_, soft_ubA_, soft_x_, remaining(),
                                           params_.solver.max_iterations);
        solved();
        out.info.iterations += sres.iterations;
        out.info.used_soft = true;
        if (sres.outcome == QpOutcome::Solved && soft_x_.allFinite()) {
          du_ = soft_x_.head(n_);
          status = Status::SolvedSoft;
        } else {
          use_plan = false;
          status = failed(sres.outcome);
        }
      } else {
        use_plan = false;
        status = outcome == QpOutcome::OverBudget || remaining() <= 0.0 ? Status::OverBudget : failed(outcome);
      }
    }
  } else {
    out.info.solver_skipped = true;
  }

  if (!use_plan) {
    // Fallback: the previous plan shifted by one step was feasible for this state (the command follows
    // the model exactly and the bounds do not depend on f_ext), completed by braking; without one, brake
    // within the acceleration limit.
    const int keep = plan_valid_steps_ - 1;
    Eigen::Vector3d prev = state_.a, p = state_.p, v = state_.v;
    for (int k = 0; k < Np; ++k) {
      const Eigen::Vector3d u =
          keep >= 1 && k + 1 < Np ? Eigen::Vector3d(plan_u_.col(k + 1)) : model_.brakingInput(v, brake_accel_);
      model_.integrate(p, v, u);
      du_.segment<3>(3 * k) = u - prev;
      prev = u;
    }
    applyPlan(du_, out);
    plan_valid_steps_ = std::max(keep, 0);
  } else {
    // A solved or unconstrained plan was just checked by planIsFeasible(du_): its prediction is current.
    applyPlan(du_, out, m_ > 0 && (status == Status::Solved || status == Status::SolvedUnconstrained));
  }

  // The split is tried next cycle unless the coupled QP decided this one with a row that couples the axes active:
  // that row would most likely bind again, and the axes' solves would be made for nothing.
  skip_split_ = !out.info.split_axes && !out.info.solver_skipped && check_.coupled_active;

  // Forward Euler fixes p_1 by the current state, outside the QP: a p_1 beyond a bound means the hard set
  // was infeasible after all, and the command carries the least excess the model allows.
  if ((status == Status::Solved || status == Status::SolvedUnconstrained) && out.info.plan_excess > kFeasibleTolerance)
    status = Status::SolvedSoft;
  if (!valid && isSolved(status)) status = Status::InvalidInput;
  out.status = status;
  const auto end = std::chrono::steady_clock::now();
  if (tail_begun) tail_cost_->recordCapped(std::chrono::duration<double>(end - *tail_begun).count(), kTailCap);
  out.info.solve_time_us = std::chrono::duration<double, std::micro>(end - t0).count();
  out.info.over_time = out.info.solve_time_us > params_.solver.time_budget_us;  // never without a budget (inf)
  return status;
}

}  // namespace mpic
