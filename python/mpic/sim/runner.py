"""Run one scenario with one Cartesian law on the MuJoCo plant: log every cycle, summarise."""

from __future__ import annotations

import copy
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mpic._core import (
    CartesianLaw,
    ControllerOutput,
    ControllerStatus,
    JointMap,
    JointMapParameters,
    MpicError,
    RobotModel,
    Status,
)
from mpic.api import Controller
from mpic.robots import EXAMPLE_ROBOTS, example_robot_data_dir, example_robot_urdf, load_robot
from mpic.sim.faults import FaultInjector
from mpic.sim.human import force_profile
from mpic.sim.plant import MujocoPlant
from mpic.sim.scenario import Scenario
from mpic.sim.trajectory import build_path

TOOL_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # tool z toward −z of the base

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
}
# Per run, not per cycle.
RUN_LOG_FIELDS = {
    "origin": (3, "m", "task-frame origin, base frame"),
    "position_lower": (3, "m", "the bounds enforced, base frame (controller.mpic.constraints)"),
    "position_upper": (3, "m", ""),
    "velocity_lower": (3, "m/s", ""),
    "velocity_upper": (3, "m/s", ""),
    "speed_limit": (1, "m/s", "the commanded-speed limit"),
    "pfl_direction": (3, "-", "controller.pfl.direction (0: every direction)"),
    "q_lower": ("n", "rad", "URDF joint position limits"),
    "q_upper": ("n", "rad", ""),
}
CONTROLLER_LOG_FIELDS = {name: (width if width >= 0 else "n", unit, doc)
                         for name, width, unit, doc in ControllerOutput.log_layout(-1)}
LOG_FIELDS = {**PLANT_LOG_FIELDS, **CONTROLLER_LOG_FIELDS}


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


def _inverse_kinematics(robot, q_seed, p, R, period) -> np.ndarray:
    params = JointMapParameters()
    params.orientation.compliant = False
    params.correction_iterations = 10
    jm = JointMap(robot, params, period)
    jm.set_limits(robot.position_lower, robot.position_upper, np.full(robot.dof, 1e3))  # a pose the arm can take
    jm.reset(np.asarray(q_seed, dtype=float))
    for _ in range(30):
        cmd = jm.update(p, np.zeros(3), R, np.zeros(3), np.zeros(3))
    if cmd.info.position_error > 1e-6 or cmd.info.orientation_error > 1e-6:
        raise MpicError(f"task.origin / task.path: start pose {p.round(4).tolist()} is out of reach from "
                        f"robot.q_seed (FK error {cmd.info.position_error:.2e} m)")
    return np.array(cmd.q)


def _position_excess(constraints, p: np.ndarray) -> np.ndarray:
    """(N,) excess of each position over every position bound the controller enforces (axis bounds,
    half-spaces, the reach sphere) [m], 0 inside; the C++ ConstraintParameters.position_excess."""
    return np.array([constraints.position_excess(x) for x in p])


def impedance_targets(scenario: Scenario, params) -> list:
    """(change, the impedance it sets) for each of the scenario's impedance changes in time order: a field a change
    leaves out keeps the previous change's value (or the configured one)."""
    out = []
    imp = copy.copy(params.mpic.impedance)
    for ch in sorted(scenario.impedance_changes, key=lambda c: c.time):
        imp = copy.copy(imp)
        for name in ("M", "D", "K"):
            if getattr(ch, name) is not None:
                setattr(imp, name, np.asarray(getattr(ch, name), dtype=float))
        out.append((ch, imp))
    return out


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


