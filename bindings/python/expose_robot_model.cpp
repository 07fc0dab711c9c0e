#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <mpic/robot_model.hpp>

#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

void exposeRobotModel(nb::module_& m) {
  nb::class_<RobotModel>(m, "RobotModel",
                         "The controller's rigid-body model of a serial arm with 6 to 8 joints (Pinocchio): M(q), "
                         "C(q,q̇)q̇, G(q), tool-frame Jacobian in the base frame, forward kinematics. Joints that do "
                         "not move the tool frame, gripper joints and locked_joints are locked out (reduced model).")
      .def(nb::init<const std::string&, const std::string&, const std::vector<std::string>&>(), "urdf_path"_a,
           "tool_frame"_a, "locked_joints"_a = std::vector<std::string>{})
      .def_prop_ro("urdf_path", &RobotModel::urdfPath)
      .def_prop_ro("tool_frame", &RobotModel::toolFrame)
      .def_prop_ro("dof", &RobotModel::dof, "n, the joints the controller drives")
      .def_prop_ro("joint_names", &RobotModel::jointNames, "their URDF names, base to tip")
      .def_prop_ro("locked_joints", &RobotModel::lockedJoints, "URDF joints locked out of the model")
      .def_prop_ro("locked_positions", &RobotModel::lockedPositions, "where each is locked [rad or m]")
      .def_prop_ro("continuous_joints", &RobotModel::continuousJoints, "per joint: unlimited revolute")
      .def_prop_ro("position_lower", &RobotModel::positionLower, "joint limits (n,) [rad]")
      .def_prop_ro("position_upper", &RobotModel::positionUpper, "joint limits (n,) [rad]")
      .def_prop_ro("effort_limit", &RobotModel::effortLimit, "torque limits (n,) [N m]")
      .def_prop_ro("velocity_limit", &RobotModel::velocityLimit, "(n,) [rad/s]")
      .def("set_rotor_inertia", &RobotModel::setRotorInertia, "inertia"_a,
           "the motors' reflected rotor inertia per joint [kg m²], added to M(q)'s diagonal")
      .def_prop_ro("rotor_inertia", &RobotModel::rotorInertia)
      .def("add_tool_payload", &RobotModel::addToolPayload, "mass"_a, "com"_a,
           "Adds a point mass [kg] at com [m] in the flange frame (the URDF tool frame).")
      .def("set_tool_offset", &RobotModel::setToolOffset, "position"_a, "rotation"_a = Eigen::Matrix3d::Identity(),
           "Moves the TCP to position [m] / rotation in the flange frame; FK and J then refer to it.")
      .def_prop_ro("tool_offset_position", &RobotModel::toolOffsetPosition, "TCP in the flange frame (3,) [m]")
      .def_prop_ro("tool_offset_rotation", &RobotModel::toolOffsetRotation, "TCP axes in the flange frame (3, 3)")
      .def(
          "mass_matrix", [](RobotModel& r, const VectorJ& q) { return MatrixJ(r.massMatrix(q)); }, "q"_a,
          "M(q) (n, n) [kg m²]")
      .def(
          "nonlinear_effects",
          [](RobotModel& r, const VectorJ& q, const VectorJ& v) { return VectorJ(r.nonlinearEffects(q, v)); }, "q"_a,
          "v"_a, "C(q, q̇) q̇ + G(q) (n,) [N m]")
      .def(
          "gravity", [](RobotModel& r, const VectorJ& q) { return VectorJ(r.gravity(q)); }, "q"_a, "G(q) (n,) [N m]")
      .def(
          "coriolis_transpose_times",
          [](RobotModel& r, const VectorJ& q, const VectorJ& v) { return VectorJ(r.coriolisTransposeTimes(q, v)); },
          "q"_a, "v"_a, "C(q, v)ᵀ v (n,) [N m] (Ṁ = C + Cᵀ)")
      .def(
          "jacobian", [](RobotModel& r, const VectorJ& q) { return Matrix6J(r.jacobian(q)); }, "q"_a,
          "tool-frame Jacobian (6, n), rows [linear; angular], base-frame axes")
      .def(
          "forward_kinematics",
          [](RobotModel& r, const VectorJ& q) {
            Eigen::Vector3d p;
            Eigen::Matrix3d R;
            r.forwardKinematics(q, p, R);
            return std::make_tuple(p, R);
          },
          "q"_a, "tool position (3,) [m] and rotation (3, 3) in the base frame")
      .def(
          "forward_dynamics",
          [](RobotModel& r, const VectorJ& q, const VectorJ& v, const VectorJ& tau) {
            return VectorJ(r.forwardDynamics(q, v, tau));
          },
          "q"_a, "v"_a, "tau"_a, "q̈ (n,) [rad/s²]");
}

}  // namespace mpic::python
