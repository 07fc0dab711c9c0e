// The margins of the rows (MpicInput::margins, constraint tightening): taken each cycle where they changed, each
// row's level moved inward by its own (rewriteRow), and every one dropped when they leave the hard problem
// infeasible (solveConstrained).
#include <algorithm>

#include "mpic/mpic.hpp"
#include "mpic_internal.hpp"

namespace mpic {

void RowMargins::assign(const ConstraintParameters& c, int columns) {
  position.setZero(3, columns);
  halfspaces.setZero(static_cast<Eigen::Index>(c.halfspaces.size()), columns);
  velocity.setZero(3, columns);
  velocity_halfspaces.setZero(static_cast<Eigen::Index>(c.velocity_halfspaces.size()), columns);
}

void RowMargins::clear() {
  position.resize(3, 0);
  halfspaces.resize(0, 0);
  velocity.resize(3, 0);
  velocity_halfspaces.resize(0, 0);
}

unsigned Mpic::applyMargins(const RowMargins& in) {
  // Only a field that differs from the last call's is taken again; the groups of level_rows_ its rows are in.
  static constexpr std::array<unsigned, 4> kRowGroup{1u, 4u, 2u, 8u};  // position, half-spaces, velocity, velocity hs
  unsigned changed = margins_on_ ? 0u : 15u;  // dropped last cycle: every row takes its margin again
  margins_on_ = true;
  const int Np = params_.Np;
  const auto take = [&](int i, const auto& m, auto& to) {
    AppliedField& record = applied_margins_[static_cast<std::size_t>(i)];
    if (record.equals(m)) return;
    record.keep(m);
    changed |= kRowGroup[static_cast<std::size_t>(i)];
    const bool shaped = m.rows() == to.rows() && (m.cols() == 1 || m.cols() == Np);
    const bool usable = m.cols() == 0 || (shaped && m.allFinite() && (m.array() >= 0.0).all());
    margins_valid_[static_cast<std::size_t>(i)] = usable;
    if (!usable || m.cols() == 0)
      to.setZero();
    else
      for (int k = 0; k < Np; ++k) to.col(k) = m.col(std::min<Eigen::Index>(k, m.cols() - 1));
  };
  take(0, in.position, margins_.position);
  take(1, in.halfspaces, margins_.halfspaces);
  take(2, in.velocity, margins_.velocity);
  take(3, in.velocity_halfspaces, margins_.velocity_halfspaces);
  return changed;
}

bool Mpic::dropMargins() {
  if (!margins_on_ || (margins_.position.isZero(0.0) && margins_.halfspaces.isZero(0.0) &&
                       margins_.velocity.isZero(0.0) && margins_.velocity_halfspaces.isZero(0.0)))
    return false;
  margins_on_ = false;
  for (const auto& rows : level_rows_)
    for (const int r : rows) rewriteRow(r);  // the levels only: no direction changes
  for (int k = 0; k < params_.Np; ++k) rowBounds(step_begin_[3 * k], step_begin_[3 * k + 2] - speed_facets_);
  return true;
}

double Mpic::rowMargin(const Row& row, int step) const {
  if (!margins_on_) return 0.0;
  const int i = row.index, k = step - 1;
  switch (row.origin) {
    case Origin::AxisPosition: return margins_.position(i, k);
    case Origin::HalfSpace: return margins_.halfspaces(i, k);
    case Origin::AxisVelocity: return margins_.velocity(i, k);
    case Origin::VelocityHalfSpace: return margins_.velocity_halfspaces(i, k);
    default: return 0.0;
  }
}

}  // namespace mpic