@dataclass
class Reference:
    """The scenario's reference in the base frame, sampled every period, padded by a horizon at the end."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    P: np.ndarray  # (3, n + Np) columns for the horizon window
    V: np.ndarray
    A: np.ndarray
    start: np.ndarray  # the start pose: the path's first point at the task plane, not pressed into it [m]


def build_reference(scenario: Scenario, period: float, horizon: int) -> Reference:
    path = build_path(scenario.task.path)
    ref = path.sample(period, scenario.task.lead_in, scenario.task.tail)
    n = len(ref.t)
    if scenario.task.duration > 0:
        n = min(n, int(round(scenario.task.duration / period)) + 1)
    press = scenario.task.press_depth if scenario.plant.surface.enabled else 0.0
    on_plane = ref.p[:n] + np.asarray(scenario.task.origin, dtype=float)
    p = on_plane + np.array([0.0, 0.0, -press])
    v, a = ref.v[:n], ref.a[:n]
    pad = lambda x: np.vstack([x, np.repeat(x[-1:], horizon, axis=0)])  # noqa: E731
    P, V, A = (np.ascontiguousarray(pad(x).T) for x in (p, v, a))
    return Reference(ref.t[:n], p, v, a, P, V, A, on_plane[0])


def build_controller_model(scenario: Scenario, params) -> RobotModel:
    """The controller's robot model: the scenario's URDF, TCP at the rod tip, the tool as the controller
    believes it to be (controller.wrench.tool_mass / tool_com, from model_error)."""
    urdf, _ = _robot_path(scenario.robot)
    robot = load_robot(str(urdf), scenario.robot.tool_frame, scenario.robot.locked_joints)
    mount = scenario.plant.tool.rotation()
    robot.set_tool_offset(mount @ [0.0, 0.0, scenario.plant.tool.length], mount)
    robot.add_tool_payload(params.wrench.tool_mass, params.wrench.tool_com)
    return robot


def build_plant(scenario: Scenario) -> MujocoPlant:
    """The simulated arm with the tool's true mass, friction, rotor inertia and the surface at the task plane."""
    urdf, package_dirs = _robot_path(scenario.robot)
    spec = copy.deepcopy(scenario.plant)
    spec.surface.height = float(scenario.task.origin[2])
    model = load_robot(str(urdf), scenario.robot.tool_frame, scenario.robot.locked_joints)
    locked = dict(zip(model.locked_joints, np.asarray(model.locked_positions).tolist(), strict=True))
    return MujocoPlant(urdf, scenario.robot.tool_frame, spec, package_dirs, list(model.joint_names), locked)


def tare(plant: MujocoPlant, params, samples: int = 500) -> np.ndarray:
    """The sensor bias as a tare at the current pose, arm held still, with the believed tool weight removed."""
    raw = np.mean([plant.read_wrench() for _ in range(samples)], axis=0)
    R_sensor = plant.data.site_xmat[plant.ft_site].reshape(3, 3)
    w_s = R_sensor.T @ (params.wrench.tool_mass * np.asarray(params.wrench.gravity))
    return raw - np.concatenate([w_s, np.cross(params.wrench.tool_com, w_s)])


@dataclass
class Trace:
    """What the closed loop recorded, one row per cycle."""

    rows: np.ndarray  # ControllerOutput.log_row() per cycle
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_meas: np.ndarray
    p: np.ndarray
    v: np.ndarray
    f_true: np.ndarray
    human: np.ndarray
    wall: float
    wall_levels: np.ndarray  # (n, walls) the level each command had to keep (step 1), base frame [m]
    wall_now: np.ndarray  # (n, walls) the level at the start of each cycle, what the TCP is held to [m]
    human_points: np.ndarray  # (n, 3 people) tracked points, base frame [m]


