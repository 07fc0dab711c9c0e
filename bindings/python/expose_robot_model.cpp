#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <mpic/robot_model.hpp>

#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeRobotModel(nb::module_& m) {
  nb::class_<RobotModel>(m, "RobotModel",
                         "The controller's rigid-body model of a 6-DOF arm (Pinocchio): M(q), C(q,q̇)q̇, G(q), "
                         "tool-frame Jacobian in the base frame, forward kinematics.")
      .def(nb::init<const std::string&, const std::string&>(), "urdf_path"_a, "tool_frame"_a)
      .def_prop_ro("urdf_path", &RobotModel::urdfPath)
      .def_prop_ro("tool_frame", &RobotModel::toolFrame)
      .def_prop_ro("dof", &RobotModel::dof)
      .def_prop_ro("position_lower", &RobotModel::positionLower, "joint limits (6,) [rad]")
      .def_prop_ro("position_upper", &RobotModel::positionUpper, "joint limits (6,) [rad]")
      .def_prop_ro("effort_limit", &RobotModel::effortLimit, "torque limits (6,) [N m]")
      .def_prop_ro("velocity_limit", &RobotModel::velocityLimit, "(6,) [rad/s]")
      .def("add_tool_payload", &RobotModel::addToolPayload, "mass"_a, "com"_a,
           "Adds a point mass [kg] at com [m] in the flange frame (the URDF tool frame).")
      .def("set_tool_offset", &RobotModel::setToolOffset, "position"_a, "rotation"_a = Eigen::Matrix3d::Identity(),
           "Moves the TCP to position [m] / rotation in the flange frame; FK and J then refer to it.")
      .def_prop_ro("tool_offset_position", &RobotModel::toolOffsetPosition, "TCP in the flange frame (3,) [m]")
      .def_prop_ro("tool_offset_rotation", &RobotModel::toolOffsetRotation, "TCP axes in the flange frame (3, 3)")
      .def(
          "mass_matrix", [](RobotModel& r, const Vector6d& q) { return Matrix6d(r.massMatrix(q)); }, "q"_a,
          "M(q) (6, 6) [kg m²]")
      .def(
          "nonlinear_effects",
          [](RobotModel& r, const Vector6d& q, const Vector6d& v) { return Vector6d(r.nonlinearEffects(q, v)); }, "q"_a,
          "v"_a, "C(q, q̇) q̇ + G(q) (6,) [N m]")
      .def(
          "gravity", [](RobotModel& r, const Vector6d& q) { return Vector6d(r.gravity(q)); }, "q"_a, "G(q) (6,) [N m]")
      .def(
          "jacobian", [](RobotModel& r, const Vector6d& q) { return Matrix6d(r.jacobian(q)); }, "q"_a,
          "tool-frame Jacobian (6, 6), rows [linear; angular], base-frame axes")
      .def(
          "forward_kinematics",
          [](RobotModel& r, const Vector6d& q) {
            Eigen::Vector3d p;
            Eigen::Matrix3d R;
            r.forwardKinematics(q, p, R);
            return std::make_tuple(p, R);
          },
          "q"_a, "tool position (3,) [m] and rotation (3, 3) in the base frame")
      .def(
          "forward_dynamics",
          [](RobotModel& r, const Vector6d& q, const Vector6d& v, const Vector6d& tau) {
            return Vector6d(r.forwardDynamics(q, v, tau));
          },
          "q"_a, "v"_a, "tau"_a, "q̈ (6,) [rad/s²]");
}

}  // namespace mpic::python
