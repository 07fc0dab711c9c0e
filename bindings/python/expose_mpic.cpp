#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>

#include <mpic/mpic.hpp>

#include "expose.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mpic::python {

namespace {

/// The MPIC's per-cycle input, its diagnostics and its output.
void exposeMpicIo(nb::module_& m) {
  nb::class_<ConstraintValues>(m, "ConstraintValues",
                               "This cycle's values of the configured constraint rows: empty fields keep the "
                               "configured ones; 1 column applies to every step, Np columns are a preview.")
      .def(nb::init<>())
      .def_rw("position_lower", &ConstraintValues::position_lower, "(3, 1 or Np) [m]")
      .def_rw("position_upper", &ConstraintValues::position_upper, "(3, 1 or Np) [m]")
      .def_rw("velocity_lower", &ConstraintValues::velocity_lower, "(3, 1 or Np) [m/s]")
      .def_rw("velocity_upper", &ConstraintValues::velocity_upper, "(3, 1 or Np) [m/s]")
      .def_rw("halfspace_normals", &ConstraintValues::halfspace_normals, "(3, halfspaces)")
      .def_rw("halfspace_offsets", &ConstraintValues::halfspace_offsets, "(halfspaces, 1 or Np) [m · |n|]")
      .def_rw("velocity_halfspace_normals", &ConstraintValues::velocity_halfspace_normals, "(3, velocity_halfspaces)")
      .def_rw("velocity_halfspace_offsets", &ConstraintValues::velocity_halfspace_offsets,
              "(velocity_halfspaces, 1 or Np) [m/s · |n|]")
      .def("assign", &ConstraintValues::assign, "constraints"_a, "columns"_a = 1,
           "size every field for these constraints and fill it with their values")
      .def("clear", &ConstraintValues::clear, "empty every field: the configured values apply");

  nb::class_<RowMargins>(m, "RowMargins",
                         "How far inside its levels the plan keeps each row at steps 1…Np (constraint tightening); "
                         "empty fields: none; 1 column applies to every step, Np columns step by step.")
      .def(nb::init<>())
      .def_rw("position", &RowMargins::position, "(3, 1 or Np): both levels of each axis [m]")
      .def_rw("halfspaces", &RowMargins::halfspaces, "(halfspaces, 1 or Np): along the unit normal [m]")
      .def_rw("velocity", &RowMargins::velocity, "(3, 1 or Np) [m/s]")
      .def_rw("velocity_halfspaces", &RowMargins::velocity_halfspaces, "(velocity_halfspaces, 1 or Np) [m/s]")
      .def("assign", &RowMargins::assign, "constraints"_a, "columns"_a = 1, "size every field, all zero")
      .def("clear", &RowMargins::clear, "empty every field: no margin");

  nb::class_<EnvironmentModel>(m, "EnvironmentModel",
                               "The contact's spring and damper per axis in the force prediction (zero: f_ext held).")
      .def(nb::init<>())
      .def_rw("stiffness", &EnvironmentModel::stiffness, "K_e per axis (3,) [N/m]")
      .def_rw("damping", &EnvironmentModel::damping, "D_e per axis (3,) [N s/m]");

  nb::class_<MpicInput>(m, "MpicInput", "One cycle's input; column k of each reference is prediction step k.")
      .def(nb::init<int>(), "Np"_a = kDefaultHorizon)
      .def_rw("f_ext", &MpicInput::f_ext, "external force, base frame (3,) [N]")
      .def_rw("p_d", &MpicInput::p_d, "reference position (3, Np) [m]")
      .def_rw("v_d", &MpicInput::v_d, "reference velocity (3, Np) [m/s]")
      .def_rw("a_d", &MpicInput::a_d, "reference acceleration (3, Np) [m/s²]")
      .def_rw("speed_limit", &MpicInput::speed_limit,
              "this cycle's speed limit if below constraints.speed_limit, reached within the acceleration limit; "
              "inf: the configured one [m/s]")
      .def_rw("limits", &MpicInput::limits, "this cycle's bound levels and half-spaces (ConstraintValues)")
      .def_rw("margins", &MpicInput::margins, "how far inside them the plan keeps (RowMargins; empty: none)")
      .def_rw("environment", &MpicInput::environment, "the contact model of the force prediction (EnvironmentModel)")
      .def("hold_reference", &MpicInput::holdReference, "p"_a, "v"_a, "a"_a);

  nb::class_<SolverInfo>(m, "SolverInfo", "Diagnostics of one update.")
      .def_ro("iterations", &SolverInfo::iterations)
      .def_ro("work", &SolverInfo::work, "multiply-adds the dual's coupled and soft solves counted (solver.work_rate)")
      .def_ro("solve_time_us", &SolverInfo::solve_time_us, "wall time of the update [µs]")
      .def_ro("over_time", &SolverInfo::over_time,
              "the update took longer than solver.time_budget_us (its command sent late)")
      .def_ro("solver_skipped", &SolverInfo::solver_skipped)
      .def_ro("used_soft", &SolverInfo::used_soft)
      .def_ro("soft_interior_point", &SolverInfo::soft_interior_point,
              "the soft problem was solved by the structured interior point (solver.soft_interior_point)")
      .def_ro("margin_dropped", &SolverInfo::margin_dropped,
              "the input's margins left the hard problem infeasible: dropped, and solved again without")
      .def_ro("split_axes", &SolverInfo::split_axes, "solved as one QP per axis (solver.split_axes)")
      .def_ro("interior_point_axes", &SolverInfo::interior_point_axes,
              "axes of the split solved by the structured interior point (solver.interior_point_horizon)")
      .def_ro("active_constraints", &SolverInfo::active_constraints)
      .def_ro("command_excess", &SolverInfo::command_excess, "largest bound excess of the command [m or m/s]")
      .def_ro("plan_excess", &SolverInfo::plan_excess, "largest bound excess over steps 1…Np")
      .def_ro("residual_norm", &SolverInfo::residual_norm, "‖r‖ of the applied plan [m/s²]");

  nb::class_<MpicOutput>(m, "MpicOutput", "Command, status, diagnostics and the predicted plan.")
      .def(nb::init<int>(), "Np"_a = kDefaultHorizon)
      .def_ro("command", &MpicOutput::command)
      .def_ro("status", &MpicOutput::status)
      .def_ro("info", &MpicOutput::info)
      .def_ro("planned_p", &MpicOutput::planned_p, "p_c at steps 1…Np (3, Np) [m]")
      .def_ro("planned_v", &MpicOutput::planned_v, "v_c at steps 1…Np (3, Np) [m/s]")
      .def_ro("planned_a", &MpicOutput::planned_a, "a_c at steps 0…Np-1 (3, Np) [m/s²]")
      .def_ro("planned_f", &MpicOutput::planned_f, "predicted force at steps 1…Np (3, Np) [N]");
}

}  // namespace

