"""Scenarios: one YAML each, validated once at load time into typed objects. The controller section
uses the C++ field names (mpic.config); the rest is described by the dataclasses below."""

from __future__ import annotations

import copy
import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mpic._core import ConstraintParameters, ControllerParameters, HalfSpace, MpicError
from mpic.config import assign, fmt, number, read_yaml
from mpic.sim.faults import Fault
from mpic.sim.human import Push
from mpic.sim.plant import PlantSpec
from mpic.sim.trajectory import build_path

LAWS = ("mpic", "impedance", "clamped_impedance")


@dataclass
class RobotSpec:
    urdf: str = "ur5"  # a built-in arm (mpic.robots: ur3, ur5, ur10, panda, xarm7, kinova, z1; fr3) or a path
    tool_frame: str | None = None  # the flange frame: the F/T sensor sits here, the tool hangs from it; None: the arm's
    package_dirs: list[str] = field(default_factory=list)  # for package:// mesh paths of other URDFs
    q_seed: tuple[float, ...] | None = None  # IK start for the first pose, one per joint [rad]; None: the arm's
    locked_joints: list[str] = field(default_factory=list)  # more joints to lock (grippers are locked anyway)
    # Factor on the joint trackers' bandwidths (adrc.omega0, adrc.omega_c, computed_torque.omega_c) the scenario
    # sets; None: the arm's (5/3 for the light arms, 1 for the UR5, UR10 and Panda: mpic.robots).
    bandwidth_scale: float | None = None
    # The motors' reflected rotor inertia in the controller's model, one per joint [kg m²] (added to M(q)); None:
    # the arm's (none, except the FR3's: mpic.robots). The simulated plant's own is plant.armature.
    rotor_inertia: tuple[float, ...] | None = None


@dataclass
class TaskSpec:
    # Task frame origin in the base frame [m]; None: the arm's (mpic.robots: 0.45, 0, 0.05 for the UR5, nearer the
    # base for the small arms), filled in when the scenario is loaded.
    origin: tuple[float, float, float] | None = None
    path: dict = field(default_factory=lambda: {"type": "rectangle"})  # see mpic.sim.trajectory.build_path
    press_depth: float = 0.002  # the reference runs this far below the surface, to keep contact [m]
    lead_in: float = 1.0  # hold the start before the path [s]
    tail: float = 1.0  # hold the end after it [s]
    duration: float = 0.0  # cut the run here if > 0 [s]; 0: the whole path

    def validate(self, where: str) -> None:
        for name in ("press_depth", "lead_in", "tail", "duration"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                extra = " (0: the whole path)" if name == "duration" else ""
                raise MpicError(f"{where}.{name} = {fmt(value)}: must be finite and >= 0{extra} [s or m]")
        if self.origin is not None and not all(math.isfinite(x) for x in self.origin):
            raise MpicError(f"{where}.origin = {fmt(list(self.origin))}: must be finite [m]")


@dataclass
class TaskFrame:
    """The task frame: a translation of the base frame by `origin`. Bounds written in it (``bounds:``) are
    moved into the base frame, where the controller enforces them, by `to_base`."""

    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_base(self, constraints: ConstraintParameters) -> ConstraintParameters:
        """The same constraints in the base frame: position bounds and half-space offsets move with the
        origin (n·(p − o) <= d ⇔ n·p <= d + n·o); velocity bounds and norm limits are frame-free here."""
        o = np.asarray(self.origin, dtype=float)
        out = copy.copy(constraints)
        out.position_lower = np.asarray(constraints.position_lower) + o
        out.position_upper = np.asarray(constraints.position_upper) + o
        out.halfspaces = [HalfSpace(h.n, float(h.d + np.dot(h.n, o))) for h in constraints.halfspaces]
        return out


@dataclass
class ModelErrorSpec:
    """What the controller believes about the tool, against the plant's truth. In a scenario this sets
    controller.wrench.tool_mass, tool_com (and bias, with tare); setting those too is an error."""

    tool_mass_factor: float = 0.7  # believed mass = factor × true mass [-]
    tool_com_offset: tuple[float, float, float] = (0.0, 0.005, 0.02)  # believed COM − true COM [m]
    tare: bool = True  # zero the F/T sensor at the start pose (removes bias and the weight error there)

    def validate(self, where: str) -> None:
        if not (math.isfinite(self.tool_mass_factor) and self.tool_mass_factor >= 0.0):
            raise MpicError(f"{where}.tool_mass_factor = {fmt(self.tool_mass_factor)}: must be finite and >= 0")
        if not all(math.isfinite(x) and abs(x) <= 1.0 for x in self.tool_com_offset):
            offset = fmt(list(self.tool_com_offset))
            raise MpicError(f"{where}.tool_com_offset = {offset}: must be finite, |x| <= 1 [m]")


BOUND_FIELDS = ("position_lower", "position_upper")  # the bounds a scenario's wall may move


def _schedule(points, where: str, width: int) -> np.ndarray:
    """[[t, values...], ...] as an (n, 1 + width) array with increasing times."""
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] != 1 + width or not np.isfinite(arr).all():
        raise MpicError(f"{where} = {fmt(list(map(list, points)))}: must be a non-empty list of finite "
                        f"[t, {', '.join(['value'] * width)}] rows")
    if np.any(np.diff(arr[:, 0]) < 0.0):
        raise MpicError(f"{where}: the times must not decrease")
    return arr