class MovingLimits:
    """A scenario's limits that move, fed to the controller cycle by cycle: the walls' levels (over the horizon
    when they have a preview) into reference.limits, the people's points (and velocities) into
    reference.human_points, the impedance changes at their cycle. Records what it fed."""

    def __init__(self, scenario: Scenario, controller: Controller):
        self.scenario, self.period, self.horizon = scenario, controller.period, controller.horizon
        self.origin = np.asarray(scenario.task.origin, dtype=float)
        c = controller.parameters.mpic.constraints
        # The fields the walls move, as configured (base frame), (3, Np); each cycle overwrites the walls' rows.
        self.fields = {w.bound: np.ascontiguousarray(np.tile(np.asarray(getattr(c, w.bound))[:, None],
                                                             (1, self.horizon))) for w in scenario.walls}
        self.changes: dict[int, list] = {}
        for ch, imp in impedance_targets(scenario, controller.parameters):
            self.changes.setdefault(int(round(ch.time / self.period)), []).append((imp, ch.ramp))
        self.levels, self.now, self.points = [], [], []

    def apply(self, k: int, controller: Controller, reference) -> None:
        s, Ts = self.scenario, self.period
        if s.walls:
            steps = (k + np.arange(1, self.horizon + 1)) * Ts
            level_step1, level_now = [], []
            for w in s.walls:
                lv = w.level(steps) + self.origin[w.axis]
                now = float(w.level(np.array([k * Ts]))[0] + self.origin[w.axis])
                self.fields[w.bound][w.axis, :] = lv if w.preview else now
                level_step1.append(lv[0])
                level_now.append(now)
            for name, value in self.fields.items():
                setattr(reference.limits, name, value)
            self.levels.append(level_step1)
            self.now.append(level_now)
        if s.people:
            t = np.array([k * Ts])
            pts = np.stack([pp.position(t)[0] + self.origin for pp in s.people], axis=1)
            reference.human_points = np.ascontiguousarray(pts)
            if s.people[0].tracked_velocity:
                reference.human_velocities = np.ascontiguousarray(
                    np.stack([pp.velocity(t)[0] for pp in s.people], axis=1))
            self.points.append(pts.T.reshape(-1))
        for imp, ramp in self.changes.get(k, ()):
            controller.set_impedance(imp, ramp)

    def record(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wall levels at step 1, wall levels now, people's points) for the first n cycles."""
        def arr(rows, width):
            return np.asarray(rows[:n], dtype=float).reshape(n, width) if width else np.zeros((n, 0))
        walls, people = len(self.scenario.walls), 3 * len(self.scenario.people)
        return arr(self.levels, walls), arr(self.now, walls), arr(self.points, people)


def simulate(scenario: Scenario, controller: Controller, plant: MujocoPlant, ref: Reference,
             progress=None) -> Trace:
    """The closed loop: read the plant (faults injected), one controller update, apply the torque and the
    human's force, step the plant a period."""
    period, horizon, n = controller.period, controller.horizon, len(ref.t)
    reference, out = controller.make_reference(), ControllerOutput()
    reference.R_d = TOOL_DOWN
    substeps = int(round(period / scenario.plant.timestep))
    human = force_profile(scenario.human, ref.t)
    dof = controller.model.dof
    rows = np.zeros((n, sum(width for _, width, _, _ in ControllerOutput.log_layout(dof))))
    q_meas = np.zeros((n, dof))
    faults = FaultInjector(scenario.faults, ref.t)
    q_log, qd_log, qdd_log = np.zeros((n, dof)), np.zeros((n, dof)), np.zeros((n, dof))
    p_log, v_log = np.zeros((n, 3)), np.zeros((n, 3))
    f_true = np.zeros((n, 3))
    data, model, tcp_site = plant.data, plant.model, plant.tcp_site
    qadr, dadr = plant.qpos_index, plant.qvel_index
    noise = plant.sensor_noise(n)  # drawn up front: the same samples whatever the loop costs
    ref_p, ref_v, ref_a = reference.p_d, reference.v_d, reference.a_d  # views onto the C++ reference
    pushing = np.any(human != 0.0, axis=1)
    moving = MovingLimits(scenario, controller)
    update = controller.update
    wall = time.perf_counter()
    for k in range(n):
        q, qd = data.qpos[qadr], data.qvel[dadr]
        q_log[k], qd_log[k] = q, qd
        p_log[k] = data.site_xpos[tcp_site]
        v_log[k] = data.sensordata[6:9]
        ref_p[:], ref_v[:], ref_a[:] = ref.P[:, k:k + horizon], ref.V[:, k:k + horizon], ref.A[:, k:k + horizon]
        q_in, qd_in, w_in = faults.apply(k, q, qd, plant.read_wrench(noise[k]))
        q_meas[k] = q_in
        moving.apply(k, controller, reference)
        update(k * period, q_in, qd_in, w_in, reference, out)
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
    return Trace(rows, q_log, qd_log, qdd_log, q_meas, p_log, v_log, f_true + human, human, wall,
                 *moving.record(n))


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
    for k in range(len(trace.q)):
        q = trace.q[k]
        w = np.concatenate([log["f_ext"][k], log["m_ext"][k]])
        true_dist[k] = (model.mass_matrix(q) @ trace.qdd[k] + model.nonlinear_effects(q, trace.qd[k])
                        - log["tau"][k] - model.jacobian(q).T @ w)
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
        "speed_limit": np.float64(c.speed_limit),
        "pfl_direction": np.asarray(controller.parameters.pfl.direction, dtype=float),
        "stiffness": _stiffness_schedule(scenario, controller.parameters, ref.t),
        "q_lower": np.asarray(model.position_lower), "q_upper": np.asarray(model.position_upper),
    })
    return log


