#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <mpic/joint_map.hpp>

#include "bind_fields.hpp"
#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeJointMap(nb::module_& m) {
  bindParameters<OrientationParameters>(m, "OrientationParameters");
  bindParameters<PostureParameters>(m, "PostureParameters");
  bindParameters<JointMapParameters>(m, "JointMapParameters");

  nb::class_<JointMapInfo>(m, "JointMapInfo", "Diagnostics of one joint-map update.")
      .def_ro("manipulability", &JointMapInfo::manipulability, "|det J(q_c)| [m³]")
      .def_ro("damping", &JointMapInfo::damping, "DLS damping applied [m]")
      .def_ro("position_error", &JointMapInfo::position_error, "‖p_c − FK_p(q_c)‖ [m]")
      .def_ro("orientation_error", &JointMapInfo::orientation_error, "‖log(R_c FK_R(q_c)ᵀ)‖ [rad]")
      .def_ro("limited", &JointMapInfo::limited, "a joint position or velocity limit was active")
      .def_ro("posture_error", &JointMapInfo::posture_error, "‖q_c − q_rest‖ (n > 6) [rad]")
      .def_ro("nullspace_speed", &JointMapInfo::nullspace_speed, "joint speed the posture task adds (n > 6) [rad/s]");

  nb::class_<JointCommand>(m, "JointCommand", "Joint command q_c, q̇_c and the commanded orientation.")
      .def_ro("q", &JointCommand::q, "q_c (n,) [rad]")
      .def_ro("qd", &JointCommand::qd, "q̇_c (n,) [rad/s]")
      .def_ro("twist", &JointCommand::twist, "[v_c; ω_c] (6,) [m/s; rad/s]")
      .def_ro("R_c", &JointCommand::R_c, "commanded orientation (3, 3)")
      .def_ro("w_c", &JointCommand::w_c, "commanded angular velocity (3,) [rad/s]")
      .def_ro("p_reach", &JointCommand::p_reach, "FK_p(q_c) (3,) [m]")
      .def_ro("v_reach", &JointCommand::v_reach, "J_v q̇_c (3,) [m/s]")
      .def_ro("info", &JointCommand::info);

  m.def("rotation_log", &rotationLog, "R"_a, "SO(3) log as a rotation vector (3,) [rad]");
  m.def("rotation_exp", &rotationExp, "w"_a, "SO(3) exp of a rotation vector [rad]");

  nb::class_<JointMap>(m, "JointMap",
                       "Eq. 9 closed on FK(q_c): predict q_c += period q̇_c, Newton-correct onto (p_c, R_c), "
                       "q̇_c = J⁺ [v_c; ω_c] with damped least squares near singularities.")
      .def(nb::init<RobotModel&, const JointMapParameters&, double>(), "model"_a, "params"_a, "period"_a,
           nb::keep_alive<1, 2>())
      .def("set_limits", &JointMap::setLimits, "q_lower"_a, "q_upper"_a, "qd_max"_a)
      .def("reset", &JointMap::reset, "q"_a)
      .def("update", &JointMap::update, "p_c"_a, "v_c"_a, "R_d"_a, "w_d"_a, "moment"_a,
           nb::rv_policy::reference_internal)
      .def(
          "solve",
          [](const JointMap& jm, const Matrix6J& J, const Vector6d& b, const std::optional<VectorJ>& x0) {
            VectorJ x;
            double w = 0.0;
            const double lambda = x0 ? jm.solve(J, b, *x0, x, w) : jm.solve(J, b, x, w);
            return std::make_tuple(x, lambda, w);
          },
          "J"_a, "b"_a, "x0"_a = nb::none(),
          "damped least squares J x = b → (x, λ, w); n > 6: nearest x0 in the metric W (x0's null-space part kept)")
      .def_prop_ro("metric", &JointMap::metric, nb::rv_policy::copy, "W of the redundant solve (n, n)")
      .def_prop_ro("rest_posture", &JointMap::restPosture, nb::rv_policy::copy, "q_rest (n,) [rad]")
      .def("posture_velocity", &JointMap::postureVelocity, "q"_a, "the posture task's q̇_0 at q (n,) [rad/s]")
      .def_prop_ro("command", &JointMap::command, nb::rv_policy::reference_internal);
}

}  // namespace mpic::python
