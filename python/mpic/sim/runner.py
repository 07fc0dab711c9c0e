"""Run one scenario with one Cartesian law on the MuJoCo plant: log every cycle, summarise."""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mpic._core import (
    CartesianLaw,
    Controller,
    ControllerOutput,
    ControllerStatus,
    JointMap,
    JointMapParameters,
    MpicError,
    Status,
)
from mpic.robots import EXAMPLE_ROBOTS, example_robot_data_dir, example_robot_urdf, load_robot
from mpic.sim.faults import FaultInjector
from mpic.sim.human import force_profile
from mpic.sim.plant import MujocoPlant
from mpic.sim.scenario import Scenario
from mpic.sim.trajectory import build_path

TOOL_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # tool z toward −z of the base
LOG_FIELDS = {  # name: (columns, unit, meaning) — written to log.npz and documented in README
    "t": (1, "s", "time"),
    "p_d": (3, "m", "reference TCP position, base frame"),
    "v_d": (3, "m/s", "reference TCP velocity"),
    "p_c": (3, "m", "commanded TCP position (MPIC / IC output)"),
    "v_c": (3, "m/s", "commanded TCP velocity"),
    "p": (3, "m", "actual TCP position (plant)"),
    "v": (3, "m/s", "actual TCP velocity (plant)"),
    "f_measured": (3, "N", "external force after the controller's sensor path, base frame"),
    "f_true": (3, "N", "true external force on the tool: human + surface"),
    "f_human": (3, "N", "the human's force"),
    "q": (6, "rad", "joint positions"),
    "qd": (6, "rad/s", "joint velocities"),
    "q_c": (6, "rad", "joint command (joint map output)"),
    "td_position": (6, "rad", "TD output R1"),
    "td_velocity": (6, "rad/s", "TD output R2"),
    "tau": (6, "N m", "applied torque"),
    "eso_disturbance_torque": (6, "N m", "ESO total-disturbance estimate as a torque, M̂ x̂3"),
    "true_disturbance_torque": (6, "N m", "what the controller's model misses: M̂ q̈ + Ĉq̇ + Ĝ − τ − Jᵀw"),
    "q_meas": (6, "rad", "joint positions as the controller read them (faults injected)"),
    "status": (1, "-", "ControllerStatus code"),
    "fault_reason": (1, "-", "FaultReason code (0 = none)"),
    "stale_cycles": (1, "-", "cycles since the oldest input was last accepted"),
    "joint_limited": (1, "-", "1 where the joint map met a joint limit"),
    "saturated": (1, "-", "1 where some joint torque was at its limit"),
    "mpic_status": (1, "-", "Status code of the Cartesian stage"),
    "iterations": (1, "-", "QP iterations"),
    "solve_time_us": (1, "µs", "MPIC update time"),
    "update_time_us": (1, "µs", "whole controller update time"),
}


@dataclass
class RunResult:
    scenario: Scenario
    law: str
    log: dict[str, np.ndarray]
    summary: dict

    def save(self, out: Path) -> Path:
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / "log.npz", **self.log)
        (out / "summary.json").write_text(json.dumps(self.summary, indent=2))
        return out


def _robot_path(spec) -> tuple[Path, list[Path]]:
    if spec.urdf in EXAMPLE_ROBOTS:
        return example_robot_urdf(spec.urdf), [example_robot_data_dir().parent]
    return Path(spec.urdf), [Path(p) for p in spec.package_dirs]


def _inverse_kinematics(robot, q_seed, p, R, Ts) -> np.ndarray:
    params = JointMapParameters()
    params.orientation.compliant = False
    params.correction_iterations = 10
    jm = JointMap(robot, params, Ts)
    jm.reset(np.asarray(q_seed, dtype=float))
    for _ in range(30):
        cmd = jm.update(p, np.zeros(3), R, np.zeros(3), np.zeros(3))
    if cmd.info.position_error > 1e-6 or cmd.info.orientation_error > 1e-6:
        raise MpicError(f"task.origin / task.path: start pose {p.round(4).tolist()} is out of reach from "
                        f"robot.q_seed (FK error {cmd.info.position_error:.2e} m)")
    return np.array(cmd.q)


