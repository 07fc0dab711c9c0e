"""Scenarios: one YAML each, validated once at load time into typed objects. The controller section
uses the C++ field names (mpic.config); the rest is described by the dataclasses below."""

from __future__ import annotations

import copy
import dataclasses
import math
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from mpic._core import ControllerParameters, MpicError
from mpic.config import controller_parameters_from_dict
from mpic.sim.faults import Fault
from mpic.sim.human import Push
from mpic.sim.plant import PlantSpec

LAWS = ("mpic", "impedance", "clamped_impedance")


@dataclass
class RobotSpec:
    urdf: str = "ur5"  # an example-robot-data name (ur3, ur5, ur10) or a URDF path
    tool_frame: str = "tool0"  # the flange frame: the F/T sensor sits here, the tool hangs from it
    package_dirs: list[str] = field(default_factory=list)  # for package:// mesh paths of other URDFs
    q_seed: tuple[float, ...] = (0.0, -1.57, 1.57, -1.57, -1.57, 0.0)  # IK start for the first pose [rad]


@dataclass
class TaskSpec:
    origin: tuple[float, float, float] = (0.45, 0.0, 0.05)  # task frame origin in the base frame [m]
    path: dict = field(default_factory=lambda: {"type": "rectangle"})  # see mpic.sim.trajectory.build_path
    press_depth: float = 0.002  # the reference runs this far below the surface, to keep contact [m]
    lead_in: float = 1.0  # hold the start before the path [s]
    tail: float = 1.0  # hold the end after it [s]
    duration: float = 0.0  # cut the run here if > 0 [s]


@dataclass
class BoundsSpec:
    """Bounds in the task frame (a translation of the base frame), on the commanded TCP."""

    position_lower: tuple[float, float, float] = (-math.inf,) * 3  # [m]
    position_upper: tuple[float, float, float] = (math.inf,) * 3  # [m]
    velocity_lower: tuple[float, float, float] = (-math.inf,) * 3  # [m/s]
    velocity_upper: tuple[float, float, float] = (math.inf,) * 3  # [m/s]


@dataclass
class ModelErrorSpec:
    """What the controller believes about the tool, against the plant's truth."""

    tool_mass_factor: float = 0.7  # believed mass = factor × true mass [-]
    tool_com_offset: tuple[float, float, float] = (0.0, 0.005, 0.02)  # believed COM − true COM [m]
    tare: bool = True  # zero the F/T sensor at the start pose (removes bias and the weight error there)


@dataclass
class Scenario:
    name: str = ""
    description: str = ""
    # paper figure -> plot kind (path, velocity, joints, eso, force)
    figures: dict[str, str] = field(default_factory=dict)
    robot: RobotSpec = field(default_factory=RobotSpec)
    task: TaskSpec = field(default_factory=TaskSpec)
    bounds: BoundsSpec = field(default_factory=BoundsSpec)
    human: list[Push] = field(default_factory=list)
    faults: list[Fault] = field(default_factory=list)  # sensor faults injected into what the controller reads
    plant: PlantSpec = field(default_factory=PlantSpec)
    model_error: ModelErrorSpec = field(default_factory=ModelErrorSpec)
    controller: dict = field(default_factory=dict)  # ControllerParameters fields (mpic.config)
    laws: list[str] = field(default_factory=lambda: list(LAWS))
    quick: dict = field(default_factory=dict)  # dotted overrides applied by --quick
    source: str = ""  # where it was loaded from

    def controller_parameters(self) -> ControllerParameters:
        return controller_parameters_from_dict(self.controller)

    @property
    def Ts(self) -> float:
        return self.controller_parameters().mpic.impedance.Ts


def _check(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, where)
    if tp is float:
        if isinstance(value, str) and value.strip().lower() in {"inf", ".inf", "+inf", "-inf", "-.inf"}:
            return -math.inf if value.strip().startswith("-") else math.inf
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise MpicError(f"{where} = {value!r}: must be a number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise MpicError(f"{where} = {value!r}: must be an integer")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise MpicError(f"{where} = {value!r}: must be true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise MpicError(f"{where} = {value!r}: must be a string")
        return value
    if tp is dict or origin is dict:
        if not isinstance(value, dict):
            raise MpicError(f"{where} = {value!r}: must be a mapping")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise MpicError(f"{where} = {value!r}: must be a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_check(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise MpicError(f"{where} = {value!r}: must be a list of {len(args)} numbers")
        return tuple(_check(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is list:
        (arg,) = typing.get_args(tp)
        if not isinstance(value, list):
            raise MpicError(f"{where} = {value!r}: must be a list")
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
    scenario.controller_parameters()  # validates the controller section now, with its field names
    scenario.source = source
    return scenario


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
    data = yaml.safe_load(path.read_text()) or {}
    if config:
        data = _merge(data, yaml.safe_load(Path(config).read_text()) or {})
    return scenario_from_dict(data, overrides, quick, source=str(path))


def _merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out
