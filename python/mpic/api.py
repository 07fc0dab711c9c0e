"""The Python face of the two classes users drive by hand: the C++ `Controller` and `Mpic` with
allocating convenience cycles (`step`) and a `Controller.reset` whose velocity, torque and orientation
are optional. Subclasses, not patches: everything else is the C++ class itself, and the real-time path
(`update` into preallocated objects) is untouched."""

from __future__ import annotations

import numpy as np

import mpic._core as _core


def _fill_preview(target, horizon: int, **previews) -> None:
    """Sets target.p_d / v_d / a_d (3, Np) from a (3,) sample held over the horizon or an (Np, 3) preview;
    None leaves a field as it is."""
    for name, value in previews.items():
        if value is None:
            continue
        arr = np.asarray(value, dtype=float)
        if arr.shape == (3,):
            arr = np.tile(arr, (horizon, 1))
        if arr.shape != (horizon, 3):
            raise _core.MpicError(f"{name} = array of shape {arr.shape}: must have shape (3,) or (Np, 3) = "
                                  f"({horizon}, 3)")
        setattr(target, name, np.ascontiguousarray(arr.T))


class Mpic(_core.Mpic):
    __doc__ = _core.Mpic.__doc__

    def step(self, f_ext, p_d, v_d=None, a_d=None) -> _core.MpicOutput:
        """Convenience cycle (allocates; use update() in a real-time loop).

        f_ext: (3,) [N]; p_d, v_d, a_d: a (3,) sample held over the horizon or an (Np, 3) preview
        [m, m/s, m/s²]; v_d and a_d default to zero. Returns the MpicOutput.
        """
        inp = self.make_input()
        inp.f_ext = np.asarray(f_ext, dtype=float)
        _fill_preview(inp, self.horizon, p_d=p_d, v_d=v_d, a_d=a_d)
        out = self.make_output()
        self.update(inp, out)
        return out


class Controller(_core.Controller):
    __doc__ = _core.Controller.__doc__

    def reset(self, t, q, qd=None, tau_applied=None, R_d=None) -> None:
        """Bumpless start from the measured state (qd defaults to zero; with tau_applied the first torque
        equals it); the reference used by step() holds the pose at this reset (R_d: another orientation)."""
        qd = np.zeros(len(q)) if qd is None else qd
        if tau_applied is None:
            super().reset(float(t), q, qd)
        else:
            super().reset(float(t), q, qd, tau_applied)
        self._step_reference = self.make_reference()
        if R_d is not None:
            self._step_reference.R_d = np.asarray(R_d, dtype=float)

    def step(self, t, q, qd, wrench=None, p_d=None, v_d=None, a_d=None, R_d=None) -> _core.ControllerOutput:
        """Convenience cycle (allocates; use update() with a preallocated reference and output in a loop).

        t [s]; q (6,) [rad]; qd (6,) [rad/s]; wrench (6,) [N, N m] as the F/T sensor reads it (default zero);
        p_d, v_d, a_d: (3,) held over the horizon or (Np, 3) [m, m/s, m/s²]; R_d (3, 3): orientation to hold
        (default: the one at reset). Returns the ControllerOutput.
        """
        ref = getattr(self, "_step_reference", None)
        if ref is None:
            ref = self._step_reference = self.make_reference()
        _fill_preview(ref, self.horizon, p_d=p_d, v_d=v_d, a_d=a_d)
        if R_d is not None:
            ref.R_d = np.asarray(R_d, dtype=float)
        out = self.make_output()
        self.update(float(t), q, qd, np.zeros(6) if wrench is None else wrench, ref, out)
        return out
