#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <mpic/controller.hpp>
#include <mpic/parameters.hpp>
#include <mpic/status.hpp>

#include "bind_fields.hpp"
#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeEnums(nb::module_& m) {
  bindEnum<Discretization>(m, "Discretization", "How the impedance state advances over one period.");
  bindEnum<QpBackend>(m, "QpBackend", "QP solver used by the MPIC.");
  bindEnum<Status>(m, "Status", "Outcome of one real-time update.");
  bindEnum<CartesianLaw>(m, "CartesianLaw", "How the Cartesian command is produced.");
  bindEnum<JointTrackerType>(m, "JointTrackerType", "Joint-level tracker.");
  bindEnum<WrenchSource>(m, "WrenchSource", "Where the external wrench comes from.");
  bindEnum<ControllerStatus>(m, "ControllerStatus", "Outcome of one Controller.update.");
  bindEnum<FaultReason>(m, "FaultReason", "Why the controller latched a fault.");
  bindEnum<BodyRegion>(m, "BodyRegion", "Body regions of ISO/TS 15066:2016, Annex A.");
}

void exposeParameters(nb::module_& m) {
  m.def("is_solved", &isSolved, "status"_a, "True when the command is an optimum of the MPIC problem.");
  m.attr("DEFAULT_PERIOD") = kDefaultPeriod;
  m.attr("DEFAULT_HORIZON") = kDefaultHorizon;

  bindParameters<ImpedanceParameters>(m, "ImpedanceParameters");
  bindParameters<HalfSpace>(m, "HalfSpace")
      .def(
          "__init__",
          [](HalfSpace* h, nb::handle n, double d) {
            new (h) HalfSpace{fromPython<Eigen::Vector3d>(n, "n"), d};
          },
          "n"_a, "d"_a);
  bindParameters<ConstraintParameters>(m, "ConstraintParameters")
      .def("rows_per_step", &ConstraintParameters::rowsPerStep)
      .def("excess", &ConstraintParameters::excess, "p"_a, "v"_a,
           "largest excess over every position and velocity bound, speed included (0 inside) [m or m/s]")
      .def("position_excess", &ConstraintParameters::positionExcess, "p"_a, "largest position excess [m]")
      .def("velocity_excess", &ConstraintParameters::velocityExcess, "v"_a,
           "largest velocity excess, speed limit included [m/s]");

  nb::class_<NormPolytope>(m, "NormPolytope", "Unit normals of a polytope inscribed in the unit ball.")
      .def(nb::init<int>(), "facets"_a)
      .def_ro("normals", &NormPolytope::normals)
      .def_ro("offset", &NormPolytope::offset, "n_i·x <= offset keeps ‖x‖ <= 1");

  bindParameters<SolverParameters>(m, "SolverParameters");
  bindParameters<MpicParameters>(m, "MpicParameters");
}

}  // namespace mpic::python
