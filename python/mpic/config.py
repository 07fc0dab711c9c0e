"""Parameters from YAML or a dict, with the C++ field names; validated once at load time.

Every parameter struct describes its own fields (``Struct.FIELDS``: name, kind, shape, unit, range,
default, doc — generated from the one table per struct in the C++ headers), and loading, dumping and the
docs' parameter reference walks that description; nothing here names a field.

``MpicParameters`` (the MPIC alone)::

    Np: 10
    impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50], discretization: zoh}
    R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    constraints:
      position_upper: [0.01, .inf, .inf]
      halfspaces: [{n: [1, 1, 0], d: 0.02}]
    solver: {backend: dual, soft_constraints: true}

``ControllerParameters`` (the whole controller) nest the above under ``mpic``::

    period: 0.002                  # the control period, every stage [s]
    mpic: {Np: 10, constraints: {position_upper: [0.01, .inf, .inf]}}
    cartesian_law: mpic            # mpic | impedance | clamped_impedance
    joint_tracker: adrc            # adrc | computed_torque
    adrc: {r0: 20, h0: 0.1, omega0: 90, omega_c: 30, td_velocity_feedforward: true}
    joint_map: {damping_max: 0.05, orientation: {K: [20, 20, 20]}}
    wrench: {tool_mass: 0.6, tool_com: [0, 0, 0.08], cutoff_frequency: 50}
    torque_limit: [150, 150, 150, 28, 28, 28]   # or omit for the URDF's

A per-joint vector (6 entries) may be given as one number for all joints. Numbers may be written as
YAML reads them (``2e-3`` and ``.inf`` included).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mpic._core import ControllerParameters, MpicError, MpicParameters

# Fields that were renamed or moved, so an old configuration gets a pointer instead of "unknown field".
MOVED = {
    "mpic.impedance.Ts": "period (the control period, top level of the controller parameters)",
    "impedance.Ts": "the period argument of Mpic / ImpedanceModel (controller: period)",
    "adrc.omega_o": "adrc.omega0",
    "omega_o": "omega0",
}
# Fields and choices that were removed, with why, so an old configuration learns it instead of a bare refusal.
REMOVED_FIELDS = {"solver.tolerance": "ProxQP's tolerance, removed with that backend (docs/solvers.md)"}
REMOVED_CHOICES = {"proxqp": "the ProxQP backend was removed: it could not tell an infeasible problem within a "
                             "bounded time; see docs/solvers.md"}


def fmt(value: Any) -> str:
    """A number as the C++ messages write it (the shortest form that reads back: -2, not -2.0)."""
    if isinstance(value, float) and math.isfinite(value):
        for digits in (15, 17):
            text = f"{value:.{digits}g}"
            if float(text) == value:
                return text
    if isinstance(value, list | tuple):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return repr(value)


def number(path: str, value: Any, integer: bool = False) -> float:
    if isinstance(value, str):
        text = value.strip().lower()
        if text in {"inf", "+inf", ".inf", "+.inf", "-inf", "-.inf"}:
            return -math.inf if text.startswith("-") else math.inf
        try:  # YAML 1.1 reads 2e-3 (no dot) as a string
            value = float(text)
        except ValueError:
            pass
    if integer:
        if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value):
            raise MpicError(f"{path} = {value!r}: must be an integer")
        return int(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MpicError(f"{path} = {value!r}: must be a number")
    return float(value)


def _array(path: str, value: Any, shape: tuple) -> np.ndarray:
    if len(shape) == 2:
        rows = value if isinstance(value, list | tuple) else None
        if rows is None or len(rows) != shape[0] or any(not isinstance(r, list | tuple) or len(r) != shape[1]
                                                        for r in rows):
            raise MpicError(f"{path} = {value!r}: must be a {shape[0]}x{shape[1]} matrix (a list of lists)")
        return np.array([[number(f"{path}[{i}][{j}]", x) for j, x in enumerate(r)] for i, r in enumerate(rows)])
    if shape[0] < 0:  # a per-joint field (torque_limit, adrc.omega0): one number, or one per joint (checked later)
        if value is None or (isinstance(value, list | tuple) and len(value) == 0):
            return np.zeros(0)
        if not isinstance(value, list | tuple | np.ndarray):
            return np.array([number(path, value)])
        return np.array([number(f"{path}[{i}]", v) for i, v in enumerate(value)])
    n = shape[0]
    if value is None:
        raise MpicError(f"{path} = {value!r}: must be a list of {n} numbers")
    per_joint = n == 6
    if per_joint and not isinstance(value, list | tuple | np.ndarray):
        return np.full(n, number(path, value))
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != n:
        extra = " (or one number for all joints)" if per_joint else ""
        raise MpicError(f"{path} = {value!r}: must be a list of {n} numbers{extra}")
    return np.array([number(f"{path}[{i}]", v) for i, v in enumerate(value)])


def _value(field: dict, current: Any, value: Any, where: str) -> Any:
    kind = field["kind"]
    if kind == "struct":
        _assign(current, value, where)
        return current
    if kind == "enum":
        names = list(field["type"].__members__)
        if value not in names:
            why = f" ({REMOVED_CHOICES[value]})" if isinstance(value, str) and value in REMOVED_CHOICES else ""
            raise MpicError(f"{where} = {value!r}: must be one of {', '.join(names)}{why}")
        return field["type"].__members__[value]
    if kind == "list":
        cls = field["type"]
        keys = [f["name"] for f in cls.FIELDS]
        if not isinstance(value, list):
            raise MpicError(f"{where} = {value!r}: must be a list of {{{', '.join(keys)}}} mappings")
        items = []
        for i, item in enumerate(value):
            if isinstance(item, cls):
                items.append(item)
                continue
            if not isinstance(item, dict) or set(item) != set(keys):
                raise MpicError(f"{where}[{i}] = {item!r}: must be a mapping with the keys {', '.join(keys)}")
            obj = cls()
            _assign(obj, item, f"{where}[{i}]")
            items.append(obj)
        return items
    if kind in ("vector", "matrix"):
        return _array(where, value, field["shape"])
    if kind == "bool":
        if not isinstance(value, bool):
            raise MpicError(f"{where} = {value!r}: must be true or false")
        return value
    return number(where, value, integer=kind == "int")


def _entry(table: dict[str, str], where: str) -> str | None:
    """The entry of `table` for the field at `where` (its full path or a trailing part of it), if any."""
    return next((text for old, text in table.items() if where == old or where.endswith("." + old)), None)


def _assign(obj: Any, data: Any, path: str) -> None:
    """Sets the fields of `obj` named in `data`; every message names the field as `path.field[i]`."""
    if not isinstance(data, dict):
        raise MpicError(f"{path or 'parameters'} = {data!r}: must be a mapping")
    fields = {f["name"]: f for f in type(obj).FIELDS}
    for key, value in data.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            moved, removed = _entry(MOVED, where), _entry(REMOVED_FIELDS, where)
            hint = (f"; moved to {moved}" if moved else f"; {removed}" if removed
                    else f"; allowed: {', '.join(fields)}")
            raise MpicError(f"{where}: unknown field{hint}")
        setattr(obj, key, _value(fields[key], getattr(obj, key), value, where))


def to_dict(obj: Any) -> dict:
    """Every field of a parameter struct as plain YAML-ready values (the inverse of the loaders)."""
    out: dict[str, Any] = {}
    for field in type(obj).FIELDS:
        name, kind = field["name"], field["kind"]
        value = getattr(obj, name)
        if kind == "struct":
            out[name] = to_dict(value)
        elif kind == "enum":
            out[name] = value.name
        elif kind == "list":
            out[name] = [to_dict(v) for v in value]
        elif kind in ("vector", "matrix"):
            out[name] = np.asarray(value, dtype=float).tolist()
        else:
            out[name] = value
    return out


def assign(obj: Any, data: dict | None, path: str = "") -> Any:
    """Overrides fields of `obj` from `data` (nested mappings for nested structs) and validates; messages
    name each field as `path.field`. Returns `obj`."""
    _assign(obj, data or {}, path)
    obj.validate(path)
    return obj


def read_yaml(path: str | Path, what: str = "file") -> Any:
    """YAML from a file, every failure as one MpicError naming the file (missing, unreadable, malformed)."""
    p = Path(path)
    if not p.is_file():
        raise MpicError(f"{what} = {str(path)!r}: no such file")
    try:
        return yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise MpicError(f"{what} = {str(path)!r}: malformed YAML at{where}: {problem}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MpicError(f"{what} = {str(path)!r}: cannot be read ({e})") from None


def parameters_from_dict(data: dict | None) -> MpicParameters:
    """MpicParameters with the paper's defaults, overridden by ``data``; validated (raises MpicError)."""
    return assign(MpicParameters(), data)


def load_parameters(path: str | Path) -> MpicParameters:
    """MpicParameters from a YAML file (see the module docstring for the layout)."""
    return parameters_from_dict(read_yaml(path, "parameters"))


def parameters_to_dict(params: MpicParameters) -> dict:
    """The inverse of parameters_from_dict, for logging and saving next to results."""
    return to_dict(params)


def controller_parameters_from_dict(data: dict | None) -> ControllerParameters:
    """ControllerParameters with the defaults, overridden by ``data``; validated (raises MpicError)."""
    return assign(ControllerParameters(), data)


def load_controller_parameters(path: str | Path) -> ControllerParameters:
    """ControllerParameters from a YAML file (see the module docstring)."""
    return controller_parameters_from_dict(read_yaml(path, "parameters"))


def controller_parameters_to_dict(params: ControllerParameters) -> dict:
    """The inverse of controller_parameters_from_dict."""
    return to_dict(params)
