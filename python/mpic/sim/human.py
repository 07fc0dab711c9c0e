"""The person at the tool: scripted force profiles at the tool tip (base frame), summed."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mpic._core import MpicError

KINDS = ("step", "ramp", "bump")


@dataclass
class Push:
    """One push. step: `force` from `start` for `duration`; ramp: trapezoid rising over `rise`, held,
    falling over `rise` (total `duration`); bump: half-sine over `duration`."""

    type: str = "ramp"
    start: float = 0.0  # [s]
    duration: float = 1.0  # [s]
    rise: float = 0.5  # ramp only [s]
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)  # peak force, base frame [N]

    def validate(self, where: str) -> None:
        if self.type not in KINDS:
            raise MpicError(f"{where}.type = {self.type!r}: must be one of {', '.join(KINDS)}")
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise MpicError(f"{where}.duration = {self.duration!r}: must be finite and > 0 [s]")
        if self.type == "ramp" and not (0 < self.rise <= self.duration / 2):
            raise MpicError(f"{where}.rise = {self.rise!r}: must be in (0, duration / 2] [s]")

    def shape(self, t: np.ndarray) -> np.ndarray:
        x = t - self.start
        inside = (x >= 0) & (x <= self.duration)
        if self.type == "step":
            s = inside.astype(float)
        elif self.type == "ramp":
            s = np.clip(np.minimum(x, self.duration - x) / self.rise, 0.0, 1.0) * inside
        else:
            s = np.sin(np.pi * np.clip(x / self.duration, 0, 1)) * inside
        return s


def force_profile(pushes: list[Push], t: np.ndarray) -> np.ndarray:
    """(N, 3) force at the sample times t (N,) [N]."""
    f = np.zeros((len(t), 3))
    for p in pushes:
        f += p.shape(t)[:, None] * np.asarray(p.force, dtype=float)[None, :]
    return f
