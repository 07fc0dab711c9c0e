#include <nanobind/eigen/dense.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <mpic/controller.hpp>

#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

namespace {

// One flat row per cycle for logging from Python at full rate (one call instead of dozens of attribute reads).
const std::vector<std::pair<std::string, int>> kLogLayout = {{"tau", 6},
                                                             {"p_c", 3},
                                                             {"v_c", 3},
                                                             {"a_c", 3},
                                                             {"q_c", 6},
                                                             {"qd_c", 6},
                                                             {"td_position", 6},
                                                             {"td_velocity", 6},
                                                             {"eso_position", 6},
                                                             {"eso_disturbance", 6},
                                                             {"eso_disturbance_torque", 6},
                                                             {"tau_unsaturated", 6},
                                                             {"f_ext", 3},
                                                             {"m_ext", 3},
                                                             {"tcp_position", 3},
                                                             {"status", 1},
                                                             {"mpic_status", 1},
                                                             {"iterations", 1},
                                                             {"solve_time_us", 1},
                                                             {"update_time_us", 1},
                                                             {"manipulability", 1},
                                                             {"damping", 1},
                                                             {"joint_map_error", 1},
                                                             {"rejected_inputs", 1},
                                                             {"saturated", 1},
                                                             {"command_excess", 1},
                                                             {"fault_reason", 1},
                                                             {"stale_cycles", 1},
                                                             {"joint_limited", 1}};

Eigen::VectorXd logRow(const ControllerOutput& o) {
  int width = 0;
  for (const auto& [name, w] : kLogLayout) width += w;
  Eigen::VectorXd r(width);
  int i = 0;
  auto put = [&](const auto& v) {
    r.segment(i, v.size()) = v;
    i += static_cast<int>(v.size());
  };
  auto one = [&](double v) { r[i++] = v; };
  put(o.tau);
  put(o.cartesian.p);
  put(o.cartesian.v);
  put(o.cartesian.a);
  put(o.joint.q);
  put(o.joint.qd);
  put(o.tracker.td_position);
  put(o.tracker.td_velocity);
  put(o.tracker.eso_position);
  put(o.tracker.eso_disturbance);
  put(o.tracker.eso_disturbance_torque);
  put(o.tracker.tau_unsaturated);
  put(o.f_ext);
  put(o.m_ext);
  put(o.tcp_position);
  one(static_cast<double>(o.status));
  one(static_cast<double>(o.mpic_status));
  one(o.mpic_info.iterations);
  one(o.mpic_info.solve_time_us);
  one(o.update_time_us);
  one(o.joint.info.manipulability);
  one(o.joint.info.damping);
  one(o.joint.info.position_error);
  one(static_cast<double>(o.rejected_inputs));
  one(o.tracker.saturated ? 1.0 : 0.0);
  one(o.mpic_info.command_excess);
  one(static_cast<double>(o.fault_reason));
  one(o.stale_cycles);
  one(o.joint.info.limited ? 1.0 : 0.0);
  return r;
}

}  // namespace

