"""Sensor faults injected between the plant and the controller: what a broken F/T sensor or joint encoder
would report. The plant itself is never touched; only what the controller reads."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mpic._core import MpicError

KINDS = ("wrench_nan", "wrench_inf", "wrench_spike", "wrench_stuck", "joint_offset", "joint_frozen")


@dataclass
class Fault:
    """One fault from `start` for `duration`. wrench_*: on wrench component `channel` (0-5; stuck freezes all
    six); wrench_spike adds `magnitude` [N or N m]; joint_offset adds `magnitude` [rad] to joint `channel`;
    joint_frozen repeats the last q and q̇ read before the fault."""

    type: str = "wrench_nan"
    start: float = 0.0  # [s]
    duration: float = 0.01  # [s]
    channel: int = 0  # wrench component 0-5 or joint 0-5
    magnitude: float = 0.0  # [N, N m or rad]

    def validate(self, where: str) -> None:
        if self.type not in KINDS:
            raise MpicError(f"{where}.type = {self.type!r}: must be one of {', '.join(KINDS)}")
        if not (math.isfinite(self.start) and self.start >= 0):
            raise MpicError(f"{where}.start = {self.start!r}: must be finite and >= 0 [s]")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise MpicError(f"{where}.duration = {self.duration!r}: must be finite and > 0 [s]")
        if not 0 <= self.channel <= 5:
            raise MpicError(f"{where}.channel = {self.channel!r}: must be in 0…5")
        if not math.isfinite(self.magnitude):
            raise MpicError(f"{where}.magnitude = {self.magnitude!r}: must be finite")


class FaultInjector:
    """Applies a list of faults to the readings of cycle k (sample times t)."""

    def __init__(self, faults: list[Fault], t: np.ndarray):
        self.faults = faults
        self.active = [(t >= f.start) & (t < f.start + f.duration) for f in faults]
        self.any = np.any(self.active, axis=0) if faults else np.zeros(len(t), dtype=bool)
        self._held: list[tuple | None] = [None] * len(faults)

    def apply(self, k: int, q: np.ndarray, qd: np.ndarray, wrench: np.ndarray):
        """(q, qd, wrench) as the controller reads them at cycle k (copies where changed)."""
        if not self.any[k]:
            self._held = [None] * len(self.faults)
            return q, qd, wrench
        q, qd, wrench = q.copy(), qd.copy(), wrench.copy()
        for i, f in enumerate(self.faults):
            if not self.active[i][k]:
                self._held[i] = None
                continue
            if self._held[i] is None:
                self._held[i] = (q.copy(), qd.copy(), wrench.copy())
            hq, hqd, hw = self._held[i]
            if f.type == "wrench_nan":
                wrench[f.channel] = math.nan
            elif f.type == "wrench_inf":
                wrench[f.channel] = math.inf
            elif f.type == "wrench_spike":
                wrench[f.channel] += f.magnitude
            elif f.type == "wrench_stuck":
                wrench[:] = hw
            elif f.type == "joint_offset":
                q[f.channel] += f.magnitude
            elif f.type == "joint_frozen":
                q[:], qd[:] = hq, hqd
        return q, qd, wrench
