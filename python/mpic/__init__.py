"""mpic: model predictive impedance control (MPIC) with ADRC for safe physical HRI.

The controller runs in the C++ core (``mpic._core``); this package re-exports it and adds
configuration loading and robot-model helpers.
"""

from __future__ import annotations

import numpy as _np

from mpic._convert import accept_sequences
from mpic._core import (
    CartesianCommand,
    ConstraintParameters,
    Discretization,
    HalfSpace,
    ImpedanceController,
    ImpedanceModel,
    ImpedanceParameters,
    Mpic,
    MpicError,
    MpicInput,
    MpicOutput,
    MpicParameters,
    QpBackend,
    RobotModel,
    SolverInfo,
    SolverParameters,
    Status,
    is_solved,
)
from mpic.config import load_parameters, parameters_from_dict, parameters_to_dict
from mpic.robots import example_robot_urdf, load_robot

accept_sequences(CartesianCommand, ConstraintParameters, HalfSpace, ImpedanceController, ImpedanceModel,
                 ImpedanceParameters, Mpic, MpicInput, MpicParameters, RobotModel, SolverParameters)


def _step(self: Mpic, f_ext, p_d, v_d=None, a_d=None) -> MpicOutput:
    """Convenience cycle (allocates; use update() in a real-time loop).

    f_ext: (3,) [N]; p_d, v_d, a_d: a (3,) sample held over the horizon or an (Np, 3) preview
    [m, m/s, m/s²]; v_d and a_d default to zero. Returns the MpicOutput.
    """
    inp = self.make_input()
    inp.f_ext = _np.asarray(f_ext, dtype=float)
    for name, value in (("p_d", p_d), ("v_d", v_d), ("a_d", a_d)):
        if value is None:
            continue
        arr = _np.asarray(value, dtype=float)
        if arr.shape == (3,):
            arr = _np.tile(arr, (self.horizon, 1))
        if arr.shape != (self.horizon, 3):
            raise MpicError(f"{name} = array of shape {arr.shape}: must have shape (3,) or (Np, 3) = "
                            f"({self.horizon}, 3)")
        setattr(inp, name, _np.ascontiguousarray(arr.T))
    out = self.make_output()
    self.update(inp, out)
    return out


Mpic.step = _step

__all__ = [
    "CartesianCommand",
    "ConstraintParameters",
    "Discretization",
    "HalfSpace",
    "ImpedanceController",
    "ImpedanceModel",
    "ImpedanceParameters",
    "Mpic",
    "MpicError",
    "MpicInput",
    "MpicOutput",
    "MpicParameters",
    "QpBackend",
    "RobotModel",
    "SolverInfo",
    "SolverParameters",
    "Status",
    "example_robot_urdf",
    "is_solved",
    "load_parameters",
    "load_robot",
    "parameters_from_dict",
    "parameters_to_dict",
]
