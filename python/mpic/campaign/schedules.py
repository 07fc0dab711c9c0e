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
    `stiffness` [N/m] and `damping` [N s/m] (the other axes keep the scenario's), reached over a draw of `ramp` [s]."""

    count: Dist = field(default_factory=lambda: _default("integer", [0, 3]))
    stiffness: Dist = field(default_factory=lambda: _default("log_uniform", [100.0, 2000.0]))
    damping: Dist = field(default_factory=lambda: _default("log_uniform", [20.0, 200.0]))
    ramp: Dist = field(default_factory=lambda: _default("uniform", [0.0, 0.5]))
    start: Dist = field(default_factory=lambda: _default("uniform", [0.2, -0.3]))
    axes: list = field(default_factory=lambda: [0, 1])

    KEYS = ("count", "stiffness", "damping", "ramp", "start", "axes")

    @classmethod
    def parse(cls, where: str, data: Any) -> ImpedanceDraw:
        from mpic.campaign.spec import _choices, _keys, parse_dist

        data = _keys(where, data, cls.KEYS)
        out = cls()
        for key in ("count", "stiffness", "damping", "ramp", "start"):
            if key in data:
                setattr(out, key, parse_dist(f"{where}.{key}", data[key], positive=key in ("stiffness", "damping"),
                                             time=key == "start"))
        out.axes = _choices(f"{where}.axes", data.get("axes"), (0, 1, 2), out.axes)
        return out

    def draw(self, rng: np.random.Generator, duration: float, K: list, D: list) -> list[dict]:
        """The changes, in time order, from the scenario's gains K, D (3 each)."""
        from mpic.campaign.spec import draw_time

        changes, k, d = [], list(K), list(D)
        for _ in range(int(self.count.draw(rng))):
            for a in self.axes:
                k[int(a)] = round(float(self.stiffness.draw(rng)), 3)
                d[int(a)] = round(float(self.damping.draw(rng)), 3)
            changes.append({"time": draw_time(self.start, rng, duration), "K": list(k), "D": list(d),
                            "ramp": max(0.0, round(float(self.ramp.draw(rng)), 4))})
        return sorted(changes, key=lambda c: c["time"])
