#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <mpic/momentum_observer.hpp>

#include "bind_fields.hpp"
#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeMomentumObserver(nb::module_& m) {
  bindParameters<MomentumObserverParameters>(m, "MomentumObserverParameters");
  nb::class_<MomentumObserver>(m, "MomentumObserver",
                               "Generalized-momentum observer: the external joint torque and TCP wrench from the "
                               "joints (De Luca and Mattone 2005; Haddadin et al., T-RO 2017).")
      .def(nb::init<RobotModel&, const MomentumObserverParameters&, double>(), "model"_a, "params"_a, "period"_a,
           nb::keep_alive<1, 2>())
      .def("reset", &MomentumObserver::reset, "q"_a, "qd"_a, "from the state (q, q̇): r = 0, the bias window again")
      .def("update", &MomentumObserver::update, "q"_a, "qd"_a, "tau"_a,
           "one period: `tau` acted on the links over the last period [N m], (q, q̇) now")
      .def_prop_ro(
          "external_torque", [](const MomentumObserver& o) { return VectorJ(o.externalTorque()); },
          "the external joint torque, bias removed [N m]")
      .def(
          "wrench",
          [](const MomentumObserver& o, const Matrix6J& J) {
            bool singular = false;
            const Vector6d w = o.wrench(J, &singular);
            return std::make_tuple(w, singular);
          },
          "J"_a, "([f; m] at the TCP, base axes [N, N m], near a singularity) from the TCP Jacobian at q")
      .def_prop_ro("biasing", &MomentumObserver::biasing)
      .def_prop_ro("bias", [](const MomentumObserver& o) { return VectorJ(o.bias()); });
}

}  // namespace mpic::python
