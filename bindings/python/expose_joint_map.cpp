#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <mpic/joint_map.hpp>

#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeJointMap(nb::module_& m) {
  nb::class_<OrientationParameters>(m, "OrientationParameters",
                                    "Rotational impedance M ω̇ + D (ω − ω_d) + K log(R_c R_dᵀ) = m_ext, diagonal.")
      .def(nb::init<>())
      .def_rw("M", &OrientationParameters::M, "rotational inertia (3,) [kg m²]")
      .def_rw("D", &OrientationParameters::D, "rotational damping (3,) [N m s/rad]")
      .def_rw("K", &OrientationParameters::K, "rotational stiffness (3,) [N m/rad]")
      .def_rw("compliant", &OrientationParameters::compliant, "false: R_c = R_d, the moment is ignored")
      .def("validate", &OrientationParameters::validate, "prefix"_a = "joint_map.orientation");

  nb::class_<JointMapParameters>(m, "JointMapParameters", "Cartesian → joint map (Eq. 9) settings.")
      .def(nb::init<>())
      .def_rw("orientation", &JointMapParameters::orientation)
      .def_rw("damping_max", &JointMapParameters::damping_max, "DLS damping at w = 0 [m]")
      .def_rw("manipulability_threshold", &JointMapParameters::manipulability_threshold,
              "w = |det J| below which damping starts [m³]")
      .def_rw("correction_iterations", &JointMapParameters::correction_iterations,
              "Newton steps of FK(q_c) onto the commanded pose per cycle [-]")
      .def("validate", &JointMapParameters::validate, "prefix"_a = "joint_map");

  nb::class_<JointMapInfo>(m, "JointMapInfo", "Diagnostics of one joint-map update.")
      .def_ro("manipulability", &JointMapInfo::manipulability, "|det J(q_c)| [m³]")
      .def_ro("damping", &JointMapInfo::damping, "DLS damping applied [m]")
      .def_ro("position_error", &JointMapInfo::position_error, "‖p_c − FK_p(q_c)‖ [m]")
      .def_ro("orientation_error", &JointMapInfo::orientation_error, "‖log(R_c FK_R(q_c)ᵀ)‖ [rad]")
      .def_ro("limited", &JointMapInfo::limited, "a joint position or velocity limit was active");

  nb::class_<JointCommand>(m, "JointCommand", "Joint command q_c, q̇_c and the commanded orientation.")
      .def_ro("q", &JointCommand::q, "q_c (6,) [rad]")
      .def_ro("qd", &JointCommand::qd, "q̇_c (6,) [rad/s]")
      .def_ro("twist", &JointCommand::twist, "[v_c; ω_c] (6,) [m/s; rad/s]")
      .def_ro("R_c", &JointCommand::R_c, "commanded orientation (3, 3)")
      .def_ro("w_c", &JointCommand::w_c, "commanded angular velocity (3,) [rad/s]")
      .def_ro("p_reach", &JointCommand::p_reach, "FK_p(q_c) (3,) [m]")
      .def_ro("v_reach", &JointCommand::v_reach, "J_v q̇_c (3,) [m/s]")
      .def_ro("info", &JointCommand::info);

  m.def("rotation_log", &rotationLog, "R"_a, "SO(3) log as a rotation vector (3,) [rad]");
  m.def("rotation_exp", &rotationExp, "w"_a, "SO(3) exp of a rotation vector [rad]");

  nb::class_<JointMap>(m, "JointMap",
                       "Eq. 9 closed on FK(q_c): predict q_c += Ts q̇_c, Newton-correct onto (p_c, R_c), "
                       "q̇_c = J⁺ [v_c; ω_c] with damped least squares near singularities.")
      .def(nb::init<RobotModel&, const JointMapParameters&, double>(), "model"_a, "params"_a, "Ts"_a,
           nb::keep_alive<1, 2>())
      .def("set_limits", &JointMap::setLimits, "q_lower"_a, "q_upper"_a, "qd_max"_a)
      .def("reset", &JointMap::reset, "q"_a)
      .def("update", &JointMap::update, "p_c"_a, "v_c"_a, "R_d"_a, "w_d"_a, "moment"_a,
           nb::rv_policy::reference_internal)
      .def(
          "solve",
          [](const JointMap& jm, const Matrix6d& J, const Vector6d& b) {
            Vector6d x;
            double w = 0.0;
            const double lambda = jm.solve(J, b, x, w);
            return std::make_tuple(Vector6d(x), lambda, w);
          },
          "J"_a, "b"_a, "damped least squares J x = b → (x, λ, |det J|)")
      .def_prop_ro("command", &JointMap::command, nb::rv_policy::reference_internal);
}

}  // namespace mpic::python