@dataclass
class WallSpec:
    """A bound that moves while the run goes: bounds.<bound>[axis] (task frame) follows `points`, rows
    [t, level], linearly between them and held before the first and after the last. The bound must be set in
    bounds (its row exists from the start). preview: the controller is told the level at every step of its
    horizon (a wall whose motion is known); else only the level now."""

    bound: str = "position_upper"
    axis: int = 0
    points: list[tuple[float, float]] = field(default_factory=list)
    preview: bool = True

    def validate(self, where: str) -> None:
        if self.bound not in BOUND_FIELDS:
            raise MpicError(f"{where}.bound = {self.bound!r}: must be one of {', '.join(BOUND_FIELDS)}")
        if self.axis not in (0, 1, 2):
            raise MpicError(f"{where}.axis = {self.axis}: must be 0, 1 or 2 (x, y, z)")
        _schedule(self.points, f"{where}.points", 1)

    def level(self, t: np.ndarray) -> np.ndarray:
        arr = np.asarray(self.points, dtype=float)
        return np.interp(t, arr[:, 0], arr[:, 1])


@dataclass
class PersonSpec:
    """A tracked point of a person (task frame), walking through `points`, rows [t, x, y, z], linearly and held
    before the first and after the last. The controller reads its position and velocity every cycle (speed and
    separation monitoring: controller.ssm.points is the number of people). tracked_velocity: the controller is given
    the person's velocity too (else it takes controller.ssm.human_speed toward the arm, ISO 13855's 1.6 m/s)."""

    points: list[tuple[float, float, float, float]] = field(default_factory=list)
    tracked_velocity: bool = False

    def validate(self, where: str) -> None:
        _schedule(self.points, f"{where}.points", 3)

    def position(self, t: np.ndarray) -> np.ndarray:
        arr = np.asarray(self.points, dtype=float)
        return np.stack([np.interp(t, arr[:, 0], arr[:, 1 + i]) for i in range(3)], axis=1)

    def velocity(self, t: np.ndarray) -> np.ndarray:
        arr = np.asarray(self.points, dtype=float)
        if len(arr) < 2:
            return np.zeros((len(t), 3))
        dt = np.diff(arr[:, 0])
        slopes = np.where(dt[:, None] > 0, np.diff(arr[:, 1:], axis=0) / np.maximum(dt, 1e-12)[:, None], 0.0)
        seg = np.searchsorted(arr[:, 0], t, side="right") - 1
        inside = (seg >= 0) & (seg < len(dt))
        out = np.zeros((len(t), 3))
        out[inside] = slopes[seg[inside]]
        return out


