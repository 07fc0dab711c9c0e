"""mpic: model predictive impedance control (MPIC) with ADRC for safe physical HRI.

The controller runs in the C++ core (``mpic._core``); this package re-exports it and adds
configuration loading and robot-model helpers.
"""

from __future__ import annotations

import numpy as _np

from mpic._convert import accept_sequences
from mpic._core import (
    INPUT_FROZEN,
    INPUT_ORIENTATION,
    INPUT_POSITION,
    INPUT_REFERENCE,
    INPUT_TIME,
    INPUT_VELOCITY,
    INPUT_WRENCH,
    Adrc,
    AdrcParameters,
    CartesianCommand,
    CartesianLaw,
    ComputedTorque,
    ComputedTorqueParameters,
    ConstraintParameters,
    Controller,
    ControllerOutput,
    ControllerParameters,
    ControllerReference,
    ControllerStatus,
    Discretization,
    ExtendedStateObserver,
    FaultReason,
    HalfSpace,
    ImpedanceController,
    ImpedanceModel,
    ImpedanceParameters,
    JointCommand,
    JointMap,
    JointMapInfo,
    JointMapParameters,
    JointTrackerInput,
    JointTrackerOutput,
    JointTrackerType,
    Mpic,
    MpicError,
    MpicInput,
    MpicOutput,
    MpicParameters,
    NormPolytope,
    OrientationParameters,
    QpBackend,
    RobotModel,
    SafetyParameters,
    SolverInfo,
    SolverParameters,
    Status,
    TrackingDifferentiator,
    WrenchParameters,
    fhan,
    is_solved,
    rotation_exp,
    rotation_log,
)
from mpic.config import (
    controller_parameters_from_dict,
    controller_parameters_to_dict,
    load_controller_parameters,
    load_parameters,
    parameters_from_dict,
    parameters_to_dict,
)
from mpic.robots import example_robot_urdf, load_robot

accept_sequences(CartesianCommand, ConstraintParameters, HalfSpace, ImpedanceController, ImpedanceModel,
                 ImpedanceParameters, Mpic, MpicInput, MpicParameters, RobotModel, SolverParameters, Adrc,
                 AdrcParameters, ComputedTorque, ComputedTorqueParameters, Controller, ControllerParameters,
                 ControllerReference, ExtendedStateObserver, JointMap, JointMapParameters, JointTrackerInput,
                 OrientationParameters, TrackingDifferentiator, WrenchParameters, SafetyParameters)


def _fill_preview(target, horizon: int, **previews) -> None:
    """Sets target.p_d / v_d / a_d (3, Np) from a (3,) sample held over the horizon or an (Np, 3) preview;
    None leaves a field as it is."""
    for name, value in previews.items():
        if value is None:
            continue
        arr = _np.asarray(value, dtype=float)
        if arr.shape == (3,):
            arr = _np.tile(arr, (horizon, 1))
        if arr.shape != (horizon, 3):
            raise MpicError(f"{name} = array of shape {arr.shape}: must have shape (3,) or (Np, 3) = "
                            f"({horizon}, 3)")
        setattr(target, name, _np.ascontiguousarray(arr.T))


def _step(self: Mpic, f_ext, p_d, v_d=None, a_d=None) -> MpicOutput:
    """Convenience cycle (allocates; use update() in a real-time loop).

    f_ext: (3,) [N]; p_d, v_d, a_d: a (3,) sample held over the horizon or an (Np, 3) preview
    [m, m/s, m/s²]; v_d and a_d default to zero. Returns the MpicOutput.
    """
    inp = self.make_input()
    inp.f_ext = _np.asarray(f_ext, dtype=float)
    _fill_preview(inp, self.horizon, p_d=p_d, v_d=v_d, a_d=a_d)
    out = self.make_output()
    self.update(inp, out)
    return out


Mpic.step = _step


def _controller_step(self: Controller, t, q, qd, wrench=None, p_d=None, v_d=None, a_d=None, R_d=None):
    """Convenience cycle (allocates; use update() with a preallocated reference and output in a loop).

    t [s]; q (6,) [rad]; qd (6,) [rad/s]; wrench (6,) [N, N m] as the F/T sensor reads it (default zero);
    p_d, v_d, a_d: (3,) held over the horizon or (Np, 3) [m, m/s, m/s²]; R_d (3, 3): orientation to hold
    (default: the one at reset). Returns the ControllerOutput.
    """
    ref = getattr(self, "_step_reference", None)
    if ref is None:
        ref = self.make_reference()
        self._step_reference = ref
    _fill_preview(ref, self.horizon, p_d=p_d, v_d=v_d, a_d=a_d)
    if R_d is not None:
        ref.R_d = _np.asarray(R_d, dtype=float)
    out = self.make_output()
    w = _np.zeros(6) if wrench is None else _np.asarray(wrench, dtype=float)
    self.update(float(t), _np.asarray(q, dtype=float), _np.asarray(qd, dtype=float), w, ref, out)
    return out


def _controller_reset(self: Controller, t, q, qd=None, tau_applied=None, R_d=None):
    """Bumpless start from the measured state; the reference used by step() starts at FK(q)."""
    q = _np.asarray(q, dtype=float)
    qd = _np.zeros(6) if qd is None else _np.asarray(qd, dtype=float)
    if tau_applied is None:
        _controller_reset_raw(self, float(t), q, qd)
    else:
        _controller_reset_raw(self, float(t), q, qd, _np.asarray(tau_applied, dtype=float))
    ref = self.make_reference()  # holds the pose at this reset
    if R_d is not None:
        ref.R_d = _np.asarray(R_d, dtype=float)
    self._step_reference = ref


_controller_reset_raw = Controller.reset
Controller.reset = _controller_reset
Controller.step = _controller_step

__all__ = [
    "Adrc",
    "AdrcParameters",
    "CartesianLaw",
    "ComputedTorque",
    "ComputedTorqueParameters",
    "Controller",
    "ControllerOutput",
    "ControllerParameters",
    "ControllerReference",
    "ControllerStatus",
    "ExtendedStateObserver",
    "FaultReason",
    "NormPolytope",
    "SafetyParameters",
    "INPUT_FROZEN",
    "INPUT_ORIENTATION",
    "INPUT_POSITION",
    "INPUT_REFERENCE",
    "INPUT_TIME",
    "INPUT_VELOCITY",
    "INPUT_WRENCH",
    "JointCommand",
    "JointMap",
    "JointMapInfo",
    "JointMapParameters",
    "JointTrackerInput",
    "JointTrackerOutput",
    "JointTrackerType",
    "OrientationParameters",
    "TrackingDifferentiator",
    "WrenchParameters",
    "controller_parameters_from_dict",
    "controller_parameters_to_dict",
    "fhan",
    "load_controller_parameters",
    "rotation_exp",
    "rotation_log",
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