void exposeController(nb::module_& m) {
  nb::enum_<CartesianLaw>(m, "CartesianLaw", "How the Cartesian command is produced.")
      .value("mpic", CartesianLaw::Mpic)
      .value("impedance", CartesianLaw::Impedance)
      .value("clamped_impedance", CartesianLaw::ClampedImpedance);
  nb::enum_<JointTrackerType>(m, "JointTrackerType", "Joint-level tracker.")
      .value("adrc", JointTrackerType::Adrc)
      .value("computed_torque", JointTrackerType::ComputedTorque);
  nb::enum_<ControllerStatus>(m, "ControllerStatus", "Outcome of one Controller.update.")
      .value("ok", ControllerStatus::Ok)
      .value("torque_saturated", ControllerStatus::TorqueSaturated)
      .value("near_singularity", ControllerStatus::NearSingularity)
      .value("fallback", ControllerStatus::Fallback)
      .value("invalid_input", ControllerStatus::InvalidInput)
      .value("not_reset", ControllerStatus::NotReset)
      .value("recovering", ControllerStatus::Recovering)
      .value("joint_limited", ControllerStatus::JointLimited)
      .value("fault", ControllerStatus::Fault);
  nb::enum_<FaultReason>(m, "FaultReason", "Why the controller latched a fault.")
      .value("none", FaultReason::None)
      .value("joint_position", FaultReason::JointPosition)
      .value("joint_velocity", FaultReason::JointVelocity)
      .value("wrench", FaultReason::Wrench)
      .value("internal", FaultReason::Internal);
  m.attr("INPUT_TIME") = static_cast<unsigned>(kInputTime);
  m.attr("INPUT_POSITION") = static_cast<unsigned>(kInputPosition);
  m.attr("INPUT_VELOCITY") = static_cast<unsigned>(kInputVelocity);
  m.attr("INPUT_WRENCH") = static_cast<unsigned>(kInputWrench);
  m.attr("INPUT_REFERENCE") = static_cast<unsigned>(kInputReference);
  m.attr("INPUT_ORIENTATION") = static_cast<unsigned>(kInputOrientation);
  m.attr("INPUT_FROZEN") = static_cast<unsigned>(kInputFrozen);

  nb::class_<WrenchParameters>(m, "WrenchParameters", "F/T sensor input path: bias, tool gravity, frames, filter.")
      .def(nb::init<>())
      .def_rw("sensor_frame", &WrenchParameters::sensor_frame, "wrench in sensor axes (else base, at the TCP)")
      .def_rw("tool_mass", &WrenchParameters::tool_mass, "believed tool mass [kg]")
      .def_rw("tool_com", &WrenchParameters::tool_com, "tool centre of mass, sensor frame (3,) [m]")
      .def_rw("bias", &WrenchParameters::bias, "sensor offset (6,) [N, N m]")
      .def_rw("gravity", &WrenchParameters::gravity, "gravity, base frame (3,) [m/s²]")
      .def_rw("cutoff_frequency", &WrenchParameters::cutoff_frequency, "low-pass cutoff, 0 = off [Hz]")
      .def_rw("force_limit", &WrenchParameters::force_limit, "rated range per force axis [N]")
      .def_rw("moment_limit", &WrenchParameters::moment_limit, "rated range per moment axis [N m]")
      .def_rw("force_slew_rate", &WrenchParameters::force_slew_rate, "largest plausible |df_i/dt| [N/s]")
      .def_rw("moment_slew_rate", &WrenchParameters::moment_slew_rate, "largest plausible |dm_i/dt| [N m/s]")
      .def_rw("joint_feedforward", &WrenchParameters::joint_feedforward,
              "feed Jᵀ w forward to the joint tracker as a known torque")
      .def("validate", &WrenchParameters::validate, "prefix"_a = "wrench");

  nb::class_<SafetyParameters>(m, "SafetyParameters", "Limits below the command, the joint-sensor model, faults.")
      .def(nb::init<>())
      .def_rw("reach_margin", &SafetyParameters::reach_margin, "inside the model's reach sphere; < 0: off [m]")
      .def_rw("joint_position_margin", &SafetyParameters::joint_position_margin, "q_c inside URDF limits [rad]")
      .def_rw("joint_velocity_scale", &SafetyParameters::joint_velocity_scale, "of the URDF velocity limits (0, 1]")
      .def_rw("joint_input_margin", &SafetyParameters::joint_input_margin, "measured q beyond limits rejected [rad]")
      .def_rw("joint_jump_factor", &SafetyParameters::joint_jump_factor, "|Δq| > factor Ts q̇_max rejected [-]")
      .def_rw("joint_velocity_factor", &SafetyParameters::joint_velocity_factor, "|q̇| > factor q̇_max rejected [-]")
      .def_rw("fault_time", &SafetyParameters::fault_time, "rejected this long in a row: fault [s]")
      .def_rw("max_tracking_error", &SafetyParameters::max_tracking_error, "command pulled toward the TCP [m]")
      .def_rw("hold_damping", &SafetyParameters::hold_damping, "fault hold: joint damping 2 ωd M [rad/s]")
      .def_rw("hold_stiffness", &SafetyParameters::hold_stiffness, "fault hold: joint stiffness ωk² M [rad/s]")
      .def_rw("hold_error_limit", &SafetyParameters::hold_error_limit, "fault hold: spring error cap [rad]")
      .def("validate", &SafetyParameters::validate, "prefix"_a = "safety");

  nb::class_<ControllerParameters>(m, "ControllerParameters", "Everything a Controller is configured from.")
      .def(nb::init<>())
      .def_rw("mpic", &ControllerParameters::mpic)
      .def_rw("cartesian_law", &ControllerParameters::cartesian_law)
      .def_rw("joint_map", &ControllerParameters::joint_map)
      .def_rw("joint_tracker", &ControllerParameters::joint_tracker)
      .def_rw("adrc", &ControllerParameters::adrc)
      .def_rw("computed_torque", &ControllerParameters::computed_torque)
      .def_rw("wrench", &ControllerParameters::wrench)
      .def_rw("safety", &ControllerParameters::safety)
      .def_rw("torque_limit", &ControllerParameters::torque_limit, "(6,) [N m] or empty for the URDF's")
      .def_rw("torque_limit_scale", &ControllerParameters::torque_limit_scale, "(0, 1] [-]")
      .def("validate", &ControllerParameters::validate);

  nb::class_<ControllerReference>(m, "ControllerReference", "Cartesian reference over the horizon + orientation.")
      .def(nb::init<int>(), "Np"_a = 10)
      .def_rw("p_d", &ControllerReference::p_d, "(3, Np) [m]")
      .def_rw("v_d", &ControllerReference::v_d, "(3, Np) [m/s]")
      .def_rw("a_d", &ControllerReference::a_d, "(3, Np) [m/s²]")
      .def_rw("R_d", &ControllerReference::R_d, "tool orientation (3, 3)")
      .def_rw("w_d", &ControllerReference::w_d, "angular velocity (3,) [rad/s]")
      .def("hold_reference", &ControllerReference::holdReference, "p"_a, "v"_a, "a"_a);

  nb::class_<ControllerOutput>(m, "ControllerOutput", "Torque, commands, TD/ESO states, status, diagnostics.")
      .def(nb::init<>())
      .def_ro("tau", &ControllerOutput::tau, "(6,) [N m]")
      .def_ro("status", &ControllerOutput::status)
      .def_ro("rejected_inputs", &ControllerOutput::rejected_inputs, "INPUT_* bits")
      .def_ro("fault_reason", &ControllerOutput::fault_reason)
      .def_ro("stale_cycles", &ControllerOutput::stale_cycles, "cycles since the oldest input was accepted")
      .def_ro("f_ext", &ControllerOutput::f_ext, "processed force, base frame (3,) [N]")
      .def_ro("m_ext", &ControllerOutput::m_ext, "processed moment about the TCP, base frame (3,) [N m]")
      .def_ro("cartesian", &ControllerOutput::cartesian, "p_c, v_c, a_c")
      .def_ro("mpic_status", &ControllerOutput::mpic_status)
      .def_ro("mpic_info", &ControllerOutput::mpic_info)
      .def_ro("joint", &ControllerOutput::joint, "q_c, q̇_c, R_c, joint-map diagnostics")
      .def_ro("tracker", &ControllerOutput::tracker, "TD, ESO, unsaturated torque")
      .def_ro("tcp_position", &ControllerOutput::tcp_position, "FK(q) (3,) [m]")
      .def_ro("update_time_us", &ControllerOutput::update_time_us, "[µs]")
      .def("log_row", &logRow, "every field as one flat float row; layout in ControllerOutput.LOG_LAYOUT")
      .def_prop_ro_static(
          "LOG_LAYOUT", [](nb::handle) { return kLogLayout; }, "[(name, width), ...]");

  nb::class_<Controller>(m, "Controller", nb::dynamic_attr(),
                         "wrench → MPIC (or IC) → joint map → ADRC (or computed torque) → τ. Lifecycle: configure → "
                         "reset → update every Tc = mpic.impedance.Ts.")
      .def(nb::init<>())
      .def(nb::init<const RobotModel&, const ControllerParameters&>(), "model"_a, "params"_a)
      .def("configure", &Controller::configure, "model"_a, "params"_a)
      .def_prop_ro("configured", &Controller::configured)
      .def("reset", nb::overload_cast<double, const Vector6d&, const Vector6d&>(&Controller::reset), "t"_a, "q"_a,
           "qd"_a)
      .def("reset", nb::overload_cast<double, const Vector6d&, const Vector6d&, const Vector6d&>(&Controller::reset),
           "t"_a, "q"_a, "qd"_a, "tau_applied"_a)
      .def("update", &Controller::update, "t"_a, "q"_a, "qd"_a, "wrench"_a, "reference"_a, "output"_a,
           "one real-time cycle into a preallocated output")
      .def("make_reference", &Controller::makeReference)
      .def("make_output", &Controller::makeOutput)
      .def_prop_ro("parameters", &Controller::parameters)
      .def_prop_ro("constraints", &Controller::constraints, "what the MPIC enforces: the user's + the reach sphere")
      .def_prop_ro("reset_excess", &Controller::resetExcess, "excess of the start over the bounds [m or m/s]")
      .def_prop_ro("faulted", &Controller::faulted)
      .def_prop_ro("fault_reason", &Controller::faultReason)
      .def_prop_ro("torque_limit", [](const Controller& c) { return Vector6d(c.torqueLimit()); })
      .def_prop_ro("period", &Controller::period, "Tc [s]")
      .def_prop_ro("horizon", &Controller::horizon)
      .def_prop_ro(
          "model", [](Controller& c) -> RobotModel& { return c.model(); }, nb::rv_policy::reference_internal,
          "the controller's own copy of the robot model");
}

}  // namespace mpic::python