@dataclass
class ImpedanceChangeSpec:
    """At `time` [s] the impedance becomes M, D, K (each left out: unchanged), reached linearly over `ramp` [s]
    (Controller.set_impedance: no jump in the command)."""

    time: float = 0.0
    M: tuple[float, float, float] | None = None
    D: tuple[float, float, float] | None = None
    K: tuple[float, float, float] | None = None
    ramp: float = 0.0

    def validate(self, where: str) -> None:
        for name in ("time", "ramp"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise MpicError(f"{where}.{name} = {fmt(value)}: must be finite and >= 0 [s]")
        for name in ("M", "D", "K"):
            value = getattr(self, name)
            if value is not None and not all(math.isfinite(x) and x > 0 for x in value):
                raise MpicError(f"{where}.{name} = {fmt(list(value))}: must be finite and > 0")


@dataclass
class Scenario:
    name: str = ""
    description: str = ""
    # paper figure -> plot kind (path, velocity, joints, eso, force)
    figures: dict[str, str] = field(default_factory=dict)
    robot: RobotSpec = field(default_factory=RobotSpec)
    task: TaskSpec = field(default_factory=TaskSpec)
    # ConstraintParameters fields in the task frame (TaskFrame.to_base): position/velocity bounds, half-spaces,
    # speed and acceleration limits; the same names as controller.mpic.constraints, which must then not set them.
    bounds: dict = field(default_factory=dict)
    human: list[Push] = field(default_factory=list)
    faults: list[Fault] = field(default_factory=list)  # sensor faults injected into what the controller reads
    walls: list[WallSpec] = field(default_factory=list)  # bounds that move while the run goes
    people: list[PersonSpec] = field(default_factory=list)  # tracked people (speed and separation monitoring)
    impedance_changes: list[ImpedanceChangeSpec] = field(default_factory=list)  # gains changed while it runs
    plant: PlantSpec = field(default_factory=PlantSpec)
    model_error: ModelErrorSpec = field(default_factory=ModelErrorSpec)
    controller: dict = field(default_factory=dict)  # ControllerParameters fields (mpic.config)
    laws: list[str] = field(default_factory=lambda: list(LAWS))
    quick: dict = field(default_factory=dict)  # dotted overrides applied by --quick
    source: str = ""  # where it was loaded from

    def task_frame(self) -> TaskFrame:
        return TaskFrame(self.task.origin)

    def bounds_in_task_frame(self) -> ConstraintParameters:
        """The scenario's bounds as written (task frame), validated with their own names (bounds.*)."""
        return assign(ConstraintParameters(), self.bounds, "bounds")

    def controller_parameters(self) -> ControllerParameters:
        """The controller section (controller.*), with the bounds moved into the base frame and the tool as
        model_error says the controller believes it; a field set in two places is an error naming both."""
        user = self.controller.get("mpic", {}).get("constraints", {}) if isinstance(self.controller, dict) else {}
        for key in self.bounds:
            if isinstance(user, dict) and key in user:
                raise MpicError(f"controller.mpic.constraints.{key}: also set by bounds.{key} (task frame); "
                                f"set one of them")
        if isinstance(self.controller, dict) and "cartesian_law" in self.controller:
            raise MpicError("controller.cartesian_law: chosen per run in a scenario, by laws (or mpic run --law)")
        wrench = self.controller.get("wrench", {}) if isinstance(self.controller, dict) else {}
        for key, by in (("tool_mass", "model_error.tool_mass_factor × plant.tool.mass"),
                        ("tool_com", "plant.tool.com + model_error.tool_com_offset"),
                        ("bias", "the tare at the start pose (model_error.tare: true)")):
            if isinstance(wrench, dict) and key in wrench and (key != "bias" or self.model_error.tare):
                raise MpicError(f"controller.wrench.{key}: set in a scenario by {by}; change that instead")
        ssm = self.controller.get("ssm", {}) if isinstance(self.controller, dict) else {}
        if self.people and isinstance(ssm, dict) and "points" in ssm:
            raise MpicError("controller.ssm.points: set in a scenario by the number of people; change that instead")
        for i, wall in enumerate(self.walls):
            if wall.bound not in self.bounds:
                raise MpicError(f"walls[{i}].bound = {wall.bound!r}: must be set in bounds too (its starting "
                                f"level), so that the controller has the row")
        params = assign(ControllerParameters(), self.controller, "controller")
        if self.people:
            params.ssm.points = len(self.people)
            if len({p.tracked_velocity for p in self.people}) > 1:
                raise MpicError("people[*].tracked_velocity: must be the same for every person (the controller "
                                "takes velocities for all tracked points or for none)")
        base = self.task_frame().to_base(self.bounds_in_task_frame())
        constraints = params.mpic.constraints
        for key in self.bounds:
            setattr(constraints, key, getattr(base, key))
        params.mpic.constraints = constraints
        tool = self.plant.tool
        params.wrench.tool_mass = tool.mass * self.model_error.tool_mass_factor
        # In the sensor's (flange) axes, as the controller takes it.
        params.wrench.tool_com = tool.rotation() @ np.asarray(tool.com) + np.asarray(self.model_error.tool_com_offset)
        from mpic.robots import builtin_arm

        arm = builtin_arm(self.robot.urdf)
        if len(params.torque_limit) == 0 and arm is not None and arm.effort is not None:
            params.torque_limit = np.asarray(arm.effort, dtype=float)  # the URDF's are wrong (mpic.robots)
        scale = self.robot.bandwidth_scale if self.robot.bandwidth_scale is not None else 1.0
        if scale != 1.0:
            # The arm's joint-tracking bandwidths, relative to the scenario's, within what the discrete loops take
            # on this plant: period ω0 <= 0.5 and period ωc <= 0.15 (the 10 ms scenarios' own values; beyond, the
            # light arms' loops ring), never below the scenario's.
            def scaled(omega, cap):
                omega = np.asarray(omega, dtype=float)
                return np.maximum(omega, np.minimum(scale * omega, cap / params.period))

            params.adrc.omega0 = scaled(params.adrc.omega0, 0.5)
            params.adrc.omega_c = scaled(params.adrc.omega_c, 0.15)
            params.computed_torque.omega_c = scaled(params.computed_torque.omega_c, 0.15)
        params.validate("controller")
        return params

    @property
    def period(self) -> float:
        return self.controller_parameters().period


def _check(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None and len(args) < len(typing.get_args(tp)):
            return None
        return _check(value, args[0], where)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, where)
    if tp is float:
        return number(where, value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise MpicError(f"{where} = {fmt(value)}: must be an integer")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise MpicError(f"{where} = {fmt(value)}: must be true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise MpicError(f"{where} = {fmt(value)}: must be a string")
        return value
    if tp is dict or origin is dict:
        if not isinstance(value, dict):
            raise MpicError(f"{where} = {fmt(value)}: must be a mapping")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise MpicError(f"{where} = {fmt(value)}: must be a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_check(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise MpicError(f"{where} = {fmt(value)}: must be a list of {len(args)} numbers")
        return tuple(_check(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is list:
        (arg,) = typing.get_args(tp)
        if not isinstance(value, list):
            raise MpicError(f"{where} = {fmt(value)}: must be a list")
        return [_check(v, arg, f"{where}[{i}]") for i, v in enumerate(value)]
    raise TypeError(f"unsupported field type {tp} at {where}")


def _build(cls: type, data: Any, where: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise MpicError(f"{where or 'scenario'} = {data!r}: must be a mapping")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for key, value in data.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in names:
            raise MpicError(f"{path}: unknown field; allowed: {', '.join(names)}")
        kwargs[key] = _check(value, hints[key], path)
    obj = cls(**kwargs)
    if hasattr(obj, "validate"):
        obj.validate(where)
    return obj


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        if not isinstance(node.get(p, {}), dict):
            raise MpicError(f"--set {key}: {p} is not a mapping")
        node = node.setdefault(p, {})
    node[parts[-1]] = value


def parse_override(text: str) -> tuple[str, Any]:
    """'a.b.c=value' with value parsed as YAML (numbers, lists, true/false, .inf)."""
    if "=" not in text:
        raise MpicError(f"--set {text!r}: must be dotted.key=value")
    key, raw = text.split("=", 1)
    return key.strip(), yaml.safe_load(raw)


def scenario_from_dict(data: dict, overrides: list[str] | None = None, quick: bool = False,
                       source: str = "") -> Scenario:
    data = copy.deepcopy(data or {})
    if quick:
        for key, value in (data.get("quick") or {}).items():
            _set_dotted(data, key, value)
    for text in overrides or []:
        key, value = parse_override(text)
        _set_dotted(data, key, value)
    scenario = _build(Scenario, data, "")
    for i, push in enumerate(scenario.human):
        push.validate(f"human[{i}]")
    for i, fault in enumerate(scenario.faults):
        fault.validate(f"faults[{i}]")
    for law in scenario.laws:
        if law not in LAWS:
            raise MpicError(f"laws: {law!r}: must be one of {', '.join(LAWS)}")
    build_path(scenario.task.path)  # validates task.path
    _arm_defaults(scenario)
    params = scenario.controller_parameters()  # validates the controller section now, with its field names
    _check_plant(scenario, params.period)
    _check_robot(scenario)
    scenario.source = source
    return scenario


def _check_plant(scenario: Scenario, period: float) -> None:
    step = scenario.plant.timestep
    ratio = period / step
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise MpicError(f"plant.timestep = {fmt(step)}: must divide the control period "
                        f"controller.period = {fmt(period)} "
                        f"(the plant steps a whole number of times per control cycle)")


def _arm_defaults(scenario: Scenario) -> None:
    """What the scenario leaves to the arm (None): tool frame, IK seed, task origin, tool mount (mpic.robots)."""
    from mpic.robots import builtin_arm

    arm = builtin_arm(scenario.robot.urdf)
    if scenario.task.origin is None:
        scenario.task.origin = arm.task_origin if arm is not None else (0.45, 0.0, 0.05)
    if scenario.plant.tool.mount is None:
        scenario.plant.tool.mount = arm.tool_mount if arm is not None else (0.0, 0.0, 0.0)
    if scenario.robot.bandwidth_scale is None:
        scenario.robot.bandwidth_scale = arm.bandwidth_scale if arm is not None else 1.0
    if not (math.isfinite(scenario.robot.bandwidth_scale) and scenario.robot.bandwidth_scale > 0):
        raise MpicError(f"robot.bandwidth_scale = {fmt(scenario.robot.bandwidth_scale)}: must be finite and > 0")


def _check_robot(scenario: Scenario) -> None:
    from mpic.robots import builtin_arm, builtin_arm_names, load_robot, plant_defaults

    spec = scenario.robot
    urdf = spec.urdf
    arm = builtin_arm(urdf)
    if arm is None and not Path(urdf).is_file():
        raise MpicError(f"robot.urdf = {urdf!r}: neither a file nor a built-in arm ({', '.join(builtin_arm_names())})")
    own = f"a URDF of your own ({urdf}) needs it (the built-in arms have theirs)"
    if arm is None and spec.tool_frame is None:
        raise MpicError(f"robot.tool_frame = None: {own}")
    try:
        robot = load_robot(urdf, spec.tool_frame, spec.locked_joints)
    except MpicError as e:
        raise MpicError(f"robot: {e}") from None
    if arm is None and spec.q_seed is None:
        raise MpicError(f"robot.q_seed = None: {own}")
    if spec.tool_frame is None:
        spec.tool_frame = arm.tool_frame
    if spec.q_seed is None:
        spec.q_seed = arm.q_seed
    if spec.rotor_inertia is None and arm is not None and arm.rotor_inertia is not None:
        spec.rotor_inertia = arm.rotor_inertia
    if spec.rotor_inertia is not None:
        try:
            robot.set_rotor_inertia(np.asarray(spec.rotor_inertia, dtype=float))
        except MpicError as e:
            raise MpicError(f"robot.{e}") from None
    if len(spec.q_seed) != robot.dof:
        raise MpicError(f"robot.q_seed = {fmt(list(spec.q_seed))}: must be a list of {robot.dof} numbers, one per "
                        f"joint of {urdf} ({', '.join(robot.joint_names)})")
    plant = scenario.plant
    for key, value in plant_defaults(urdf, robot.effort_limit).items():
        if getattr(plant, key) is None:
            setattr(plant, key, value)
        plant.check_joints(f"plant.{key}", getattr(plant, key), robot.dof)


def builtin_dir() -> Path:
    return Path(str(resources.files("mpic") / "scenarios"))


def list_scenarios() -> dict[str, Path]:
    return {p.stem: p for p in sorted(builtin_dir().glob("*.yaml"))}


def load_scenario(name_or_path: str, config: str | None = None, overrides: list[str] | None = None,
                  quick: bool = False) -> Scenario:
    """A built-in scenario by name (see `mpic list`) or a YAML path; `config` is a YAML merged on top."""
    known = list_scenarios()
    path = known.get(name_or_path, Path(name_or_path))
    if not path.is_file():
        raise MpicError(f"scenario = {name_or_path!r}: not a file; built-in: {', '.join(known)}")
    data = read_yaml(path, "scenario") or {}
    if config:
        extra = read_yaml(config, "--config") or {}
        if not isinstance(extra, dict):
            raise MpicError(f"--config = {str(config)!r}: must be a YAML mapping")
        data = _merge(data, extra)
    if not isinstance(data, dict):
        raise MpicError(f"scenario = {name_or_path!r}: must be a YAML mapping")
    return scenario_from_dict(data, overrides, quick, source=str(path))


def _merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out
