#include <nanobind/eigen/dense.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <mpic/controller.hpp>
#include <mpic/log.hpp>

#include "bind_fields.hpp"
#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

namespace {

/// The parameters of the stages, the ISO/TS 15066 functions and the rejected-input bits.
void exposeStageParameters(nb::module_& m) {
  m.attr("INPUT_TIME") = static_cast<unsigned>(kInputTime);
  m.attr("INPUT_POSITION") = static_cast<unsigned>(kInputPosition);
  m.attr("INPUT_VELOCITY") = static_cast<unsigned>(kInputVelocity);
  m.attr("INPUT_WRENCH") = static_cast<unsigned>(kInputWrench);
  m.attr("INPUT_REFERENCE") = static_cast<unsigned>(kInputReference);
  m.attr("INPUT_ORIENTATION") = static_cast<unsigned>(kInputOrientation);
  m.attr("INPUT_FROZEN") = static_cast<unsigned>(kInputFrozen);
  m.attr("INPUT_LIMITS") = static_cast<unsigned>(kInputLimits);
  m.attr("INPUT_HUMANS") = static_cast<unsigned>(kInputHumans);

  bindParameters<WrenchParameters>(m, "WrenchParameters");
  bindParameters<SafetyParameters>(m, "SafetyParameters");
  bindParameters<TrackingMarginParameters>(m, "TrackingMarginParameters");
  nb::class_<TrackingMarginInfo>(m, "TrackingMarginInfo", "The margins applied this cycle, at step 1.")
      .def_ro("position", &TrackingMarginInfo::position, "each axis' position rows (3,) [m]")
      .def_ro("halfspace", &TrackingMarginInfo::halfspace, "the largest of the position half-spaces' [m]")
      .def_ro("lag_time", &TrackingMarginInfo::lag_time, "the arm's estimated lag behind a moving command [s]")
      .def_ro("velocity", &TrackingMarginInfo::velocity, "each axis' velocity rows (3,) [m/s]")
      .def_ro("velocity_halfspace", &TrackingMarginInfo::velocity_halfspace, "the largest velocity half-space's [m/s]")
      .def_ro("speed", &TrackingMarginInfo::speed, "the speed limit's [m/s]");
  bindParameters<ContactParameters>(m, "ContactParameters");
  nb::class_<ContactInfo>(m, "ContactInfo", "The contact model the MPIC predicted the force with, per axis.")
      .def_ro("stiffness", &ContactInfo::stiffness, "K_e (3,) [N/m] (0: none)")
      .def_ro("damping", &ContactInfo::damping, "D_e (3,) [N s/m]")
      .def_ro("samples", &ContactInfo::samples, "updates since the contact began (3,) (0: no contact)")
      .def_ro("estimate", &ContactInfo::estimate, "the least squares stiffness now, trusted or not (3,) [N/m]");
  bindParameters<EnergyTankParameters>(m, "EnergyTankParameters");
  nb::class_<EnergyTankInfo>(m, "EnergyTankInfo", "The energy tank this cycle.")
      .def_ro("level", &EnergyTankInfo::level, "T [J]")
      .def_ro("storage", &EnergyTankInfo::storage, "H of the command against the reference it follows [J]")
      .def_ro("port_work", &EnergyTankInfo::port_work,
              "the environment's work on the arm since reset, as the tank counts it [J]")
      .def_ro("ramp_delay", &EnergyTankInfo::ramp_delay, "how much longer the impedance ramps took, since reset [s]")
      .def_ro("reference_delay", &EnergyTankInfo::reference_delay, "how long the reference waited, since reset [s]")
      .def_ro("forced", &EnergyTankInfo::forced, "what drained it below its minimum since reset [J]")
      .def_ro("ramp_pace", &EnergyTankInfo::ramp_pace, "the share of its step the impedance ramp took")
      .def_ro("reference_pace", &EnergyTankInfo::reference_pace,
              "the share of its step the reference took, on its slowest axis")
      .def_ro("reference_lag", &EnergyTankInfo::reference_lag, "the reference followed behind the given one [m]")
      .def_ro("hold_rejection", &EnergyTankInfo::hold_rejection,
              "the share of its observed disturbance the fault hold's tracker cancelled");
  bindParameters<PflParameters>(m, "PflParameters")
      .def(
          "limits",
          [](const PflParameters& p) {
            const BodyRegionLimits b = p.limits();
            return nb::make_tuple(b.transient_force, b.stiffness, b.mass);
          },
          "(F_T [N], k [N/m], m_H [kg]) of the region with the overrides");
  bindParameters<SsmParameters>(m, "SsmParameters")
      .def("speed_limit", &SsmParameters::speedLimit, "separation"_a, "human_speed"_a, "deceleration"_a,
           "the largest v_r with S_p(v_r) <= separation [m/s]");
  bindParameters<ControllerParameters>(m, "ControllerParameters");
  m.def(
      "iso_body_region_limits",
      [](BodyRegion r) {
        const BodyRegionLimits b = isoBodyRegionLimits(r);
        return nb::make_tuple(b.transient_force, b.stiffness, b.mass);
      },
      "region"_a, "ISO/TS 15066 Annex A: (F_T = 2 × quasi-static [N], k [N/m], m_H [kg])");
  m.def(
      "pfl_speed_limit",
      [](double force, double stiffness, double body_mass, double robot_mass) {
        return pflSpeedLimit({force, stiffness, body_mass}, robot_mass);
      },
      "transient_force"_a, "stiffness"_a, "body_mass"_a, "robot_mass"_a, "v_max = F_T / √(μ k) [m/s]");
}

/// What goes into and comes out of an update.
void exposeControllerIo(nb::module_& m) {
  nb::class_<ControllerReference>(m, "ControllerReference", "Cartesian reference over the horizon + orientation.")
      .def(nb::init<int>(), "Np"_a = kDefaultHorizon)
      .def_rw("p_d", &ControllerReference::p_d, "(3, Np) [m]")
      .def_rw("v_d", &ControllerReference::v_d, "(3, Np) [m/s]")
      .def_rw("a_d", &ControllerReference::a_d, "(3, Np) [m/s²]")
      .def_rw("R_d", &ControllerReference::R_d, "tool orientation (3, 3)")
      .def_rw("w_d", &ControllerReference::w_d, "angular velocity (3,) [rad/s]")
      .def_rw("limits", &ControllerReference::limits, "this cycle's values of mpic.constraints (ConstraintValues)")
      .def_rw("speed_limit", &ControllerReference::speed_limit, "this cycle's speed limit, if lower [m/s]")
      .def_rw("human_points", &ControllerReference::human_points, "(3, ssm.points) [m]; a column of inf: nobody")
      .def_rw("human_velocities", &ControllerReference::human_velocities, "(3, ssm.points) or empty [m/s]")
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
      .def_ro("speed_limit", &ControllerOutput::speed_limit, "the command's speed limit this cycle [m/s]")
      .def_ro("pfl_speed_limit", &ControllerOutput::pfl_speed_limit, "v_max of PFL (inf: off) [m/s]")
      .def_ro("effective_mass", &ControllerOutput::effective_mass, "m_R along the PFL direction [kg]")
      .def_ro("separation", &ControllerOutput::separation, "smallest TCP distance to a tracked point [m]")
      .def_ro("ssm_speed_limit", &ControllerOutput::ssm_speed_limit, "SSM speed limit (inf: off) [m/s]")
      .def_ro("margin", &ControllerOutput::margin, "how far inside its bounds the command keeps (TrackingMarginInfo)")
      .def_ro("contact", &ControllerOutput::contact, "the contact model of the force prediction (ContactInfo)")
      .def_ro("predicted_force", &ControllerOutput::predicted_force, "the force the plan predicted at step Np (3,) [N]")
      .def_ro("tank", &ControllerOutput::tank, "the energy tank (EnergyTankInfo)")
      .def_ro("update_time_us", &ControllerOutput::update_time_us, "[µs]")
      .def(
          "log_row",
          [](const ControllerOutput& o) {
            Eigen::VectorXd row(logWidth(static_cast<int>(o.tau.size())));
            logRow(o, row);
            return row;
          },
          "every field as one flat float row; layout in ControllerOutput.log_layout(n)")
      .def_static(
          "log_layout",
          [](int joints) {
            nb::list out;
            for (const auto& f : logLayout(joints)) out.append(nb::make_tuple(f.name, f.width, f.unit, f.doc));
            return out;
          },
          "joints"_a,
          "[(name, width, unit, doc), ...], the columns of log_row in order for an arm of `joints` joints (-1: "
          "joint-space widths -1, for documentation)");
}

}  // namespace

