#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <mpic/parameters.hpp>
#include <mpic/status.hpp>

#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeParameters(nb::module_& m) {
  nb::enum_<Discretization>(m, "Discretization", "How the impedance state advances over one period Ts.")
      .value("zoh", Discretization::ZeroOrderHold)
      .value("forward_euler", Discretization::ForwardEuler)
      .value("semi_implicit_euler", Discretization::SemiImplicitEuler);
  nb::enum_<QpBackend>(m, "QpBackend", "QP solver used by the MPIC.")
      .value("qpoases", QpBackend::qpOASES)
      .value("eiquadprog", QpBackend::Eiquadprog)
      .value("proxqp", QpBackend::ProxQP);
  nb::enum_<Status>(m, "Status", "Outcome of one real-time update.")
      .value("solved", Status::Solved)
      .value("solved_unconstrained", Status::SolvedUnconstrained)
      .value("solved_soft", Status::SolvedSoft)
      .value("infeasible", Status::Infeasible)
      .value("max_iterations", Status::MaxIterations)
      .value("invalid_input", Status::InvalidInput)
      .value("not_reset", Status::NotReset);
  m.def("is_solved", &isSolved, "status"_a, "True when the command is an optimum of the MPIC problem.");

  nb::class_<ImpedanceParameters>(m, "ImpedanceParameters",
                                  "M (a_c - a_d) + D (v_c - v_d) + K (p_c - p_d) = f_ext, diagonal (Eq. 5).")
      .def(nb::init<>())
      .def_rw("M", &ImpedanceParameters::M, "desired inertia per axis (3,) [kg]")
      .def_rw("D", &ImpedanceParameters::D, "desired damping per axis (3,) [N s/m]")
      .def_rw("K", &ImpedanceParameters::K, "desired stiffness per axis (3,) [N/m]")
      .def_rw("Ts", &ImpedanceParameters::Ts, "sampling period [s]")
      .def_rw("discretization", &ImpedanceParameters::discretization, "prediction + integration model")
      .def("validate", &ImpedanceParameters::validate, "prefix"_a = "impedance");

  nb::class_<HalfSpace>(m, "HalfSpace", "n · p_c <= d on the commanded position, steps 1…Np.")
      .def(nb::init<>())
      .def(
          "__init__",
          [](HalfSpace* h, const Eigen::Vector3d& n, double d) {
            new (h) HalfSpace{n, d};
          },
          "n"_a, "d"_a)
      .def_rw("n", &HalfSpace::n, "outward normal (3,) [-]")
      .def_rw("d", &HalfSpace::d, "offset [m · |n|]")
      .def("__repr__", [](const HalfSpace& h) {
        return "HalfSpace(n=[" + std::to_string(h.n[0]) + ", " + std::to_string(h.n[1]) + ", " +
               std::to_string(h.n[2]) + "], d=" + std::to_string(h.d) + ")";
      });

  nb::class_<ConstraintParameters>(m, "ConstraintParameters",
                                   "Bounds on the predicted commanded state, steps 1…Np; ±inf leaves an axis free.")
      .def(nb::init<>())
      .def_rw("position_lower", &ConstraintParameters::position_lower, "(3,) [m]")
      .def_rw("position_upper", &ConstraintParameters::position_upper, "(3,) [m]")
      .def_rw("velocity_lower", &ConstraintParameters::velocity_lower, "(3,) [m/s]")
      .def_rw("velocity_upper", &ConstraintParameters::velocity_upper, "(3,) [m/s]")
      .def_rw("halfspaces", &ConstraintParameters::halfspaces, "list of HalfSpace: n·p_c <= d")
      .def_rw("velocity_halfspaces", &ConstraintParameters::velocity_halfspaces, "list of HalfSpace: n·v_c <= d")
      .def_rw("speed_limit", &ConstraintParameters::speed_limit, "‖v_c‖ <= this; inf = off [m/s]")
      .def_rw("acceleration_limit", &ConstraintParameters::acceleration_limit, "‖a_c‖ <= this; inf = off [m/s²]")
      .def_rw("norm_facets", &ConstraintParameters::norm_facets, "facets of the norm-limit polytopes: 6, 14 or 26")
      .def("rows_per_step", &ConstraintParameters::rowsPerStep)
      .def("excess", &ConstraintParameters::excess, "p"_a, "v"_a,
           "largest excess over every position and velocity bound, speed included (0 inside) [m or m/s]")
      .def("position_excess", &ConstraintParameters::positionExcess, "p"_a, "largest position excess [m]")
      .def("validate", &ConstraintParameters::validate, "prefix"_a = "constraints");

  nb::class_<NormPolytope>(m, "NormPolytope", "Unit normals of a polytope inscribed in the unit ball.")
      .def(nb::init<int>(), "facets"_a)
      .def_ro("normals", &NormPolytope::normals)
      .def_ro("offset", &NormPolytope::offset, "n_i·x <= offset keeps ‖x‖ <= 1");

  nb::class_<SolverParameters>(m, "SolverParameters", "QP backend and its settings.")
      .def(nb::init<>())
      .def_rw("backend", &SolverParameters::backend)
      .def_rw("max_iterations", &SolverParameters::max_iterations, "per solve [-]")
      .def_rw("tolerance", &SolverParameters::tolerance, "ProxQP absolute tolerance [-]")
      .def_rw("warm_start", &SolverParameters::warm_start)
      .def_rw("skip_when_inactive", &SolverParameters::skip_when_inactive,
              "skip the solver when the IC optimum violates nothing")
      .def_rw("soft_constraints", &SolverParameters::soft_constraints,
              "on an infeasible hard set, solve with exact-penalty slack on position rows")
      .def_rw("soft_penalty", &SolverParameters::soft_penalty, "L1 slack weight relative to λmax(R) [-]")
      .def("validate", &SolverParameters::validate, "prefix"_a = "solver");

  nb::class_<MpicParameters>(m, "MpicParameters",
                             "Everything an Mpic is configured from; defaults are the paper's experiment values.")
      .def(nb::init<>())
      .def_rw("impedance", &MpicParameters::impedance)
      .def_rw("Np", &MpicParameters::Np, "prediction horizon [steps]")
      .def_rw("residual_decay", &MpicParameters::residual_decay, "weight of step k's residual: decay^k R, (0, 1]")
      .def_rw("R", &MpicParameters::R, "weight of the impedance residual (3, 3) [s^4/m^2]")
      .def_rw("constraints", &MpicParameters::constraints)
      .def_rw("solver", &MpicParameters::solver)
      .def("validate", &MpicParameters::validate);
}

}  // namespace mpic::python
