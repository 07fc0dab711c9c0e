#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>

#include <mpic/adrc.hpp>

#include "bind_fields.hpp"
#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeAdrc(nb::module_& m) {
  m.def("fhan", &fhan, "x1"_a, "x2"_a, "r"_a, "h"_a, "Han's time-optimal synthesis function (spec §7)");

  bindParameters<AdrcParameters>(m, "AdrcParameters")
      .def("validate_period", &AdrcParameters::validatePeriod, "period"_a, "prefix"_a = "");
  bindParameters<ComputedTorqueParameters>(m, "ComputedTorqueParameters");

  nb::class_<JointTrackerInput>(m, "JointTrackerInput")
      .def(nb::init<>())
      .def_rw("q", &JointTrackerInput::q, "measured (n,) [rad]")
      .def_rw("qd", &JointTrackerInput::qd, "measured (n,) [rad/s]")
      .def_rw("q_c", &JointTrackerInput::q_c, "commanded (n,) [rad]")
      .def_rw("qd_c", &JointTrackerInput::qd_c, "commanded (n,) [rad/s]")
      .def_rw("tau_ext", &JointTrackerInput::tau_ext, "known external joint torque (n,) [N m]");

  nb::class_<JointTrackerOutput>(m, "JointTrackerOutput")
      .def(nb::init<>())
      .def_ro("tau", &JointTrackerOutput::tau, "applied torque (n,) [N m]")
      .def_ro("tau_unsaturated", &JointTrackerOutput::tau_unsaturated, "(n,) [N m]")
      .def_ro("td_position", &JointTrackerOutput::td_position, "R1 (n,) [rad]")
      .def_ro("td_velocity", &JointTrackerOutput::td_velocity, "R2 (n,) [rad/s]")
      .def_ro("td_acceleration", &JointTrackerOutput::td_acceleration, "R̈1 (n,) [rad/s²]")
      .def_ro("eso_position", &JointTrackerOutput::eso_position, "x̂1 (n,) [rad]")
      .def_ro("eso_velocity", &JointTrackerOutput::eso_velocity, "x̂2 (n,) [rad/s]")
      .def_ro("eso_disturbance", &JointTrackerOutput::eso_disturbance, "x̂3 (n,) [rad/s²]")
      .def_ro("eso_disturbance_torque", &JointTrackerOutput::eso_disturbance_torque, "M̂ x̂3 (n,) [N m]")
      .def_ro("saturated", &JointTrackerOutput::saturated);

  nb::class_<TrackingDifferentiator>(m, "TrackingDifferentiator", "Han's TD per joint (Eq. 10).")
      .def(nb::init<const VectorJ&, double, double, bool>(), "r0"_a, "h0"_a, "period"_a,
           "velocity_feedforward"_a = false)
      .def("reset", &TrackingDifferentiator::reset, "R1"_a, "R2"_a)
      .def(
          "update",
          [](TrackingDifferentiator& td, const VectorJ& q_c, const VectorJ& qd_c) {
            return VectorJ(td.update(q_c, qd_c.size() == 0 ? VectorJ(VectorJ::Zero(q_c.size())) : qd_c));
          },
          "q_c"_a, "qd_c"_a = VectorJ(), "one step; returns R̈1 (n,)")
      .def_prop_ro("position", [](const TrackingDifferentiator& td) { return VectorJ(td.position()); })
      .def_prop_ro("velocity", [](const TrackingDifferentiator& td) { return VectorJ(td.velocity()); })
      .def_prop_ro("acceleration", [](const TrackingDifferentiator& td) { return VectorJ(td.acceleration()); });

  nb::class_<ExtendedStateObserver>(m, "ExtendedStateObserver", "Linear ESO per joint (Eq. 11).")
      .def(nb::init<const VectorJ&, double>(), "omega0"_a, "period"_a)
      .def(
          "reset",
          [](ExtendedStateObserver& e, const VectorJ& x1, const VectorJ& x2, const VectorJ& x3) {
            e.reset(x1, x2, x3.size() == 0 ? VectorJ(VectorJ::Zero(x1.size())) : x3);
          },
          "x1"_a, "x2"_a, "x3"_a = VectorJ())
      .def("update", &ExtendedStateObserver::update, "q"_a, "model_acceleration"_a)
      .def("spectral_radius", &ExtendedStateObserver::spectralRadius, "joint"_a)
      .def_prop_ro("position", [](const ExtendedStateObserver& e) { return VectorJ(e.position()); })
      .def_prop_ro("velocity", [](const ExtendedStateObserver& e) { return VectorJ(e.velocity()); })
      .def_prop_ro("disturbance", [](const ExtendedStateObserver& e) { return VectorJ(e.disturbance()); });

  nb::class_<Adrc>(m, "Adrc", "ADRC per joint on the controller's model (Eq. 10-13).")
      .def(nb::init<RobotModel&, const AdrcParameters&, double, const VectorJ&>(), "model"_a, "params"_a, "period"_a,
           "torque_limit"_a, nb::keep_alive<1, 2>())
      .def("reset", nb::overload_cast<const VectorJ&, const VectorJ&>(&Adrc::reset), "q"_a, "qd"_a)
      .def("reset", nb::overload_cast<const VectorJ&, const VectorJ&, const VectorJ&>(&Adrc::reset), "q"_a, "qd"_a,
           "tau_applied"_a)
      .def("update", &Adrc::update, "input"_a, "output"_a);

  nb::class_<ComputedTorque>(m, "ComputedTorque", "Computed-torque baseline (Eq. 2-3).")
      .def(nb::init<RobotModel&, const ComputedTorqueParameters&, double, const VectorJ&>(), "model"_a, "params"_a,
           "period"_a, "torque_limit"_a, nb::keep_alive<1, 2>())
      .def("reset", nb::overload_cast<const VectorJ&, const VectorJ&>(&ComputedTorque::reset), "q"_a, "qd"_a)
      .def("update", &ComputedTorque::update, "input"_a, "output"_a);
}

}  // namespace mpic::python