void exposeController(nb::module_& m) {
  exposeStageParameters(m);
  exposeControllerIo(m);
  nb::class_<Controller>(m, "Controller", nb::dynamic_attr(),
                         "wrench → MPIC (or IC) → joint map → ADRC (or computed torque) → τ. Lifecycle: configure → "
                         "reset → update every parameters.period.")
      .def(nb::init<>())
      .def(nb::init<const RobotModel&, const ControllerParameters&>(), "model"_a, "params"_a)
      .def("configure", &Controller::configure, "model"_a, "params"_a)
      .def_prop_ro("configured", &Controller::configured)
      .def("reset", nb::overload_cast<double, const VectorJ&, const VectorJ&>(&Controller::reset), "t"_a, "q"_a, "qd"_a)
      .def("reset", nb::overload_cast<double, const VectorJ&, const VectorJ&, const VectorJ&>(&Controller::reset),
           "t"_a, "q"_a, "qd"_a, "tau_applied"_a)
      .def("update",
           nb::overload_cast<double, const VectorJ&, const VectorJ&, const Vector6d&, const ControllerReference&,
                             ControllerOutput&>(&Controller::update),
           "t"_a, "q"_a, "qd"_a, "wrench"_a, "reference"_a, "output"_a,
           "one real-time cycle into a preallocated output")
      .def("update",
           nb::overload_cast<double, const VectorJ&, const VectorJ&, const Vector6d&, const VectorJ&,
                             const ControllerReference&, ControllerOutput&>(&Controller::update),
           "t"_a, "q"_a, "qd"_a, "wrench"_a, "tau_measured"_a, "reference"_a, "output"_a,
           "one cycle with the link-side joint torques measured now (for wrench.source observer) [N m]")
      .def("set_impedance",
           nb::overload_cast<const ImpedanceParameters&, const Eigen::Matrix3d&, double>(&Controller::setImpedance),
           "impedance"_a, "R"_a, "ramp_time"_a = 0.0, "new gains reached over ramp_time [s], bump-free")
      .def("set_impedance", nb::overload_cast<const ImpedanceParameters&, double>(&Controller::setImpedance),
           "impedance"_a, "ramp_time"_a = 0.0)
      .def_prop_ro("current_constraints", &Controller::currentConstraints, "their values in the last update")
      .def("make_reference", &Controller::makeReference)
      .def("make_output", &Controller::makeOutput)
      .def_prop_ro("parameters", &Controller::parameters)
      .def_prop_ro("constraints", &Controller::constraints, "what the MPIC enforces: the user's + the reach sphere")
      .def_prop_ro("reset_excess", &Controller::resetExcess, "excess of the start over the bounds [m or m/s]")
      .def_prop_ro("faulted", &Controller::faulted)
      .def_prop_ro("fault_reason", &Controller::faultReason)
      .def_prop_ro("torque_limit", [](const Controller& c) { return c.torqueLimit(); })
      .def_prop_ro("period", &Controller::period, "the control period [s]")
      .def_prop_ro("horizon", &Controller::horizon)
      .def_prop_ro(
          "model", [](Controller& c) -> RobotModel& { return c.model(); }, nb::rv_policy::reference_internal,
          "the controller's own copy of the robot model")
      .def_prop_ro(
          "mpic", [](const Controller& c) { return c.cartesianMpic(); }, nb::rv_policy::reference_internal,
          "the MPIC of the Cartesian stage (None under the plain impedance laws), read-only: its last condensed QP "
          "(hessian, gradient, constraint_matrix, ...)");
}

}  // namespace mpic::python
