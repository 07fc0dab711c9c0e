"""A campaign's random impedance schedules (spec key `impedance`): changes of the stiffness and damping while the
episode runs, each reached over a ramp (the scenario's impedance_changes), for the passivity campaign."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from mpic.campaign.spec import Dist


def _default(kind: str, args: list) -> Dist:
    from mpic.campaign.spec import Dist

    return Dist(kind, args)


@dataclass
class ImpedanceDraw:
    """`count` impedance changes, each at a time drawn from `start` [s], setting K and D on each of `axes` to a draw of
    `stiffness` [N/m] and `damping` [N s/m] (the other axes keep the scenario's), reached over a draw of `ramp` [s].
    And with probability `in_phase` for each of the episode's pushes, the adversary's pair: the stiffness raised during
    the push's second quarter (to the larger of two draws: the arm driven back against the person) and lowered 0.2-0.5
    s after it ends (to the smaller of two: pushed out again cheaply by the next one), the way to pump energy into a
    person."""

    count: Dist = field(default_factory=lambda: _default("integer", [0, 3]))
    stiffness: Dist = field(default_factory=lambda: _default("log_uniform", [100.0, 2000.0]))
    damping: Dist = field(default_factory=lambda: _default("log_uniform", [20.0, 200.0]))
    ramp: Dist = field(default_factory=lambda: _default("uniform", [0.0, 0.5]))
    start: Dist = field(default_factory=lambda: _default("uniform", [0.2, -0.3]))
    axes: list = field(default_factory=lambda: [0, 1])
    in_phase: float = 0.0

    KEYS = ("count", "stiffness", "damping", "ramp", "start", "axes", "in_phase")

    @classmethod
    def parse(cls, where: str, data: Any) -> ImpedanceDraw:
        from mpic.campaign.spec import _choices, _keys, _probability, parse_dist

        data = _keys(where, data, cls.KEYS)
        out = cls()
        for key in ("count", "stiffness", "damping", "ramp", "start"):
            if key in data:
                setattr(out, key, parse_dist(f"{where}.{key}", data[key], positive=key in ("stiffness", "damping"),
                                             time=key == "start"))
        out.axes = _choices(f"{where}.axes", data.get("axes"), (0, 1, 2), out.axes)
        out.in_phase = _probability(f"{where}.in_phase", data.get("in_phase"), out.in_phase)
        return out

    def draw(self, rng: np.random.Generator, duration: float, K: list, D: list, pushes: list) -> list[dict]:
        """The changes, in time order, from the scenario's gains K, D (3 each) and the episode's pushes."""
        from mpic.campaign.spec import draw_time

        changes, k, d = [], list(K), list(D)

        def change(t: float, pick) -> None:
            for a in self.axes:
                k[int(a)] = round(float(pick(self.stiffness.draw(rng), self.stiffness.draw(rng))), 3)
                d[int(a)] = round(float(self.damping.draw(rng)), 3)
            changes.append({"time": round(t, 4), "K": list(k), "D": list(d),
                            "ramp": max(0.0, round(float(self.ramp.draw(rng)), 4))})

        for _ in range(int(self.count.draw(rng))):
            change(draw_time(self.start, rng, duration), lambda a, _b: a)
        for p in pushes:
            if rng.random() < self.in_phase:
                change(p["start"] + p["duration"] * rng.uniform(0.25, 0.5), max)
                change(p["start"] + p["duration"] + rng.uniform(0.2, 0.5), min)
        return sorted((c for c in changes if c["time"] < duration), key=lambda c: c["time"])
