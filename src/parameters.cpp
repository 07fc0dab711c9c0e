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
    if (std::isnan(lo[i]) || lo[i] == kInf) fail(idx(lo_name, i), lo[i], "must be a number below +inf");
    if (std::isnan(hi[i]) || hi[i] == -kInf) fail(idx(hi_name, i), hi[i], "must be a number above -inf");
    if (lo[i] > hi[i])
      fail(idx(lo_name, i), lo[i],
           "must be <= " + idx(hi_name, i) + " = " + detail::formatNumber(hi[i]) + " (lower bound above upper)");
  }
}

}  // namespace

void ImpedanceParameters::validate(const std::string& prefix) const {
  detail::requirePositive(prefix + ".M", M, "[kg]");
  detail::requirePositive(prefix + ".D", D, "[N s/m]");
  detail::requirePositive(prefix + ".K", K, "[N/m]");
  if (!(std::isfinite(Ts) && Ts > 0.0)) fail(prefix + ".Ts", Ts, "must be finite and > 0 [s]");
  if (Ts > 1.0) fail(prefix + ".Ts", Ts, "must be <= 1 s (a control period)");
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

double ConstraintParameters::excess(const Eigen::Vector3d& p, const Eigen::Vector3d& v) const {
  double e = positionExcess(p);
  for (int i = 0; i < 3; ++i) e = std::max({e, v[i] - velocity_upper[i], velocity_lower[i] - v[i]});
  for (const auto& h : velocity_halfspaces) e = std::max(e, (h.n.dot(v) - h.d) / h.n.norm());
  if (std::isfinite(speed_limit)) e = std::max(e, v.norm() - speed_limit);
  return e;
}

void ConstraintParameters::validate(const std::string& prefix) const {
  orderedBounds(prefix + ".position_lower", position_lower, prefix + ".position_upper", position_upper);
  orderedBounds(prefix + ".velocity_lower", velocity_lower, prefix + ".velocity_upper", velocity_upper);
  auto checkSpaces = [&](const std::vector<HalfSpace>& spaces, const std::string& name, const char* unit) {
    for (std::size_t j = 0; j < spaces.size(); ++j) {
      const std::string f = prefix + "." + name + "[" + std::to_string(j) + "]";
      const HalfSpace& h = spaces[j];
      for (int i = 0; i < 3; ++i)
        if (!std::isfinite(h.n[i])) fail(idx(f + ".n", i), h.n[i], "must be finite");
      if (!(h.n.norm() > 1e-12)) fail(f + ".n", h.n.norm(), "norm must be > 0 (a direction)");
      if (!std::isfinite(h.d)) fail(f + ".d", h.d, std::string("must be finite ") + unit);
    }
  };
  checkSpaces(halfspaces, "halfspaces", "[m]");
  checkSpaces(velocity_halfspaces, "velocity_halfspaces", "[m/s]");
  if (!(speed_limit > 0.0)) fail(prefix + ".speed_limit", speed_limit, "must be > 0 [m/s] (inf = no limit)");
  if (!(acceleration_limit > 0.0))
    fail(prefix + ".acceleration_limit", acceleration_limit, "must be > 0 [m/s²] (inf = no limit)");
  if (norm_facets != 6 && norm_facets != 14 && norm_facets != 26)
    fail(prefix + ".norm_facets", norm_facets, "must be 6, 14 or 26");
}

void SolverParameters::validate(const std::string& prefix) const {
  if (max_iterations < 1) fail(prefix + ".max_iterations", max_iterations, "must be >= 1");
  if (!(std::isfinite(tolerance) && tolerance > 0.0 && tolerance < 1.0))
    fail(prefix + ".tolerance", tolerance, "must be in (0, 1)");
  if (!(std::isfinite(soft_penalty) && soft_penalty > 0.0))
    fail(prefix + ".soft_penalty", soft_penalty, "must be finite and > 0");
}

void MpicParameters::validate() const {
  impedance.validate("impedance");
  if (Np < 1) fail("Np", Np, "must be >= 1 (prediction steps)");
  if (!(residual_decay > 0.0 && residual_decay <= 1.0))
    fail("residual_decay", residual_decay, "must be in (0, 1] (1: every step weighs the same)");
  if (Np > 200) fail("Np", Np, "must be <= 200 (the dense QP grows as (3 Np)^2)");
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (!std::isfinite(R(i, j)))
        fail("R[" + std::to_string(i) + "][" + std::to_string(j) + "]", R(i, j), "must be finite");
  if ((R - R.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + R.cwiseAbs().maxCoeff()))
    fail("R", (R - R.transpose()).cwiseAbs().maxCoeff(), "must be symmetric (asymmetry shown)");
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(R).eigenvalues().minCoeff();
  if (!(lmin > 0.0)) fail("R", lmin, "must be positive definite (smallest eigenvalue shown) [s^4/m^2]");
  constraints.validate("constraints");
  solver.validate("solver");
}

const char* toString(Discretization d) {
  switch (d) {
    case Discretization::ZeroOrderHold: return "zoh";
    case Discretization::ForwardEuler: return "forward_euler";
    case Discretization::SemiImplicitEuler: return "semi_implicit_euler";
  }
  return "?";
}

const char* toString(QpBackend b) {
  switch (b) {
    case QpBackend::qpOASES: return "qpoases";
    case QpBackend::Eiquadprog: return "eiquadprog";
    case QpBackend::ProxQP: return "proxqp";
  }
  return "?";
}

Discretization discretizationFromString(const std::string& s) {
  for (auto d : {Discretization::ZeroOrderHold, Discretization::ForwardEuler, Discretization::SemiImplicitEuler})
    if (s == toString(d)) return d;
  fail("impedance.discretization", "'" + s + "'", "must be one of zoh, forward_euler, semi_implicit_euler");
}

QpBackend qpBackendFromString(const std::string& s) {
  for (auto b : {QpBackend::qpOASES, QpBackend::Eiquadprog, QpBackend::ProxQP})
    if (s == toString(b)) return b;
  fail("solver.backend", "'" + s + "'", "must be one of qpoases, eiquadprog, proxqp");
}

}  // namespace mpic