void exposeMpic(nb::module_& m) {
  exposeMpicIo(m);
  nb::class_<Mpic>(m, "Mpic",
                   "Model predictive impedance controller: condensed QP in Δu over Np steps with hard bounds on "
                   "the predicted command (Wang et al. 2025, Sec. 3).")
      .def(nb::init<const MpicParameters&, double>(), "params"_a, "period"_a = kDefaultPeriod)
      .def_prop_ro("period", &Mpic::period, "the control period [s]")
      .def("reset", &Mpic::reset, "p_c"_a, "v_c"_a = Eigen::Vector3d::Zero(), "a_prev"_a = Eigen::Vector3d::Zero(),
           "start from a commanded state, normally the measured TCP; returns its excess over the bounds (0 inside)")
      .def("update", &Mpic::update, "input"_a, "output"_a, "one real-time cycle into a preallocated output")
      .def("correct", &Mpic::correct, "p_c"_a, "v_c"_a, "replace the commanded state (joint-layer feedback)")
      .def("brake", &Mpic::brake, "output"_a, "limits"_a.none() = nb::none(),
           "one cycle of the controlled stop within the acceleration limit (limits: this cycle's values)")
      .def("set_impedance",
           nb::overload_cast<const ImpedanceParameters&, const Eigen::Matrix3d&, double>(&Mpic::setImpedance),
           "impedance"_a, "R"_a, "ramp_time"_a = 0.0,
           "new M, D, K and R reached linearly over ramp_time [s] without a jump in the command")
      .def("set_impedance", nb::overload_cast<const ImpedanceParameters&, double>(&Mpic::setImpedance), "impedance"_a,
           "ramp_time"_a = 0.0)
      .def("constraints_at", &Mpic::constraintsAt, "k"_a, "the levels and half-spaces of step k = 1…Np, last update")
      .def_prop_ro("parameters", &Mpic::parameters)
      .def_prop_ro("command", &Mpic::command)
      .def_prop_ro("horizon", &Mpic::horizon)
      .def("make_input", &Mpic::makeInput)
      .def("make_output", &Mpic::makeOutput)
      .def_prop_ro("hessian", &Mpic::hessian, "H of ½ Δuᵀ H Δu + gᵀ Δu (3Np, 3Np)")
      .def_prop_ro("gradient", &Mpic::gradient, "g of the last update (3Np,)")
      .def_prop_ro("constraint_matrix", &Mpic::constraintMatrix, "A, unit rows (m, 3Np)")
      .def_prop_ro("constraint_lower", &Mpic::constraintLower, "(m,)")
      .def_prop_ro("constraint_upper", &Mpic::constraintUpper, "(m,)")
      .def_prop_ro("residual_matrix", &Mpic::residualMatrix, "T of r = T Δu + r0 (3Np, 3Np)")
      .def_prop_ro("residual_offset", &Mpic::residualOffset, "r0 of the last update (3Np,)")
      .def_prop_ro("soft_hessian", &Mpic::softHessian, "Hs of the soft problem, z = [Δu; s] (3Np + slacks, same)")
      .def_prop_ro("soft_gradient", &Mpic::softGradient, "gs of the soft problem's last solve")
      .def_prop_ro("soft_constraint_matrix", &Mpic::softConstraintMatrix, "As of the soft problem")
      .def_prop_ro("soft_lower", &Mpic::softLower, "lower bounds on z (slacks >= 0)")
      .def_prop_ro("soft_upper", &Mpic::softUpper, "upper bounds on z")
      .def_prop_ro("soft_constraint_lower", &Mpic::softConstraintLower, "lower bounds of As z, last soft solve")
      .def_prop_ro("soft_constraint_upper", &Mpic::softConstraintUpper, "upper bounds of As z, last soft solve");
}

}  // namespace mpic::python
