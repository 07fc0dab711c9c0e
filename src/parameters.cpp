#include "mpic/parameters.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "mpic/errors.hpp"

namespace mpic {

using detail::fail;

namespace {

std::string idx(const std::string& field, int i) {
  return field + "[" + std::to_string(i) + "]";
}

void orderedBounds(const std::string& lo_name, const Eigen::Vector3d& lo, const std::string& hi_name,
                   const Eigen::Vector3d& hi) {
  for (int i = 0; i < 3; ++i) {
    if (lo[i] == kInf) fail(idx(lo_name, i), lo[i], "must be a number below +inf");
    if (hi[i] == -kInf) fail(idx(hi_name, i), hi[i], "must be a number above -inf");
    if (lo[i] > hi[i])
      fail(idx(lo_name, i), lo[i],
           "must be <= " + idx(hi_name, i) + " = " + detail::formatNumber(hi[i]) + " (lower bound above upper)");
  }
}

}  // namespace

void HalfSpace::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
  if (!(n.norm() > 1e-12)) fail(detail::join(prefix, "n"), n.norm(), "norm must be > 0 (a direction)");
}

NormPolytope::NormPolytope(int facets) {
  for (int i = 0; i < 3; ++i)
    for (double s : {1.0, -1.0}) normals.push_back(s * Eigen::Vector3d::Unit(i));
  if (facets >= 14)
    for (double x : {1.0, -1.0})
      for (double y : {1.0, -1.0})
        for (double z : {1.0, -1.0}) normals.push_back(Eigen::Vector3d(x, y, z).normalized());
  if (facets >= 26)
    for (int i = 0; i < 3; ++i)
      for (double a : {1.0, -1.0})
        for (double b : {1.0, -1.0}) {
          Eigen::Vector3d n = Eigen::Vector3d::Zero();
          n[i] = a;
          n[(i + 1) % 3] = b;
          normals.push_back(n.normalized());
        }
  // Vertices of {n_i·x <= 1}: every non-degenerate triple of facets whose intersection is inside all others.
  double rho = 1.0;
  const int m = static_cast<int>(normals.size());
  for (int a = 0; a < m; ++a)
    for (int b = a + 1; b < m; ++b)
      for (int c = b + 1; c < m; ++c) {
        Eigen::Matrix3d N;
        N << normals[a].transpose(), normals[b].transpose(), normals[c].transpose();
        if (std::abs(N.determinant()) < 1e-9) continue;
        const Eigen::Vector3d x = N.inverse() * Eigen::Vector3d::Ones();
        bool inside = true;
        for (const auto& n : normals) inside = inside && n.dot(x) <= 1.0 + 1e-9;
        if (inside) rho = std::max(rho, x.norm());
      }
  offset = 1.0 / rho;
}

int ConstraintParameters::rowsPerStep() const {
  int rows = static_cast<int>(halfspaces.size() + velocity_halfspaces.size());
  for (int i = 0; i < 3; ++i) {
    if (std::isfinite(position_lower[i]) || std::isfinite(position_upper[i]) || std::isfinite(force_limit[i])) ++rows;
    if (std::isfinite(velocity_lower[i]) || std::isfinite(velocity_upper[i])) ++rows;
  }
  if (std::isfinite(speed_limit)) rows += norm_facets;
  if (std::isfinite(acceleration_limit)) rows += norm_facets;
  return rows;
}

namespace {
// The largest excess over the position (velocity) bounds and half-spaces, with the half-spaces' 1/|n| from
// `inverse_norms` where the caller keeps them (one per half-space), else |n| computed; 0 when inside.
double positionExcessOf(const ConstraintParameters& c, const Eigen::Vector3d& p, const double* inverse_norms) {
  double e = 0.0;
  for (int i = 0; i < 3; ++i) e = std::max({e, p[i] - c.position_upper[i], c.position_lower[i] - p[i]});
  for (std::size_t h = 0; h < c.halfspaces.size(); ++h) {
    const HalfSpace& hs = c.halfspaces[h];
    e = std::max(e, inverse_norms ? (hs.n.dot(p) - hs.d) * inverse_norms[h] : (hs.n.dot(p) - hs.d) / hs.n.norm());
  }
  return e;
}

double velocityExcessOf(const ConstraintParameters& c, const Eigen::Vector3d& v, const double* inverse_norms) {
  double e = 0.0;
  for (int i = 0; i < 3; ++i) e = std::max({e, v[i] - c.velocity_upper[i], c.velocity_lower[i] - v[i]});
  for (std::size_t h = 0; h < c.velocity_halfspaces.size(); ++h) {
    const HalfSpace& hs = c.velocity_halfspaces[h];
    e = std::max(e, inverse_norms ? (hs.n.dot(v) - hs.d) * inverse_norms[h] : (hs.n.dot(v) - hs.d) / hs.n.norm());
  }
  if (std::isfinite(c.speed_limit)) e = std::max(e, v.norm() - c.speed_limit);
  return e;
}
}  // namespace

double ConstraintParameters::positionExcess(const Eigen::Vector3d& p) const {
  return positionExcessOf(*this, p, nullptr);
}

double ConstraintParameters::velocityExcess(const Eigen::Vector3d& v) const {
  return velocityExcessOf(*this, v, nullptr);
}

double ConstraintParameters::excess(const Eigen::Vector3d& p, const Eigen::Vector3d& v) const {
  return std::max(positionExcess(p), velocityExcess(v));
}

double ConstraintParameters::excessWithInverseNorms(const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                                    const double* position_inverse_norms,
                                                    const double* velocity_inverse_norms) const {
  return std::max(positionExcessOf(*this, p, position_inverse_norms),
                  velocityExcessOf(*this, v, velocity_inverse_norms));
}

void ConstraintParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
  using detail::join;
  orderedBounds(join(prefix, "position_lower"), position_lower, join(prefix, "position_upper"), position_upper);
  orderedBounds(join(prefix, "velocity_lower"), velocity_lower, join(prefix, "velocity_upper"), velocity_upper);
  if (norm_facets != 6 && norm_facets != 14 && norm_facets != 26)
    fail(join(prefix, "norm_facets"), norm_facets, "must be 6, 14 or 26");
}

void SolverParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
  if (std::isfinite(time_budget_us) && backend != QpBackend::qpOASES && backend != QpBackend::Dual)
    fail(detail::join(prefix, "time_budget_us"), time_budget_us,
         std::string("must be inf with backend ") + toString(backend) +
             ": only qpoases and dual can be interrupted (the others are bounded by max_iterations)");
  if (std::isfinite(time_budget_us) && !(time_budget_margin_us < time_budget_us))
    fail(detail::join(prefix, "time_budget_margin_us"), time_budget_margin_us,
         "must be < time_budget_us (" + detail::formatNumber(time_budget_us) + " µs): the solve gets the difference");
}

void MpicParameters::validate(const std::string& prefix) const {
  validateFields(*this, prefix);
  const std::string r = detail::join(prefix, "R");
  if ((R - R.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + R.cwiseAbs().maxCoeff()))
    fail(r, (R - R.transpose()).cwiseAbs().maxCoeff(), "must be symmetric (asymmetry shown)");
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(R).eigenvalues().minCoeff();
  if (!(lmin > 0.0)) fail(r, lmin, "must be positive definite (smallest eigenvalue shown) [s⁴/m²]");
}

}  // namespace mpic
