"""MpicParameters from YAML or a dict, with the C++ field names; validated once at load time.

Example YAML::

    Np: 10
    impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50], Ts: 0.002, discretization: zoh}
    R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    constraints:
      position_upper: [0.01, .inf, .inf]
      halfspaces: [{n: [1, 1, 0], d: 0.02}]
    solver: {backend: qpoases, soft_constraints: true}
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mpic._core import (
    ConstraintParameters,
    Discretization,
    HalfSpace,
    ImpedanceParameters,
    MpicError,
    MpicParameters,
    QpBackend,
    SolverParameters,
)

_VECTOR3 = {"M", "D", "K", "position_lower", "position_upper", "velocity_lower", "velocity_upper"}
_ENUMS = {"discretization": Discretization, "backend": QpBackend}


def _number(path: str, value: Any) -> float:
    if isinstance(value, str) and value.strip().lower() in {"inf", "+inf", ".inf", "-inf", "-.inf"}:
        return -math.inf if value.strip().startswith("-") else math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MpicError(f"{path} = {value!r}: must be a number")
    return float(value)


def _vector3(path: str, value: Any) -> np.ndarray:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        raise MpicError(f"{path} = {value!r}: must be a list of 3 numbers")
    return np.array([_number(f"{path}[{i}]", v) for i, v in enumerate(value)])


def _assign(obj: Any, data: dict, path: str) -> None:
    if not isinstance(data, dict):
        raise MpicError(f"{path or 'parameters'} = {data!r}: must be a mapping")
    fields = sorted(n for n in dir(obj) if not n.startswith("_") and not callable(getattr(obj, n)))
    for key, value in data.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise MpicError(f"{where}: unknown field; allowed: {', '.join(fields)}")
        current = getattr(obj, key)
        if isinstance(current, (ImpedanceParameters, ConstraintParameters, SolverParameters)):
            _assign(current, value, where)
            setattr(obj, key, current)
        elif key in _VECTOR3:
            setattr(obj, key, _vector3(where, value))
        elif key in _ENUMS:
            enum = _ENUMS[key]
            names = [m.name for m in enum]
            if value not in names:
                raise MpicError(f"{where} = {value!r}: must be one of {', '.join(names)}")
            setattr(obj, key, enum[value])
        elif key == "halfspaces":
            if not isinstance(value, list):
                raise MpicError(f"{where} = {value!r}: must be a list of {{n: [x, y, z], d: offset}}")
            spaces = []
            for i, h in enumerate(value):
                if not isinstance(h, dict) or set(h) != {"n", "d"}:
                    raise MpicError(f"{where}[{i}] = {h!r}: must be a mapping with keys n and d")
                spaces.append(HalfSpace(_vector3(f"{where}[{i}].n", h["n"]), _number(f"{where}[{i}].d", h["d"])))
            setattr(obj, key, spaces)
        elif key == "R":
            arr = np.asarray(value, dtype=float)
            if arr.shape != (3, 3):
                raise MpicError(f"{where} = {value!r}: must be a 3x3 matrix")
            setattr(obj, key, arr)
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


def parameters_from_dict(data: dict | None) -> MpicParameters:
    """MpicParameters with the paper's defaults, overridden by ``data``; validated (raises MpicError)."""
    params = MpicParameters()
    _assign(params, data or {}, "")
    params.validate()
    return params


def load_parameters(path: str | Path) -> MpicParameters:
    """MpicParameters from a YAML file (see the module docstring for the layout)."""
    text = Path(path).read_text()
    return parameters_from_dict(yaml.safe_load(text))


def parameters_to_dict(params: MpicParameters) -> dict:
    """The inverse of parameters_from_dict, for logging and saving next to results."""

    def vec(v: np.ndarray) -> list[float]:
        return [float(x) for x in v]

    imp, cs, so = params.impedance, params.constraints, params.solver
    return {
        "Np": params.Np,
        "R": [vec(r) for r in np.asarray(params.R)],
        "impedance": {
            "M": vec(imp.M), "D": vec(imp.D), "K": vec(imp.K), "Ts": imp.Ts,
            "discretization": imp.discretization.name,
        },
        "constraints": {
            "position_lower": vec(cs.position_lower), "position_upper": vec(cs.position_upper),
            "velocity_lower": vec(cs.velocity_lower), "velocity_upper": vec(cs.velocity_upper),
            "halfspaces": [{"n": vec(h.n), "d": h.d} for h in cs.halfspaces],
        },
        "solver": {
            "backend": so.backend.name, "max_iterations": so.max_iterations, "tolerance": so.tolerance,
            "warm_start": so.warm_start, "skip_when_inactive": so.skip_when_inactive,
            "soft_constraints": so.soft_constraints, "soft_penalty": so.soft_penalty,
        },
    }
