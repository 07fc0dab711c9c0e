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
    if (std::isfinite(position_lower[i]) || std::isfinite(position_upper[i])) ++rows;
    if (std::isfinite(velocity_lower[i]) || std::isfinite(velocity_upper[i])) ++rows;
  }
  if (std::isfinite(speed_limit)) rows += norm_facets;
  if (std::isfinite(acceleration_limit)) rows += norm_facets;
  return rows;
}

double ConstraintParameters::positionExcess(const Eigen::Vector3d& p) const {
  double e = 0.0;
  for (int i = 0; i < 3; ++i) e = std::max({e, p[i] - position_upper[i], position_lower[i] - p[i]});
  for (const auto& h : halfspaces) e = std::max(e, (h.n.dot(p) - h.d) / h.n.norm());
  return e;
}

double ConstraintParameters::velocityExcess(const Eigen::Vector3d& v) const {
  double e = 0.0;
  for (int i = 0; i < 3; ++i) e = std::max({e, v[i] - velocity_upper[i], velocity_lower[i] - v[i]});
  for (const auto& h : velocity_halfspaces) e = std::max(e, (h.n.dot(v) - h.d) / h.n.norm());
  if (std::isfinite(speed_limit)) e = std::max(e, v.norm() - speed_limit);
  return e;
}

double ConstraintParameters::excess(const Eigen::Vector3d& p, const Eigen::Vector3d& v) const {
  return std::max(positionExcess(p), velocityExcess(v));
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