def run(scenario: Scenario, law: str, progress=None) -> RunResult:
    """Simulates `scenario` with the Cartesian `law` (mpic, impedance, clamped_impedance); ADRC (or the
    scenario's joint tracker) underneath in every case."""
    params = scenario.controller_parameters()
    params.cartesian_law = CartesianLaw.__members__[law]
    robot = build_controller_model(scenario, params)
    ref = build_reference(scenario, params.period, params.mpic.Np)
    plant = build_plant(scenario)
    plant.reset(_inverse_kinematics(robot, scenario.robot.q_seed, ref.start, TOOL_DOWN, params.period))
    tau_hold = plant.hold()
    if scenario.model_error.tare:
        params.wrench.bias = tare(plant, params)
    controller = Controller(robot, params)
    plant.set_effort_limit(controller.torque_limit)
    controller.reset(0.0, plant.q.copy(), plant.qd.copy(), tau_hold)  # bumpless from the holding torque
    trace = simulate(scenario, controller, plant, ref, progress)
    log = decode(trace, controller, scenario, ref)
    return RunResult(scenario, law, log, summarise(log, law, scenario, trace.wall, controller.parameters))


def summarise(log: dict, law: str, scenario: Scenario, wall: float, params) -> dict:
    """The run's figures; every bound excess is ConstraintParameters.excess of the user's bounds (base frame:
    axis bounds, half-spaces, the speed limit), the one definition the MPIC and the clamped law use."""
    t = log["t"]
    mm = 1000.0
    e_ref = np.abs(log["p"] - log["p_d"]).mean(axis=0) * mm
    e_cmd = np.abs(log["p"] - log["p_c"]).mean(axis=0) * mm
    joint_rmse = np.sqrt(((log["q"] - log["q_c"]) ** 2).mean(axis=0))
    bounds = params.mpic.constraints
    pos_excess = lambda x: np.maximum([bounds.position_excess(r) for r in x], 0.0)  # noqa: E731
    vel_excess = lambda x: np.maximum([bounds.velocity_excess(r) for r in x], 0.0)  # noqa: E731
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
        "max_commanded_bound_excess_m": float(pos_excess(log["p_c"]).max() if not scenario.walls
                                              else log["position_excess_c"].max()),
        "max_tcp_bound_excess_m": float(pos_excess(log["p"]).max() if not scenario.walls
                                        else log["position_excess_tcp"].max()),
        "max_speed_excess_mps": float(vel_excess(log["v_c"]).max()),
        "max_tcp_speed_excess_mps": float(vel_excess(log["v"]).max()),
        "solve_time_us": {"median": float(np.median(solve)), "p99": float(np.percentile(solve, 99)),
                          "max": float(solve.max())},
        "controller_update_time_us": {"median": float(np.median(log["update_time_us"])),
                                      "p99": float(np.percentile(log["update_time_us"], 99)),
                                      "max": float(log["update_time_us"].max())},
        "qp_not_solved": qp_not_solved,
        **_safety_summary(log),
        **_limits_summary(log, scenario, params),
        "invalid_input_cycles": int((ctrl_status == int(ControllerStatus.invalid_input.value)).sum()),
        "torque_saturated_cycles": int((ctrl_status == int(ControllerStatus.torque_saturated.value)).sum()),
        "realtime_factor": float((t[-1] if len(t) else 0.0) / wall) if wall > 0 else math.inf,
        "wall_time_s": float(wall),
    }


