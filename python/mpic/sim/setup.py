"""Setting a run up: the scenario's reference sampled every period, the controller's robot model, the simulated
plant, the start pose by inverse kinematics, the sensor's tare, the impedance changes in time order."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mpic._core import JointMap, JointMapParameters, MpicError, RobotModel
from mpic.robots import builtin_arm, builtin_urdf, load_robot
from mpic.sim.plant import MujocoPlant
from mpic.sim.scenario import Scenario
from mpic.sim.trajectory import build_path

TOOL_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # tool z toward −z of the base


def _robot_path(spec) -> tuple[Path, list[Path]]:
    if builtin_arm(spec.urdf) is not None:
        return builtin_urdf(spec.urdf)
    return Path(spec.urdf), [Path(p) for p in spec.package_dirs]


def inverse_kinematics(robot, q_seed, p, R, period) -> np.ndarray:
    """Joint positions (n,) putting the TCP at p [m] with orientation R, from q_seed; MpicError if out of reach."""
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
    if scenario.robot.rotor_inertia is not None:
        robot.set_rotor_inertia(np.asarray(scenario.robot.rotor_inertia, dtype=float))
    return robot


def build_plant(scenario: Scenario) -> MujocoPlant:
    """The simulated arm with the tool's true mass, friction, rotor inertia and the surface at the task plane."""
    urdf, package_dirs = _robot_path(scenario.robot)
    spec = copy.deepcopy(scenario.plant)
    spec.surface.height = float(scenario.task.origin[2])
    spec.obstacle.offset = tuple(np.asarray(spec.obstacle.offset) + np.asarray(scenario.task.origin, dtype=float))
    model = load_robot(str(urdf), scenario.robot.tool_frame, scenario.robot.locked_joints)
    locked = dict(zip(model.locked_joints, np.asarray(model.locked_positions).tolist(), strict=True))
    return MujocoPlant(urdf, scenario.robot.tool_frame, spec, package_dirs, list(model.joint_names), locked)


def tare(plant: MujocoPlant, params, samples: int = 500) -> np.ndarray:
    """The sensor bias as a tare at the current pose, arm held still, with the believed tool weight removed."""
    raw = np.mean([plant.read_wrench() for _ in range(samples)], axis=0)
    R_sensor = plant.data.site_xmat[plant.ft_site].reshape(3, 3)
    w_s = R_sensor.T @ (params.wrench.tool_mass * np.asarray(params.wrench.gravity))
    return raw - np.concatenate([w_s, np.cross(params.wrench.tool_com, w_s)])
