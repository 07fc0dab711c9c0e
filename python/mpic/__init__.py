"""mpic: model predictive impedance control (MPIC) with ADRC for safe physical HRI.

The controller runs in the C++ core (``mpic._core``); this package re-exports it and adds
configuration loading and robot-model helpers.
"""

from __future__ import annotations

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
