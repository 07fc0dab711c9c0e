"""The log of a run (log.npz): its columns and their meaning, and the decoding of the loop's rows into them with the
plant's truth and what the controller's model misses."""

from __future__ import annotations

import copy
import math

import numpy as np

from mpic._core import ControllerOutput
from mpic.api import Controller
from mpic.sim.loop import Trace
from mpic.sim.scenario import Scenario
from mpic.sim.setup import Reference, impedance_targets

# What log.npz holds per cycle besides the controller's own columns (ControllerOutput.log_layout(n), under their
# C++ names): the plant's truth, the reference and what the controller was fed. name: (columns, unit, meaning).
PLANT_LOG_FIELDS = {
    "t": (1, "s", "time"),
    "p_d": (3, "m", "reference TCP position, base frame"),
    "v_d": (3, "m/s", "reference TCP velocity"),
    "p": (3, "m", "actual TCP position (plant)"),
    "v": (3, "m/s", "actual TCP velocity (plant)"),
    "f_true": (3, "N", "true external force on the tool: human + surface"),
    "f_human": (3, "N", "the human's force"),
    "q": ("n", "rad", "joint positions (plant), one column per joint"),
    "qd": ("n", "rad/s", "joint velocities (plant)"),
    "q_meas": ("n", "rad", "joint positions as the controller read them (faults injected)"),
    "true_disturbance_torque": ("n", "N m", "what the controller's model misses: M̂ q̈ + Ĉq̇ + Ĝ − τ − Jᵀw"),
    "position_excess_c": (1, "m", "p_c's excess over every position bound the controller enforces"),
    "position_excess_tcp": (1, "m", "the TCP's excess over the same bounds"),
    "wall_level": ("1 per wall", "m", "each moving wall's level the command had to keep (step 1), base frame"),
    "human_points": ("3 per person", "m", "each tracked person's point, base frame (3 columns per person)"),
    "stiffness": (3, "N/m", "the stiffness K the impedance changes schedule (reached at the end of each ramp)"),
    "port_work": (1, "J", "the person's work on the arm since the start, ∫ F_hᵀ v dt (scripted force, plant TCP)"),
}
# Per run, not per cycle.
RUN_LOG_FIELDS = {
    "origin": (3, "m", "task-frame origin, base frame"),
    "position_lower": (3, "m", "the bounds enforced, base frame (controller.mpic.constraints)"),
    "position_upper": (3, "m", ""),
    "velocity_lower": (3, "m/s", ""),
    "velocity_upper": (3, "m/s", ""),
    "speed_limit": (1, "m/s", "the commanded-speed limit"),
    "force_limit": (3, "N", "the contact-force limit on the MPIC's predicted force (controller.mpic.constraints)"),
    "horizon": (1, "-", "the MPIC's prediction horizon Np"),
    "pfl_direction": (3, "-", "controller.pfl.direction (0: every direction)"),
    "arm_energy_0": (1, "J", "E(0): the arm's kinetic energy and the impedance's storage H at the start"),
    "tank_initial": (1, "J", "T(0): controller.tank.initial (also where the tank is off: the same port bound)"),
    "q_lower": ("n", "rad", "URDF joint position limits"),
    "q_upper": ("n", "rad", ""),
}
CONTROLLER_LOG_FIELDS = {name: (width if width >= 0 else "n", unit, doc)
                         for name, width, unit, doc in ControllerOutput.log_layout(-1)}
LOG_FIELDS = {**PLANT_LOG_FIELDS, **CONTROLLER_LOG_FIELDS}


def _position_excess(constraints, p: np.ndarray) -> np.ndarray:
    """(N,) excess of each position over every position bound the controller enforces (axis bounds,
    half-spaces, the reach sphere) [m], 0 inside; the C++ ConstraintParameters.position_excess."""
    return np.array([constraints.position_excess(x) for x in p])


def _stiffness_schedule(scenario: Scenario, params, t: np.ndarray) -> np.ndarray:
    """(N, 3) K over time as the scenario's impedance changes set it (linear over each ramp)."""
    K = np.tile(np.asarray(params.mpic.impedance.K, dtype=float), (len(t), 1))
    current = K[0].copy()
    for ch, imp in impedance_targets(scenario, params):
        target = np.asarray(imp.K, dtype=float)
        s = np.clip((t - ch.time) / ch.ramp, 0.0, 1.0) if ch.ramp > 0 else (t >= ch.time).astype(float)
        K = np.where((t >= ch.time)[:, None], current + s[:, None] * (target - current), K)
        current = target
    return K


