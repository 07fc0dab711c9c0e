#include <nanobind/eigen/dense.h>
#include <nanobind/stl/pair.h>

#include <mpic/impedance.hpp>

#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeImpedance(nb::module_& m) {
  nb::class_<CartesianCommand>(m, "CartesianCommand", "Commanded Cartesian state of the impedance model.")
      .def(nb::init<>())
      .def_rw("p", &CartesianCommand::p, "p_c (3,) [m]")
      .def_rw("v", &CartesianCommand::v, "v_c (3,) [m/s]")
      .def_rw("a", &CartesianCommand::a, "a_c applied last step (3,) [m/s²]");

  nb::class_<ImpedanceModel>(m, "ImpedanceModel", "Discrete impedance model x⁺ = A x + B u (Eq. 7).")
      .def(nb::init<const ImpedanceParameters&, double>(), "params"_a, "period"_a = kDefaultPeriod)
      .def_prop_ro("parameters", &ImpedanceModel::parameters)
      .def_prop_ro("period", &ImpedanceModel::period, "the control period [s]")
      .def_prop_ro("beta", &ImpedanceModel::beta, "coefficient of a_c in p⁺ [s²]")
      .def("acceleration", &ImpedanceModel::acceleration, "p_c"_a, "v_c"_a, "f_ext"_a, "p_d"_a, "v_d"_a, "a_d"_a,
           "a_c of Eq. 6 (3,) [m/s²]")
      .def(
          "integrate",
          [](const ImpedanceModel& im, Eigen::Vector3d p, Eigen::Vector3d v, const Eigen::Vector3d& a) {
            im.integrate(p, v, a);
            return std::make_pair(p, v);
          },
          "p"_a, "v"_a, "a"_a, "one step of the discrete model: (p⁺, v⁺)")
      .def("A", &ImpedanceModel::A)
      .def("B", &ImpedanceModel::B)
      .def("Gamma", &ImpedanceModel::Gamma, "Γ = M⁻¹ [K, D, −I] (3, 9)");

  nb::class_<ImpedanceController>(m, "ImpedanceController", "Plain impedance control (Eq. 6), the paper's baseline.")
      .def(nb::init<const ImpedanceParameters&, double>(), "params"_a, "period"_a = kDefaultPeriod)
      .def("reset", &ImpedanceController::reset, "p_c"_a, "v_c"_a = Eigen::Vector3d::Zero())
      .def(
          "update",
          [](ImpedanceController& ic, const Eigen::Vector3d& f, const Eigen::Vector3d& p_d, const Eigen::Vector3d& v_d,
             const Eigen::Vector3d& a_d) {
            CartesianCommand c;
            const Status s = ic.update(f, p_d, v_d, a_d, c);
            return std::make_pair(s, c);
          },
          "f_ext"_a, "p_d"_a, "v_d"_a = Eigen::Vector3d::Zero(), "a_d"_a = Eigen::Vector3d::Zero(),
          "one cycle → (Status, CartesianCommand)")
      .def_prop_ro("command", &ImpedanceController::command);
}

}  // namespace mpic::python
