// The controller's log: one table of (name, accessor, unit, doc) rows that gives the flat per-cycle row
// (logRow), its layout (logLayout: name, width, unit, doc) and, through the bindings, the Python decoding
// and the docs' log reference. Names are the ControllerOutput's own.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "mpic/controller.hpp"

namespace mpic {

#define MPIC_LOG_FIELDS(F)                                                                                      \
  F(tau, o.tau, "N m", "applied joint torque, within the limits")                                               \
  F(p_c, o.cartesian.p, "m", "commanded TCP position (MPIC / IC output), base frame")                           \
  F(v_c, o.cartesian.v, "m/s", "commanded TCP velocity")                                                        \
  F(a_c, o.cartesian.a, "m/s²", "commanded TCP acceleration")                                                   \
  F(q_c, o.joint.q, "rad", "joint command (joint map output)")                                                  \
  F(qd_c, o.joint.qd, "rad/s", "joint velocity command")                                                        \
  F(td_position, o.tracker.td_position, "rad", "TD output R1")                                                  \
  F(td_velocity, o.tracker.td_velocity, "rad/s", "TD output R2")                                                \
  F(eso_position, o.tracker.eso_position, "rad", "ESO estimate x̂1")                                             \
  F(eso_disturbance, o.tracker.eso_disturbance, "rad/s²", "ESO total disturbance x̂3")                           \
  F(eso_disturbance_torque, o.tracker.eso_disturbance_torque, "N m", "ESO disturbance as a torque, M̂ x̂3")       \
  F(tau_unsaturated, o.tracker.tau_unsaturated, "N m", "the tracker's torque before saturation")                \
  F(f_ext, o.f_ext, "N", "measured force after the sensor path, base frame, at the TCP")                        \
  F(m_ext, o.m_ext, "N m", "measured moment after the sensor path, about the TCP")                              \
  F(tcp_position, o.tcp_position, "m", "the TCP as the controller computes it, FK(q)")                          \
  F(status, o.status, "-", "ControllerStatus code")                                                             \
  F(mpic_status, o.mpic_status, "-", "Status code of the Cartesian stage")                                      \
  F(iterations, o.mpic_info.iterations, "-", "QP iterations")                                                   \
  F(solve_time_us, o.mpic_info.solve_time_us, "µs", "MPIC update time")                                         \
  F(update_time_us, o.update_time_us, "µs", "whole controller update time")                                     \
  F(manipulability, o.joint.info.manipulability, "m³", "|det J(q_c)| (√det J Jᵀ for n > 6)")                    \
  F(damping, o.joint.info.damping, "m", "DLS damping applied")                                                  \
  F(joint_map_error, o.joint.info.position_error, "m", "‖p_c − FK_p(q_c)‖ after the correction")                \
  F(posture_error, o.joint.info.posture_error, "rad", "‖q_c − q_rest‖ of the null-space posture (n > 6)")       \
  F(nullspace_speed, o.joint.info.nullspace_speed, "rad/s", "joint speed the posture task adds (n > 6)")        \
  F(rejected_inputs, o.rejected_inputs, "-", "InputFlag bits of the inputs rejected this cycle")                \
  F(saturated, o.tracker.saturated, "-", "1 where some joint torque was at its limit")                          \
  F(command_excess, o.mpic_info.command_excess, "m or m/s", "the command's excess over its bounds")             \
  F(fault_reason, o.fault_reason, "-", "FaultReason code (0 = none)")                                           \
  F(stale_cycles, o.stale_cycles, "-", "cycles since the oldest input was last accepted")                       \
  F(joint_limited, o.joint.info.limited, "-", "1 where the joint map met a joint limit")                        \
  F(applied_speed_limit, o.speed_limit, "m/s", "the command's speed limit this cycle, every source")            \
  F(pfl_speed_limit, o.pfl_speed_limit, "m/s", "v_max of power and force limiting (inf: off)")                  \
  F(effective_mass, o.effective_mass, "kg", "m_R of the arm along the PFL direction (or the worst one)")        \
  F(separation, o.separation, "m", "smallest TCP distance to a tracked person (inf: none)")                     \
  F(ssm_speed_limit, o.ssm_speed_limit, "m/s", "the speed limit of separation monitoring (inf: off)")           \
  F(margin_position, o.margin.position, "m", "each axis' position bounds tightened by this (margin)")           \
  F(margin_halfspace, o.margin.halfspace, "m", "the largest tightening of a position half-space")               \
  F(margin_velocity, o.margin.velocity, "m/s", "each axis' velocity bounds tightened by this")                  \
  F(margin_speed, o.margin.speed, "m/s", "the speed limit lowered by this")                                     \
  F(margin_dropped, o.mpic_info.margin_dropped, "-", "1 where the margins left no plan and were dropped")       \
  F(contact_stiffness, o.contact.stiffness, "N/m", "the contact's stiffness the MPIC predicted with (0: none)") \
  F(contact_damping, o.contact.damping, "N s/m", "the contact's damping the MPIC predicted with")               \
  F(contact_estimate, o.contact.estimate, "N/m", "the least squares' stiffness of the contact, trusted or not") \
  F(predicted_force, o.predicted_force, "N", "the force the MPIC's plan predicted at step Np")                  \
  F(tank_level, o.tank.level, "J", "the energy tank's level T (tank: off: 0)")                                  \
  F(tank_storage, o.tank.storage, "J", "the impedance's storage H against the reference it follows")            \
  F(tank_port_work, o.tank.port_work, "J", "the environment's work on the arm since reset (tank's count)")      \
  F(tank_ramp_delay, o.tank.ramp_delay, "s", "how much longer the impedance ramps took, since reset")           \
  F(tank_reference_delay, o.tank.reference_delay, "s", "how long the reference waited, since reset")            \
  F(tank_forced, o.tank.forced, "J", "what drained the tank below its minimum since reset")                     \
  F(tank_ramp_pace, o.tank.ramp_pace, "-", "the share of its step the impedance ramp took")                     \
  F(tank_reference_pace, o.tank.reference_pace, "-", "the share of its step the reference took, slowest axis")  \
  F(tank_reference_lag, o.tank.reference_lag, "m", "how far the reference followed is behind the one given")    \
  F(tank_hold_rejection, o.tank.hold_rejection, "-", "share of the push the fault hold's observer cancels")

struct LogField {
  const char* name;
  int width;  //!< columns in the row (-1: one per joint, in logLayout(-1))
  const char* unit;
  const char* doc;
};

/// The columns of logRow for an arm of `joints` joints, in order (joint-space fields are `joints` wide; with
/// joints = -1, the width of those is -1: "n", for documentation). Configuration time.
std::vector<LogField> logLayout(int joints);
/// Sum of the widths.
int logWidth(int joints);
/// Every field of `o` into `row` (size logWidth(n) for the n of `o`'s arm); allocation-free.
void logRow(const ControllerOutput& o, Eigen::Ref<Eigen::VectorXd> row);

}  // namespace mpic