def _bound_excess(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Per-sample largest excess over the bounds (N,); zero where inside."""
    with np.errstate(invalid="ignore"):
        ex = np.maximum(x - upper[None, :], lower[None, :] - x)
    ex = np.where(np.isfinite(ex), ex, -np.inf)
    return np.maximum(ex.max(axis=1), 0.0)


def _position_excess(constraints, p: np.ndarray) -> np.ndarray:
    """(N,) excess of each position over every position bound the controller enforces (axis bounds,
    half-spaces, the reach sphere) [m], 0 inside; the C++ ConstraintParameters.position_excess."""
    return np.array([constraints.position_excess(x) for x in p])


def run(scenario: Scenario, law: str, progress=None) -> RunResult:
    """Simulates `scenario` with the Cartesian `law` (mpic, impedance, clamped_impedance); ADRC (or the
    scenario's joint tracker) underneath in every case."""
    params = scenario.controller_parameters()
    params.cartesian_law = CartesianLaw.__members__[law]
    Ts = params.mpic.impedance.Ts
    urdf, package_dirs = _robot_path(scenario.robot)
    tool = scenario.plant.tool
    origin = np.asarray(scenario.task.origin, dtype=float)

    # The controller's model: same URDF, TCP at the rod tip, the tool as it believes it to be.
    robot = load_robot(str(urdf), scenario.robot.tool_frame)
    robot.set_tool_offset([0.0, 0.0, tool.length])
    me = scenario.model_error
    believed_mass = tool.mass * me.tool_mass_factor
    believed_com = np.asarray(tool.com) + np.asarray(me.tool_com_offset)
    robot.add_tool_payload(believed_mass, believed_com)

    # Reference in the base frame; the surface is the task plane z = origin_z.
    path = build_path(scenario.task.path)
    ref_s = path.sample(Ts, scenario.task.lead_in, scenario.task.tail)
    n = len(ref_s.t)
    if scenario.task.duration > 0:
        n = min(n, int(round(scenario.task.duration / Ts)) + 1)
    surface = scenario.plant.surface
    press = scenario.task.press_depth if surface.enabled else 0.0
    p_d = ref_s.p + origin + np.array([0.0, 0.0, -press])
    v_d, a_d = ref_s.v, ref_s.a
    Np = params.mpic.Np
    pad = lambda x: np.vstack([x, np.repeat(x[-1:], Np, axis=0)])  # noqa: E731
    P, V, A = (np.ascontiguousarray(pad(x).T) for x in (p_d, v_d, a_d))

    # Bounds, task frame → base frame (a translation).
    b = scenario.bounds
    pl, pu = np.asarray(b.position_lower) + origin, np.asarray(b.position_upper) + origin
    vl, vu = np.asarray(b.velocity_lower), np.asarray(b.velocity_upper)
    params.mpic.constraints.position_lower, params.mpic.constraints.position_upper = pl, pu
    params.mpic.constraints.velocity_lower, params.mpic.constraints.velocity_upper = vl, vu

    # Plant, with the tool's true mass, friction, rotor inertia, the surface at the task plane.
    scenario.plant.surface.height = float(origin[2])
    plant = MujocoPlant(urdf, scenario.robot.tool_frame, scenario.plant, package_dirs)
    start = ref_s.p[0] + origin
    q0 = _inverse_kinematics(robot, scenario.robot.q_seed, start, TOOL_DOWN, Ts)
    plant.reset(q0)

    # Tare: the sensor read at the start pose, arm held still, with the believed tool weight removed.
    tau_hold = plant.hold()
    R_s = plant.tcp()[1]
    if me.tare:
        raw = np.mean([plant.read_wrench() for _ in range(500)], axis=0)
        w_s = R_s.T @ (believed_mass * np.array([0.0, 0.0, -9.81]))
        params.wrench.bias = raw - np.concatenate([w_s, np.cross(believed_com, w_s)])
    params.wrench.tool_mass = believed_mass
    params.wrench.tool_com = believed_com

    controller = Controller(robot, params)
    plant.set_effort_limit(controller.torque_limit)
    controller.reset(0.0, plant.q.copy(), plant.qd.copy(), tau_hold)  # bumpless from the holding torque
    ref, out = controller.make_reference(), ControllerOutput()
    ref.R_d = TOOL_DOWN
    substeps = max(1, int(round(Ts / scenario.plant.timestep)))
    human = force_profile(scenario.human, ref_s.t[:n])

    layout = ControllerOutput.LOG_LAYOUT
    rows = np.zeros((n, sum(width for _, width in layout)))
    q_meas = np.zeros((n, 6))
    faults = FaultInjector(scenario.faults, ref_s.t[:n])
    q_log, qd_log, qdd_log = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
    p_log, v_log = np.zeros((n, 3)), np.zeros((n, 3))
    f_true = np.zeros((n, 3))
    data, model, tcp_site = plant.data, plant.model, plant.tcp_site
    qadr, dadr = plant._qadr, plant._dadr
    noise = plant.sensor_noise(n)  # drawn up front: the same samples whatever the loop costs
    update = getattr(Controller.update, "__wrapped__", Controller.update)  # skip the sequence conversion
    ref_p, ref_v, ref_a = ref.p_d, ref.v_d, ref.a_d  # views onto the C++ reference: filled in place
    pushing = np.any(human != 0.0, axis=1)
    wall = time.perf_counter()
    for k in range(n):
        q, qd = data.qpos[qadr], data.qvel[dadr]
        q_log[k], qd_log[k] = q, qd
        p_log[k] = data.site_xpos[tcp_site]
        v_log[k] = data.sensordata[6:9]
        ref_p[:], ref_v[:], ref_a[:] = P[:, k:k + Np], V[:, k:k + Np], A[:, k:k + Np]
        q_in, qd_in, w_in = faults.apply(k, q, qd, plant.read_wrench(noise[k]))
        q_meas[k] = q_in
        update(controller, k * Ts, q_in, qd_in, w_in, ref, out)
        rows[k] = out.log_row()
        if data.ncon:
            f_true[k] = plant.contact_force()
        if pushing[k] or (k and pushing[k - 1]):  # (the last one clears the push)
            plant.apply_human(human[k])
        data.ctrl[:] = out.tau
        mujoco.mj_step(model, data, substeps)
        qdd_log[k] = data.qacc[dadr]
        if progress is not None and k % 500 == 0:
            progress(k, n)
    wall = time.perf_counter() - wall
    f_true += human

    cols, i = {}, 0
    for name, width in layout:
        cols[name] = rows[:, i:i + width]
        i += width
    # What the controller's model misses, from the plant's motion (post hoc: not part of the timed loop).
    model = controller.model
    true_dist = np.zeros((n, 6))
    for k in range(n):
        q = q_log[k]
        w = np.concatenate([cols["f_ext"][k], cols["m_ext"][k]])
        true_dist[k] = (model.mass_matrix(q) @ qdd_log[k] + model.nonlinear_effects(q, qd_log[k])
                        - cols["tau"][k] - model.jacobian(q).T @ w)
    log = {
        "t": ref_s.t[:n], "p_d": p_d[:n], "v_d": v_d[:n], "p_c": cols["p_c"], "v_c": cols["v_c"], "p": p_log,
        "v": v_log, "f_measured": cols["f_ext"], "f_true": f_true, "f_human": human, "q": q_log, "qd": qd_log,
        "q_c": cols["q_c"], "td_position": cols["td_position"], "td_velocity": cols["td_velocity"],
        "tau": cols["tau"], "eso_disturbance_torque": cols["eso_disturbance_torque"],
        "true_disturbance_torque": true_dist, "q_meas": q_meas, "status": cols["status"][:, 0],
        "fault_reason": cols["fault_reason"][:, 0], "stale_cycles": cols["stale_cycles"][:, 0],
        "joint_limited": cols["joint_limited"][:, 0], "saturated": cols["saturated"][:, 0],
        "mpic_status": cols["mpic_status"][:, 0],
        "iterations": cols["iterations"][:, 0], "solve_time_us": cols["solve_time_us"][:, 0],
        "update_time_us": cols["update_time_us"][:, 0],
        "origin": origin, "position_lower": pl, "position_upper": pu, "velocity_lower": vl, "velocity_upper": vu,
        "speed_limit": np.float64(params.mpic.constraints.speed_limit),
        "position_excess_c": _position_excess(controller.constraints, cols["p_c"]),
        "position_excess_tcp": _position_excess(controller.constraints, p_log),
        "q_lower": np.asarray(robot.position_lower), "q_upper": np.asarray(robot.position_upper),
    }
    summary = summarise(log, law, scenario, wall)
    return RunResult(scenario, law, log, summary)


def summarise(log: dict, law: str, scenario: Scenario, wall: float) -> dict:
    t = log["t"]
    mm = 1000.0
    e_ref = np.abs(log["p"] - log["p_d"]).mean(axis=0) * mm
    e_cmd = np.abs(log["p"] - log["p_c"]).mean(axis=0) * mm
    joint_rmse = np.sqrt(((log["q"] - log["q_c"]) ** 2).mean(axis=0))
    pl, pu, vl, vu = log["position_lower"], log["position_upper"], log["velocity_lower"], log["velocity_upper"]
    solve = log["solve_time_us"]
    status = log["mpic_status"].astype(int)
    solved = {int(Status.solved.value), int(Status.solved_unconstrained.value), int(Status.solved_soft.value)}
    qp_not_solved = int(sum(1 for s in status if s not in solved)) if law == "mpic" else 0
    ctrl_status = log["status"].astype(int)
    return {
        "scenario": scenario.name,
        "law": law,
        "duration_s": float(t[-1] + (t[1] - t[0] if len(t) > 1 else 0.0)),
        "cycles": len(t),
        "mean_abs_tracking_error_mm": dict(zip("xyz", e_ref.round(5).tolist(), strict=True)),
        "mean_abs_command_error_mm": dict(zip("xyz", e_cmd.round(5).tolist(), strict=True)),
        "joint_rmse_rad": {f"J{i + 1}": float(f"{v:.4e}") for i, v in enumerate(joint_rmse)},
        "max_commanded_bound_excess_m": float(_bound_excess(log["p_c"], pl, pu).max()),
        "max_tcp_bound_excess_m": float(_bound_excess(log["p"], pl, pu).max()),
        "max_speed_excess_mps": float(_bound_excess(log["v_c"], vl, vu).max()),
        "max_tcp_speed_excess_mps": float(_bound_excess(log["v"], vl, vu).max()),
        "solve_time_us": {"median": float(np.median(solve)), "p99": float(np.percentile(solve, 99)),
                          "max": float(solve.max())},
        "controller_update_time_us": {"median": float(np.median(log["update_time_us"])),
                                      "p99": float(np.percentile(log["update_time_us"], 99)),
                                      "max": float(log["update_time_us"].max())},
        "qp_not_solved": qp_not_solved,
        **_safety_summary(log),
        "invalid_input_cycles": int((ctrl_status == int(ControllerStatus.invalid_input.value)).sum()),
        "torque_saturated_cycles": int((ctrl_status == int(ControllerStatus.torque_saturated.value)).sum()),
        "realtime_factor": float((t[-1] if len(t) else 0.0) / wall) if wall > 0 else math.inf,
        "wall_time_s": float(wall),
    }


def _safety_summary(log: dict) -> dict:
    """What the arm and the command did against the safety limits (measured on the plant and the command)."""
    t, status = log["t"], log["status"].astype(int)
    v_c, v = np.linalg.norm(log["v_c"], axis=1), np.linalg.norm(log["v"], axis=1)
    fault = status == int(ControllerStatus.fault.value)
    q, lo, hi = log["q"], log["q_lower"], log["q_upper"]
    joint_excess = float(np.maximum(np.maximum(q - hi[None, :], lo[None, :] - q), 0.0).max()) if len(q) else 0.0
    ex = log["position_excess_c"]
    start = float(ex[0]) if len(ex) else 0.0
    # A start outside the bounds is allowed; the command may then only come closer (running minimum).
    growth = float((ex - np.minimum.accumulate(ex)).max()) if len(ex) else 0.0
    return {
        "speed_limit_mps": float(log["speed_limit"]),
        "max_commanded_speed_mps": float(v_c.max()) if len(v_c) else 0.0,
        "max_tcp_speed_mps": float(v.max()) if len(v) else 0.0,
        "start_position_excess_m": start,
        "commanded_excess_growth_m": growth,
        "max_commanded_position_excess_m": float(ex.max()) if len(ex) else 0.0,
        "max_tcp_position_excess_m": float(log["position_excess_tcp"].max()) if len(ex) else 0.0,
        "max_joint_limit_excess_rad": joint_excess,
        "nonfinite_torque_cycles": int((~np.isfinite(log["tau"])).any(axis=1).sum()),
        "fault_cycles": int(fault.sum()),
        "first_fault_s": float(t[np.argmax(fault)]) if fault.any() else None,
        "fault_reason": int(log["fault_reason"][np.argmax(fault)]) if fault.any() else 0,
        "recovering_cycles": int((status == int(ControllerStatus.recovering.value)).sum()),
        "joint_limited_cycles": int(log["joint_limited"].sum()),
    }
