// The constraint rows (Sec. 3.3; spec §5): every bound of the horizon as a row of the condensed problem, step-major
// — the box and half-spaces on p_k (with a terminal braking twin), on v_k, the speed and acceleration polytopes —
// scaled to unit norm. Built once; each cycle their levels from the values the caller gives (applyValues: only the
// fields that changed, only the rows they set), and their products on a plan (the backends' rows, the check of a
// plan against every bound) from the prediction rather than from A.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"
#include "mpic/mpic.hpp"
#include "mpic_internal.hpp"

namespace mpic {

using namespace mpic_internal;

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

void Mpic::collectRows() {
  const int Np = params_.Np;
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
        if (std::isfinite(cs.position_lower[i]) || std::isfinite(cs.position_upper[i]) ||
            std::isfinite(cs.force_limit[i]))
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
}

void Mpic::indexRows() {
  const int Np = params_.Np;
  const auto& cs = params_.constraints;
  const bool speed = std::isfinite(cs.speed_limit), accel = std::isfinite(cs.acceleration_limit);
  const int facets = static_cast<int>(NormPolytope(cs.norm_facets).normals.size());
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
  speed_facets_ = speed ? facets : 0;
  accel_facets_ = accel ? facets : 0;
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
}

void Mpic::buildLevelRecords() {
  const int Np = params_.Np;
  const auto& cs = params_.constraints;
  steps_.assign(Np, cs);
  inv_norm_p_.setZero(static_cast<Eigen::Index>(cs.halfspaces.size()), Np);
  inv_norm_v_.setZero(static_cast<Eigen::Index>(cs.velocity_halfspaces.size()), Np);
  updateInverseNorms();
  {  // applyValues' record of the last values: room for every field at Np columns
    const Eigen::Index nh = static_cast<Eigen::Index>(cs.halfspaces.size()),
                       nv = static_cast<Eigen::Index>(cs.velocity_halfspaces.size());
    const std::array<Eigen::Index, 8> capacity{3 * Np, 3 * Np, 3 * Np, 3 * Np, 3 * nh, nh * Np, 3 * nv, nv * Np};
    for (std::size_t i = 0; i < applied_.size(); ++i) applied_[i] = AppliedField{Eigen::VectorXd::Zero(capacity[i])};
    margins_.assign(cs, Np);
    const std::array<Eigen::Index, 4> margin_capacity{3 * Np, nh * Np, 3 * Np, nv * Np};
    for (std::size_t i = 0; i < applied_margins_.size(); ++i)
      applied_margins_[i] = AppliedField{Eigen::VectorXd::Zero(margin_capacity[i])};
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
}

bool Mpic::applyValues(const ConstraintValues& in, const RowMargins* margins) {
  const unsigned margin_groups = margins ? applyMargins(*margins) : 0u;
  const auto allValid = [&] {
    return std::all_of(group_valid_.begin(), group_valid_.end(), [](bool v) { return v; }) &&
           std::all_of(margins_valid_.begin(), margins_valid_.end(), [](bool v) { return v; });
  };
  // No value given this cycle nor the last: every step keeps the configured levels, and the rows theirs.
  const bool none = in.position_lower.size() == 0 && in.position_upper.size() == 0 && in.velocity_lower.size() == 0 &&
                    in.velocity_upper.size() == 0 && in.halfspace_normals.size() == 0 &&
                    in.halfspace_offsets.size() == 0 && in.velocity_halfspace_normals.size() == 0 &&
                    in.velocity_halfspace_offsets.size() == 0;
  if (none && configured_levels_ && margin_groups == 0) return allValid();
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
  if (changed == 0 && margin_groups == 0) return allValid();
  if (changed != 0) configured_levels_ = none;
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
  bool matrix_changed = false;
  static constexpr std::array<unsigned, 4> kRowGroups{
      ConstraintValues::kPositionLower | ConstraintValues::kPositionUpper,
      ConstraintValues::kVelocityLower | ConstraintValues::kVelocityUpper, ConstraintValues::kHalfSpaces,
      ConstraintValues::kVelocityHalfSpaces};
  for (std::size_t g = 0; g < level_rows_.size(); ++g)
    if ((changed & kRowGroups[g]) || (margin_groups & (1u << g)))
      for (const int r : level_rows_[g]) matrix_changed = rewriteRow(r) || matrix_changed;
  if (matrix_changed) refreshRowMatrices();
  return allValid();
}

namespace {
/// A terminal row's level for a bound that moves inward at the end of the preview (see applyValues): shifted by
/// cv ḃ, ḃ the rate from `previous` to `level` over one period.
double followingLevel(double level, double previous, double cv, bool upper, int Np, double Ts) {
  if (cv == 0.0 || Np < 2 || !std::isfinite(level) || !std::isfinite(previous)) return level;
  const double rate = (level - previous) / Ts;
  return upper ? level + cv * std::min(rate, 0.0) : level + cv * std::max(rate, 0.0);
}

/// An axis' margin within its levels: never past their midpoint (an infinite side leaves it whole).
double withinLevels(double margin, double lo, double hi) {
  return margin > 0.0 ? std::min(margin, std::max(0.0, 0.5 * (hi - lo))) : margin;
}

/// An upper velocity level moved inward by `margin`, by at most half its distance from standstill (a negative level
/// not at all); a lower one is the same mirrored: -velocityUpper(-lo, margin).
double velocityUpper(double level, double margin) {
  return margin > 0.0 ? std::max(level - margin, level < 0.0 ? level : 0.5 * level) : level;
}
}  // namespace

bool Mpic::rewriteRow(int r) {
  const int Np = params_.Np;
  const double Ts = model_.period();
  Row& row = rows_[r];
  const ConstraintParameters& s = steps_[row.step - 1];
  const ConstraintParameters& before = steps_[std::max(row.step - 2, 0)];
  // The margins (MpicInput::margins) move each level inward, at this step and the one before: a margin that grows
  // over the horizon is followed by the terminal row as a bound moving inward.
  const double m = rowMargin(row, row.step), mb = rowMargin(row, std::max(row.step - 1, 1));
  const int i = row.index;
  const HalfSpace* h = nullptr;
  switch (row.origin) {
    case Origin::AxisPosition: {  // within the contact-force levels too (Mpic::forceLevel, step by step)
      const int kb = std::max(row.step - 1, 1);
      const double lo = std::max(s.position_lower[i], forceLevel(i, row.step, false));
      const double hi = std::min(s.position_upper[i], forceLevel(i, row.step, true));
      const double blo = std::max(before.position_lower[i], forceLevel(i, kb, false));
      const double bhi = std::min(before.position_upper[i], forceLevel(i, kb, true));
      const double mi = withinLevels(m, lo, hi), mbi = withinLevels(mb, blo, bhi);
      row_lo_[r] = followingLevel(lo + mi, blo + mbi, row.cv, false, Np, Ts);
      row_hi_[r] = followingLevel(hi - mi, bhi - mbi, row.cv, true, Np, Ts);
      break;
    }
    case Origin::AxisVelocity: {  // a velocity margin takes at most half a level's distance from standstill
      const double lo = s.velocity_lower[i], hi = s.velocity_upper[i], mi = withinLevels(m, lo, hi);
      row_lo_[r] = -velocityUpper(-lo, mi);
      row_hi_[r] = velocityUpper(hi, mi);
      break;
    }
    case Origin::HalfSpace: h = &s.halfspaces[i]; break;
    case Origin::VelocityHalfSpace: h = &s.velocity_halfspaces[i]; break;
    default: break;
  }
  if (!h) return false;
  // A half-space's offset d is in m · |n|: its margin along the unit normal times |n|.
  const auto inward = [](const HalfSpace& hs, double margin) {
    return margin > 0.0 ? hs.d - margin * hs.n.norm() : hs.d;
  };
  row_hi_[r] = row.origin == Origin::HalfSpace
                   ? followingLevel(inward(*h, m), inward(before.halfspaces[i], mb), row.cv, true, Np, Ts)
                   : velocityUpper(h->d, m > 0.0 ? m * h->n.norm() : m);  // as an axis' velocity level
  if (h->n == row.w) return false;
  row.w = h->n;
  setMatrixRow(r);
  if (row.lane >= 0) row.lane_now = row.w == row.lane_dir ? row.lane : -1;
  return true;
}

void Mpic::refreshRowMatrices() {
  hard_->updateMatrices(nullptr, &A_);
  if (!soft_) return;
  As_.topLeftCorner(m_, n_) = A_;
  for (std::size_t j = 0; j < soft_rows_.size(); ++j)
    As_.block(m_ + static_cast<int>(j), 0, 1, n_) = A_.row(soft_rows_[j]);
  soft_->updateMatrices(nullptr, &As_);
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

}  // namespace mpic
