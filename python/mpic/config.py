"""Parameters from YAML or a dict, with the C++ field names; validated once at load time.

``MpicParameters`` (the MPIC alone)::

    Np: 10
    impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50], Ts: 0.002, discretization: zoh}
    R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    constraints:
      position_upper: [0.01, .inf, .inf]
      halfspaces: [{n: [1, 1, 0], d: 0.02}]
    solver: {backend: qpoases, soft_constraints: true}

``ControllerParameters`` (the whole controller) nest the above under ``mpic``::

    mpic: {Np: 10, impedance: {Ts: 0.002}, constraints: {position_upper: [0.01, .inf, .inf]}}
    cartesian_law: mpic            # mpic | impedance | clamped_impedance
    joint_tracker: adrc            # adrc | computed_torque
    adrc: {r0: 20, h0: 0.1, omega_o: 90, omega_c: 30, td_velocity_feedforward: true}
    joint_map: {damping_max: 0.05, orientation: {K: [20, 20, 20]}}
    wrench: {tool_mass: 0.6, tool_com: [0, 0, 0.08], cutoff_frequency: 50}
    torque_limit: [150, 150, 150, 28, 28, 28]   # or omit for the URDF's

A per-joint vector (6 entries) may be given as one number for all joints.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mpic._core import (
    AdrcParameters,
    CartesianLaw,
    ComputedTorqueParameters,
    ConstraintParameters,
    ControllerParameters,
    Discretization,
    HalfSpace,
    ImpedanceParameters,
    JointMapParameters,
    JointTrackerType,
    MpicError,
    MpicParameters,
    OrientationParameters,
    QpBackend,
    SafetyParameters,
    SolverParameters,
    WrenchParameters,
)

_STRUCTS = (ImpedanceParameters, ConstraintParameters, SolverParameters, MpicParameters, JointMapParameters,
            OrientationParameters, AdrcParameters, ComputedTorqueParameters, WrenchParameters, SafetyParameters)
_HALFSPACE_LISTS = ("halfspaces", "velocity_halfspaces")
_ENUMS = {"discretization": Discretization, "backend": QpBackend, "cartesian_law": CartesianLaw,
          "joint_tracker": JointTrackerType}


def _number(path: str, value: Any) -> float:
    if isinstance(value, str) and value.strip().lower() in {"inf", "+inf", ".inf", "-inf", "-.inf"}:
        return -math.inf if value.strip().startswith("-") else math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MpicError(f"{path} = {value!r}: must be a number")
    return float(value)


def _vector(path: str, value: Any, n: int, broadcast: bool) -> np.ndarray:
    if broadcast and not isinstance(value, (list, tuple, np.ndarray)):
        return np.full(n, _number(path, value))
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != n:
        extra = " (or one number for all)" if broadcast else ""
        raise MpicError(f"{path} = {value!r}: must be a list of {n} numbers{extra}")
    return np.array([_number(f"{path}[{i}]", v) for i, v in enumerate(value)])


def _fields(obj: Any) -> list[str]:
    return sorted(n for n in dir(obj) if not n.startswith("_") and not callable(getattr(obj, n)))


def _assign(obj: Any, data: dict, path: str) -> None:
    if not isinstance(data, dict):
        raise MpicError(f"{path or 'parameters'} = {data!r}: must be a mapping")
    fields = _fields(obj)
    for key, value in data.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise MpicError(f"{where}: unknown field; allowed: {', '.join(fields)}")
        current = getattr(obj, key)
        if isinstance(current, _STRUCTS):
            _assign(current, value, where)
            setattr(obj, key, current)
        elif key in _ENUMS:
            enum = _ENUMS[key]
            names = [m.name for m in enum]
            if value not in names:
                raise MpicError(f"{where} = {value!r}: must be one of {', '.join(names)}")
            setattr(obj, key, enum[value])
        elif key in _HALFSPACE_LISTS:
            if not isinstance(value, list):
                raise MpicError(f"{where} = {value!r}: must be a list of {{n: [x, y, z], d: offset}}")
            spaces = []
            for i, h in enumerate(value):
                if not isinstance(h, dict) or set(h) != {"n", "d"}:
                    raise MpicError(f"{where}[{i}] = {h!r}: must be a mapping with keys n and d")
                spaces.append(HalfSpace(_vector(f"{where}[{i}].n", h["n"], 3, False),
                                        _number(f"{where}[{i}].d", h["d"])))
            setattr(obj, key, spaces)
        elif key == "torque_limit":
            setattr(obj, key, np.zeros(0) if value is None or value == [] else _vector(where, value, 6, True))
        elif isinstance(current, np.ndarray) and current.ndim == 2:
            arr = np.asarray(value, dtype=float)
            if arr.shape != current.shape:
                raise MpicError(f"{where} = {value!r}: must be a {current.shape[0]}x{current.shape[1]} matrix")
            setattr(obj, key, arr)
        elif isinstance(current, np.ndarray):
            setattr(obj, key, _vector(where, value, current.shape[0], current.shape[0] == 6))
        elif isinstance(current, bool):
            if not isinstance(value, bool):
                raise MpicError(f"{where} = {value!r}: must be true or false")
            setattr(obj, key, value)
        elif isinstance(current, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise MpicError(f"{where} = {value!r}: must be an integer")
            setattr(obj, key, value)
        else:
            setattr(obj, key, _number(where, value))


def _to_dict(obj: Any) -> dict:
    out: dict[str, Any] = {}
    for key in _fields(obj):
        value = getattr(obj, key)
        if isinstance(value, _STRUCTS):
            out[key] = _to_dict(value)
        elif key in _ENUMS:
            out[key] = value.name
        elif key in _HALFSPACE_LISTS:
            out[key] = [{"n": [float(x) for x in h.n], "d": float(h.d)} for h in value]
        elif isinstance(value, np.ndarray):
            out[key] = np.asarray(value, dtype=float).tolist()
        else:
            out[key] = value
    return out


def parameters_from_dict(data: dict | None) -> MpicParameters:
    """MpicParameters with the paper's defaults, overridden by ``data``; validated (raises MpicError)."""
    params = MpicParameters()
    _assign(params, data or {}, "")
    params.validate()
    return params


def load_parameters(path: str | Path) -> MpicParameters:
    """MpicParameters from a YAML file (see the module docstring for the layout)."""
    return parameters_from_dict(yaml.safe_load(Path(path).read_text()))


def parameters_to_dict(params: MpicParameters) -> dict:
    """The inverse of parameters_from_dict, for logging and saving next to results."""
    return _to_dict(params)


def controller_parameters_from_dict(data: dict | None) -> ControllerParameters:
    """ControllerParameters with the defaults, overridden by ``data``; validated (raises MpicError)."""
    params = ControllerParameters()
    _assign(params, data or {}, "")
    params.validate()
    return params


def load_controller_parameters(path: str | Path) -> ControllerParameters:
    """ControllerParameters from a YAML file (see the module docstring)."""
    return controller_parameters_from_dict(yaml.safe_load(Path(path).read_text()))


def controller_parameters_to_dict(params: ControllerParameters) -> dict:
    """The inverse of controller_parameters_from_dict."""
    return _to_dict(params)