def _limits_summary(log: dict, scenario: Scenario, params) -> dict:
    """Power and force limiting, separation monitoring, impedance changes: what the command and the arm did."""
    out: dict = {}
    period = float(log["t"][1] - log["t"][0]) if len(log["t"]) > 1 else params.period
    if params.pfl.enabled:
        u = np.asarray(params.pfl.direction, dtype=float)
        along = (lambda v: v @ (u / np.linalg.norm(u))) if np.linalg.norm(u) > 0 else (
            lambda v: np.linalg.norm(v, axis=1))
        limit = log["pfl_speed_limit"]
        out["pfl"] = {
            "direction": u.tolist(), "region": params.pfl.region.name,
            "min_limit_mps": float(limit.min()), "max_limit_mps": float(limit.max()),
            "effective_mass_kg": {"min": float(log["effective_mass"].min()), "max": float(log["effective_mass"].max())},
            "max_command_over_limit": float((along(log["v_c"]) / limit).max()),
            "max_tcp_over_limit": float((along(log["v"]) / limit).max()),
            "max_command_speed_along_mps": float(along(log["v_c"]).max()),
        }
    if scenario.people:
        points = log["human_points"].reshape(len(log["t"]), -1, 3)
        d_c = np.linalg.norm(log["p_c"][:, None, :] - points, axis=2).min(axis=1)
        limit = log["applied_speed_limit"]
        out["ssm"] = {
            "min_separation_m": float(log["separation"].min()),
            "min_command_clearance_m": float(d_c.min() - params.ssm.keep_out),
            "min_speed_limit_mps": float(log["ssm_speed_limit"].min()),
            "max_command_over_limit_mps": float((np.linalg.norm(log["v_c"], axis=1) - limit).max()),
            "max_tcp_over_limit_mps": float((np.linalg.norm(log["v"], axis=1) - limit).max()),
        }
    if scenario.impedance_changes:
        # Each change: the command's largest jerk and velocity step while it ramps (and 0.1 s after), against the
        # largest jerk in the second before it.
        t = log["t"]
        jerk = np.linalg.norm(np.diff(log["a_c"], axis=0), axis=1) / period
        dv = np.linalg.norm(np.diff(log["v_c"], axis=0), axis=1)
        changes = []
        for ch in sorted(scenario.impedance_changes, key=lambda c: c.time):
            during = (t[1:] >= ch.time) & (t[1:] <= ch.time + ch.ramp + 0.1)
            before = (t[1:] >= ch.time - 1.0) & (t[1:] < ch.time)
            if not during.any():
                continue
            changes.append({
                "time_s": ch.time, "ramp_s": ch.ramp,
                "max_jerk_mps3": float(jerk[during].max()),
                "max_jerk_before_mps3": float(jerk[before].max()) if before.any() else 0.0,
                "max_velocity_step_mps": float(dv[during].max()),
            })
        out["impedance_changes"] = {
            "changes": changes,
            "velocity_step_allowed_mps": float(params.mpic.constraints.acceleration_limit * period),
        }
    return out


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