def _moving_excess(controller, scenario: Scenario, p: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """As _position_excess, with each moving wall's axis held to its level of that cycle (`levels`, (N, walls))."""
    if not scenario.walls:
        return _position_excess(controller.constraints, p)
    static = copy.copy(controller.constraints)
    for w in scenario.walls:
        vec = np.asarray(getattr(static, w.bound), dtype=float).copy()
        vec[w.axis] = math.inf if w.bound.endswith("upper") else -math.inf
        setattr(static, w.bound, vec)
    excess = _position_excess(static, p)
    for j, w in enumerate(scenario.walls):
        gap = p[:, w.axis] - levels[:, j] if w.bound.endswith("upper") else levels[:, j] - p[:, w.axis]
        excess = np.maximum(excess, gap)
    return np.maximum(excess, 0.0)


def decode(trace: Trace, controller: Controller, scenario: Scenario, ref: Reference) -> dict[str, np.ndarray]:
    """log.npz: every controller column under its C++ name, the plant's truth, the bounds enforced."""
    log: dict[str, np.ndarray] = {}
    i = 0
    for name, width, _, _ in ControllerOutput.log_layout(controller.model.dof):
        log[name] = trace.rows[:, i] if width == 1 else trace.rows[:, i:i + width]
        i += width
    # What the controller's model misses, from the plant's motion (post hoc: not part of the timed loop).
    model = controller.model
    true_dist = np.zeros_like(trace.q)
    robot_gravity = controller.parameters.robot_adds_gravity  # τ logged as sent: the robot adds g(q) to it
    for k in range(len(trace.q)):
        q = trace.q[k]
        w = np.concatenate([log["f_ext"][k], log["m_ext"][k]])
        tau = log["tau"][k] + model.gravity(q) if robot_gravity else log["tau"][k]
        true_dist[k] = (model.mass_matrix(q) @ trace.qdd[k] + model.nonlinear_effects(q, trace.qd[k])
                        - tau - model.jacobian(q).T @ w)
    c = controller.parameters.mpic.constraints
    log.update({
        "t": ref.t, "p_d": ref.p, "v_d": ref.v, "p": trace.p, "v": trace.v, "f_true": trace.f_true,
        "f_human": trace.human, "q": trace.q, "qd": trace.qd, "q_meas": trace.q_meas,
        "true_disturbance_torque": true_dist,
        "position_excess_c": _moving_excess(controller, scenario, log["p_c"], trace.wall_levels),
        "position_excess_tcp": _moving_excess(controller, scenario, trace.p, trace.wall_now),
        "wall_level": trace.wall_levels, "human_points": trace.human_points,
        "origin": np.asarray(scenario.task.origin, dtype=float),
        "position_lower": np.asarray(c.position_lower), "position_upper": np.asarray(c.position_upper),
        "velocity_lower": np.asarray(c.velocity_lower), "velocity_upper": np.asarray(c.velocity_upper),
        "speed_limit": np.float64(c.speed_limit), "force_limit": np.asarray(c.force_limit),
        "horizon": np.int64(controller.parameters.mpic.Np),
        "pfl_direction": np.asarray(controller.parameters.pfl.direction, dtype=float),
        "stiffness": _stiffness_schedule(scenario, controller.parameters, ref.t),
        "q_lower": np.asarray(model.position_lower), "q_upper": np.asarray(model.position_upper),
        "port_work": _port_work(trace.human, trace.p),
        "arm_energy_0": np.float64(_start_energy(controller, log, trace, ref)),
        "tank_initial": np.float64(controller.parameters.tank.initial),
    })
    return log


def _port_work(force: np.ndarray, p: np.ndarray) -> np.ndarray:
    """∫ F_hᵀ v dt at each cycle: the force is held over each period while the TCP moves from p[k] to p[k+1]."""
    if len(p) == 0:
        return np.zeros(0)
    return np.concatenate([[0.0], np.cumsum((force[:-1] * np.diff(p, axis=0)).sum(axis=1))])


def _start_energy(controller: Controller, log: dict, trace: Trace, ref: Reference) -> float:
    """E(0) of the port inequality: ½ q̇ᵀ M(q) q̇ of the arm and ½ ṽᵀ M ṽ + ½ x̃ᵀ K x̃ of the impedance (the configured
    gains, the command against the reference) at the first cycle."""
    if len(trace.q) == 0:
        return 0.0
    qd = trace.qd[0]
    kinetic = 0.5 * float(qd @ controller.model.mass_matrix(trace.q[0]) @ qd)
    imp = controller.parameters.mpic.impedance
    x, v = log["p_c"][0] - ref.p[0], log["v_c"][0] - ref.v[0]
    return kinetic + 0.5 * float(v ** 2 @ np.asarray(imp.M) + x ** 2 @ np.asarray(imp.K))
