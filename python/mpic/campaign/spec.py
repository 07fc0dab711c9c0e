"""A campaign spec: a base scenario, distributions over its fields, the pushes, bound and faults to draw.

YAML, every key optional except `scenario`:

    name: safety
    description: ...
    scenario: rectangle_hri          # a built-in scenario (mpic list) or a YAML path
    seed: 0                          # the campaign seed
    episodes: 1000                   # the default of --episodes
    duration: 4.0                    # simulated seconds per episode
    law: mpic                        # mpic | impedance | clamped_impedance
    set: {plant.timestep: 0.001}     # fixed for every episode (dotted names as --set)
    fields:                          # drawn per episode (dotted names as --set; key[i] for one element)
      plant.tool.mass: {uniform: [0.6, 1.4], scale: true}     # scale: times the scenario's own value
      controller.mpic.impedance.K[2]: {log_uniform: [10, 1000]}
    pushes: {...}                    # random pushes by the person (PushDraw)
    bound: {...}                     # a random position bound (BoundDraw)
    wall: {...}                      # that bound moving as a wall (WallDraw; needs bound)
    faults: {...}                    # a random sensor fault (FaultDraw)
    impedance: {...}                 # random impedance changes while it runs (ImpedanceDraw)
    record: [max_tcp_speed_mps, ...] # the summary fields kept per episode (default: all)

Distributions: {uniform: [lo, hi]}, {log_uniform: [lo, hi]}, {normal: [mean, std]}, {choice: [a, b, ...]},
{integer: [lo, hi]} (both inclusive); `size: n` draws a list of n, `scale: true` multiplies the scenario's
value. Times in pushes and faults may be negative: seconds before the episode's end.

Every field, and each of pushes, bound, faults and impedance, draws from its own generator seeded with (campaign seed,
episode, crc32 of its name): episode i is reproducible alone, and adding a field changes no other's draws.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mpic._core import MpicError
from mpic.campaign.draws import INDEXED_KEY, base_value, draw_episode, overrides_of, yaml_value
from mpic.config import read_yaml
from mpic.sim.faults import KINDS as FAULT_KINDS
from mpic.sim.human import KINDS as PUSH_KINDS
from mpic.sim.scenario import LAWS, Scenario, load_scenario

DIST_KINDS = ("uniform", "log_uniform", "normal", "choice", "integer")


def builtin_specs() -> dict[str, Path]:
    folder = Path(__file__).with_name("specs")
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def _fail(where: str, value: Any, allowed: str) -> MpicError:
    text = json.dumps(value, default=str) if not isinstance(value, str) else repr(value)
    return MpicError(f"{where} = {text}: {allowed}")


def _keys(where: str, data: Any, allowed: tuple[str, ...]) -> dict:
    if not isinstance(data, dict):
        raise _fail(where, data, "must be a mapping")
    for k in data:
        if k not in allowed:
            raise MpicError(f"{where}.{k}: unknown key; known: {', '.join(allowed)}")
    return data


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(where, value, "must be a finite number")
    return float(value)


@dataclass
class Dist:
    """One distribution over a scalar (or, with size, a list of independent draws)."""

    kind: str
    args: list
    scale: bool = False
    size: int | None = None

    def draw(self, rng: np.random.Generator, base: Any = None) -> Any:
        n = self.size
        if self.kind == "uniform":
            x = rng.uniform(self.args[0], self.args[1], size=n)
        elif self.kind == "log_uniform":
            x = np.exp(rng.uniform(math.log(self.args[0]), math.log(self.args[1]), size=n))
        elif self.kind == "normal":
            x = rng.normal(self.args[0], self.args[1], size=n)
        elif self.kind == "integer":
            x = rng.integers(int(self.args[0]), int(self.args[1]) + 1, size=n)
        else:
            picks = rng.integers(0, len(self.args), size=n)
            return [self.args[int(k)] for k in picks] if n is not None else self.args[int(picks)]
        if self.scale:
            x = np.asarray(base, dtype=float) * x
        return x.tolist() if isinstance(x, np.ndarray) else (int(x) if self.kind == "integer" else float(x))


def parse_dist(where: str, data: Any, positive: bool = False, time: bool = False) -> Dist:
    """A distribution from its YAML mapping; errors name `where` and the key. A time's bounds may be negative
    (seconds before the end), so their order is checked once the episode's length is known."""
    data = _keys(where, data, DIST_KINDS + ("scale", "size"))
    kinds = [k for k in data if k in DIST_KINDS]
    if len(kinds) != 1:
        raise _fail(where, data, f"must have exactly one of {', '.join(DIST_KINDS)}")
    kind = kinds[0]
    args = data[kind]
    at = f"{where}.{kind}"
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise _fail(at, args, "must be a non-empty list")
    else:
        if not isinstance(args, list) or len(args) != 2:
            raise _fail(at, args, "must be a list of two numbers")
        a, b = (_number(f"{at}[{k}]", x) for k, x in enumerate(args))
        if kind == "normal" and not b > 0:
            raise _fail(at, args, "the standard deviation (second) must be > 0")
        if kind in ("uniform", "log_uniform", "integer") and not a <= b and not time:
            raise _fail(at, args, "must be [lo, hi] with lo <= hi")
        if kind == "log_uniform" and not a > 0:
            raise _fail(at, args, "must be > 0 (log-uniform)")
        if kind == "integer" and (a != int(a) or b != int(b)):
            raise _fail(at, args, "must be integers")
        if positive and kind != "normal" and a < 0:
            raise _fail(at, args, "must be >= 0")
        args = [a, b]
    scale = data.get("scale", False)
    if not isinstance(scale, bool):
        raise _fail(f"{where}.scale", scale, "must be true or false")
    size = data.get("size")
    if size is not None and (isinstance(size, bool) or not isinstance(size, int) or size < 1):
        raise _fail(f"{where}.size", size, "must be an integer >= 1")
    return Dist(kind, args, scale, size)


def _choices(where: str, data: Any, allowed: tuple, default: list) -> list:
    if data is None:
        return list(default)
    if not isinstance(data, list) or not data or any(x not in allowed for x in data):
        raise _fail(where, data, f"must be a non-empty list of {', '.join(map(str, allowed))}")
    return list(data)


def _probability(where: str, value: Any, default: float) -> float:
    if value is None:
        return default
    p = _number(where, value)
    if not 0 <= p <= 1:
        raise _fail(where, value, "must be in [0, 1]")
    return p


@dataclass
class PushDraw:
    """`count` pushes, each of a kind from `kinds`, magnitude `force` [N] along a random unit direction (straight
    up with probability `up_share`; or always along `direction`), from `start` for `duration` [s]."""

    count: Dist = field(default_factory=lambda: Dist("integer", [0, 2]))
    force: Dist = field(default_factory=lambda: Dist("uniform", [0.0, 150.0]))
    up_share: float = 0.2
    direction: list | None = None
    kinds: list = field(default_factory=lambda: list(PUSH_KINDS))
    start: Dist = field(default_factory=lambda: Dist("uniform", [0.2, -0.6]))
    duration: Dist = field(default_factory=lambda: Dist("uniform", [0.1, 1.2]))
    rise: float = 0.2  # ramp: at most this, and at most half the duration [s]

    KEYS = ("count", "force", "up_share", "direction", "kinds", "start", "duration", "rise")

    @classmethod
    def parse(cls, where: str, data: Any) -> PushDraw:
        data = _keys(where, data, cls.KEYS)
        out = cls()
        for key in ("count", "force", "start", "duration"):
            if key in data:
                setattr(out, key, parse_dist(f"{where}.{key}", data[key], positive=key != "start",
                                             time=key == "start"))
        out.up_share = _probability(f"{where}.up_share", data.get("up_share"), out.up_share)
        if data.get("direction") is not None:
            d = data["direction"]
            if not (isinstance(d, list) and len(d) == 3):
                raise _fail(f"{where}.direction", d, "must be [x, y, z], not all zero")
            d = [_number(f"{where}.direction[{k}]", x) for k, x in enumerate(d)]
            if np.linalg.norm(d) == 0:
                raise _fail(f"{where}.direction", d, "must be [x, y, z], not all zero")
            out.direction = d
        out.kinds = _choices(f"{where}.kinds", data.get("kinds"), PUSH_KINDS, out.kinds)
        if "rise" in data:
            out.rise = _number(f"{where}.rise", data["rise"])
            if not out.rise > 0:
                raise _fail(f"{where}.rise", data["rise"], "must be > 0 [s]")
        return out

    def draw(self, rng: np.random.Generator, duration: float) -> list[dict]:
        pushes = []
        for _ in range(int(self.count.draw(rng))):
            if self.direction is not None:
                direction = np.asarray(self.direction, dtype=float) / np.linalg.norm(self.direction)
            elif rng.random() < self.up_share:
                direction = np.array([0.0, 0.0, 1.0])
            else:
                v = rng.normal(size=3)
                direction = v / np.linalg.norm(v)
            kind = str(self.kinds[int(rng.integers(0, len(self.kinds)))])
            dur = max(float(self.duration.draw(rng)), 1e-3)
            push = {"type": kind, "start": draw_time(self.start, rng, duration), "duration": dur,
                    "force": (float(self.force.draw(rng)) * direction).round(3).tolist()}
            if kind == "ramp":
                push["rise"] = min(self.rise, dur / 2)
            pushes.append(push)
        return pushes


@dataclass
class BoundDraw:
    """A position bound on one of `axes`, on one of `sides`, `offset` [m] ahead of the start pose (< 0: the arm
    starts outside it). An upper z bound is never placed below the rigid surface the tool rests on."""

    offset: Dist = field(default_factory=lambda: Dist("uniform", [-0.02, 0.06]))
    axes: list = field(default_factory=lambda: [0, 1, 2])
    sides: list = field(default_factory=lambda: ["lower", "upper"])

    KEYS = ("offset", "axes", "sides")

    @classmethod
    def parse(cls, where: str, data: Any) -> BoundDraw:
        data = _keys(where, data, cls.KEYS)
        out = cls()
        if "offset" in data:
            out.offset = parse_dist(f"{where}.offset", data["offset"])
        out.axes = _choices(f"{where}.axes", data.get("axes"), (0, 1, 2), out.axes)
        out.sides = _choices(f"{where}.sides", data.get("sides"), ("lower", "upper"), out.sides)
        return out

    def draw(self, rng: np.random.Generator, start: np.ndarray) -> dict:
        axis = int(self.axes[int(rng.integers(0, len(self.axes)))])
        upper = str(self.sides[int(rng.integers(0, len(self.sides)))]) == "upper"
        offset = float(self.offset.draw(rng))
        if axis == 2 and upper:  # not below the rigid surface the tool rests on: out of reach, not a bound
            offset = max(offset, 0.0)
        lower_b, upper_b = [-math.inf] * 3, [math.inf] * 3
        if upper:
            upper_b[axis] = float(start[axis] + offset)
        else:
            lower_b[axis] = float(start[axis] - offset)
        return {"bounds.position_lower": lower_b, "bounds.position_upper": upper_b}


@dataclass
class FaultDraw:
    """With `probability`, one sensor fault of a kind from `kinds`, from `start` for `duration` [s]: a wrench spike
    of ± `spike` [N], a joint offset of ± `offset` [rad]."""

    probability: float = 0.5
    kinds: list = field(default_factory=lambda: list(FAULT_KINDS))
    start: Dist = field(default_factory=lambda: Dist("uniform", [0.5, -0.5]))
    duration: Dist = field(default_factory=lambda: Dist("uniform", [0.002, 0.2]))
    spike: Dist = field(default_factory=lambda: Dist("uniform", [250.0, 450.0]))
    offset: Dist = field(default_factory=lambda: Dist("uniform", [0.05, 2 * math.pi]))

    KEYS = ("probability", "kinds", "start", "duration", "spike", "offset")

    @classmethod
    def parse(cls, where: str, data: Any) -> FaultDraw:
        data = _keys(where, data, cls.KEYS)
        out = cls()
        out.probability = _probability(f"{where}.probability", data.get("probability"), out.probability)
        out.kinds = _choices(f"{where}.kinds", data.get("kinds"), FAULT_KINDS, out.kinds)
        for key in ("start", "duration", "spike", "offset"):
            if key in data:
                setattr(out, key, parse_dist(f"{where}.{key}", data[key], positive=key != "start",
                                             time=key == "start"))
        return out

    def draw(self, rng: np.random.Generator, duration: float) -> list[dict]:
        if not rng.random() < self.probability:
            return []
        kind = str(self.kinds[int(rng.integers(0, len(self.kinds)))])
        fault = {"type": kind, "start": draw_time(self.start, rng, duration),
                 "duration": max(float(self.duration.draw(rng)), 1e-4), "channel": int(rng.integers(0, 6))}
        if kind == "wrench_spike":
            fault["channel"] = int(rng.integers(0, 3))
            fault["magnitude"] = float(rng.choice([-1, 1]) * self.spike.draw(rng))
        if kind == "joint_offset":
            fault["magnitude"] = float(rng.choice([-1, 1]) * self.offset.draw(rng))
        return [fault]


@dataclass
class WallDraw:
    """With `probability`, the drawn bound (x or y; a z bound stays put) moves as a wall: from `start` it closes in
    by `travel` [m] at up to `speed` [m/s], accelerating and braking at `accel` [m/s²] (a trapezoid of speed, sampled
    every 10 ms), holds for `hold` [s] and opens again the same way. With `preview_probability` the controller is
    told its motion over the horizon. Where the arm starts outside the bound, it stays put."""

    probability: float = 1.0
    start: Dist = field(default_factory=lambda: Dist("uniform", [0.3, -1.5]))
    travel: Dist = field(default_factory=lambda: Dist("uniform", [0.0, 0.04]))
    speed: Dist = field(default_factory=lambda: Dist("uniform", [0.01, 0.15]))
    accel: Dist = field(default_factory=lambda: Dist("uniform", [0.5, 5.0]))
    hold: Dist = field(default_factory=lambda: Dist("uniform", [0.0, 1.0]))
    preview_probability: float = 1.0

    KEYS = ("probability", "start", "travel", "speed", "accel", "hold", "preview_probability")

    @classmethod
    def parse(cls, where: str, data: Any) -> WallDraw:
        data = _keys(where, data, cls.KEYS)
        out = cls()
        out.probability = _probability(f"{where}.probability", data.get("probability"), out.probability)
        out.preview_probability = _probability(f"{where}.preview_probability", data.get("preview_probability"),
                                               out.preview_probability)
        for key in ("start", "travel", "speed", "accel", "hold"):
            if key in data:
                setattr(out, key, parse_dist(f"{where}.{key}", data[key], positive=key != "start",
                                             time=key == "start"))
        return out

    @staticmethod
    def _closing(travel: float, speed: float, accel: float) -> list[tuple[float, float]]:
        """(t, distance closed) of a trapezoid of speed over `travel`, every 10 ms, ending at rest."""
        speed = min(speed, math.sqrt(travel * accel)) if travel > 0 else 0.0
        t_acc = speed / accel if accel > 0 else 0.0
        d_acc = 0.5 * accel * t_acc**2
        t_total = (2 * t_acc + (travel - 2 * d_acc) / speed) if speed > 0 else 0.0

        def dist(t: float) -> float:
            if t <= t_acc:
                return 0.5 * accel * t * t
            if t >= t_total - t_acc:
                r = max(t_total - t, 0.0)
                return travel - 0.5 * accel * r * r
            return d_acc + speed * (t - t_acc)

        ts = list(np.arange(0.0, t_total, 0.01)) + [t_total]
        return [(float(t), float(dist(t))) for t in ts]

    def draw(self, rng: np.random.Generator, bound: dict, start_pose: np.ndarray, duration: float) -> list[dict]:
        if rng.random() >= self.probability:
            return []
        upper = np.asarray(bound["bounds.position_upper"], dtype=float)
        lower = np.asarray(bound["bounds.position_lower"], dtype=float)
        side = "position_upper" if np.isfinite(upper).any() else "position_lower"
        levels = upper if side == "position_upper" else lower
        axis = int(np.flatnonzero(np.isfinite(levels))[0])
        start, travel = draw_time(self.start, rng, duration), float(self.travel.draw(rng))
        speed, accel, hold = float(self.speed.draw(rng)), float(self.accel.draw(rng)), float(self.hold.draw(rng))
        preview = bool(rng.random() < self.preview_probability)
        inward = -1.0 if side == "position_upper" else 1.0
        level0 = float(levels[axis])
        if axis == 2:  # toward or away from the surface the tool rests on: not a wall the arm can follow
            return []
        if inward * (start_pose[axis] - level0) < 0.0:  # the arm starts outside: the bound stays put
            return []
        closing = self._closing(travel, speed, accel)
        t_close = closing[-1][0]
        points = [[start + t, level0 + inward * d] for t, d in closing]
        reopen = start + t_close + hold
        points += [[reopen + t, level0 + inward * (travel - d)] for t, d in closing[1:]]
        return [{"bound": side, "axis": axis, "points": points, "preview": preview}]


def _time(t: float, duration: float) -> float:
    """A time as written: negative counts back from the episode's end."""
    return t + duration if t < 0 else t


def draw_time(dist: Dist, rng: np.random.Generator, duration: float) -> float:
    """A time [s] from `dist`, whose bounds (or mean) may count back from the end of the episode."""
    d = copy.copy(dist)
    if d.kind == "normal":
        d.args = [_time(d.args[0], duration), d.args[1]]
    elif d.kind != "choice":
        d.args = [_time(a, duration) for a in d.args]
        if d.args[0] > d.args[1]:
            raise MpicError(f"a start time range {dist.args} is empty in an episode of {duration} s")
    else:
        d.args = [_time(float(a), duration) for a in d.args]
    return min(max(float(d.draw(rng)), 0.0), duration)





@dataclass
class ImpedanceDraw:
    """`count` impedance changes, each at a time drawn from `start` [s], setting K and D on each of `axes` to a draw of
    `stiffness` [N/m] and `damping` [N s/m] (the other axes keep the scenario's), reached over a draw of `ramp` [s].
    And with probability `in_phase` for each of the episode's pushes, the adversary's pair: the stiffness raised during
    the push's second quarter (to the larger of two draws: the arm driven back against the person) and lowered 0.2-0.5
    s after it ends (to the smaller of two: pushed out again cheaply by the next one), the way to pump energy into a
    person."""

    count: Dist = field(default_factory=lambda: Dist("integer", [0, 3]))
    stiffness: Dist = field(default_factory=lambda: Dist("log_uniform", [100.0, 2000.0]))
    damping: Dist = field(default_factory=lambda: Dist("log_uniform", [20.0, 200.0]))
    ramp: Dist = field(default_factory=lambda: Dist("uniform", [0.0, 0.5]))
    start: Dist = field(default_factory=lambda: Dist("uniform", [0.2, -0.3]))
    axes: list = field(default_factory=lambda: [0, 1])
    in_phase: float = 0.0

    KEYS = ("count", "stiffness", "damping", "ramp", "start", "axes", "in_phase")

    @classmethod
    def parse(cls, where: str, data: Any) -> ImpedanceDraw:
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


@dataclass
class CampaignSpec:
    scenario: str
    name: str = ""
    description: str = ""
    seed: int = 0
    episodes: int = 100
    duration: float = 4.0
    law: str = "mpic"
    set: dict = field(default_factory=dict)
    fields: dict = field(default_factory=dict)  # dotted name -> Dist
    pushes: PushDraw | None = None
    bound: BoundDraw | None = None
    wall: WallDraw | None = None
    faults: FaultDraw | None = None
    impedance: ImpedanceDraw | None = None
    record: list | None = None
    source: dict = field(default_factory=dict)  # the YAML as read (written next to the results)

    KEYS = ("name", "description", "scenario", "seed", "episodes", "duration", "law", "set", "fields", "pushes",
            "bound", "wall", "faults", "impedance", "record")

    def overrides(self) -> list[str]:
        return [f"{k}={yaml_value(v)}" for k, v in self.set.items()]

    def base_scenario(self, extra: list[str] | None = None) -> Scenario:
        return load_scenario(self.scenario, overrides=self.overrides() + list(extra or []))


def parse_spec(data: Any, source: str = "spec") -> CampaignSpec:
    data = _keys(source, data, CampaignSpec.KEYS)
    if "scenario" not in data or not isinstance(data["scenario"], str):
        raise _fail(f"{source}.scenario", data.get("scenario"), "must name a scenario (mpic list) or a YAML file")
    spec = CampaignSpec(scenario=data["scenario"], source=copy.deepcopy(data))
    spec.name = str(data.get("name", ""))
    spec.description = str(data.get("description", ""))
    for key in ("seed", "episodes"):
        if key in data:
            v = data[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if key == "episodes" else 0):
                raise _fail(key, v, f"must be an integer >= {1 if key == 'episodes' else 0}")
            setattr(spec, key, v)
    if "duration" in data:
        spec.duration = _number("duration", data["duration"])
        if not spec.duration > 1.0:
            raise _fail("duration", data["duration"], "must be > 1 [s]")
    if "law" in data:
        if data["law"] not in LAWS:
            raise _fail("law", data["law"], f"must be one of {', '.join(LAWS)}")
        spec.law = data["law"]
    spec.set = dict(_keys("set", data.get("set") or {}, tuple(data.get("set") or {})))
    fields = _keys("fields", data.get("fields") or {}, tuple(data.get("fields") or {}))
    spec.fields = {k: parse_dist(f"fields.{k}", v) for k, v in fields.items()}
    if data.get("pushes") is not None:
        spec.pushes = PushDraw.parse("pushes", data["pushes"])
    if data.get("bound") is not None:
        spec.bound = BoundDraw.parse("bound", data["bound"])
    if data.get("wall") is not None:
        if spec.bound is None:
            raise _fail("wall", data["wall"], "needs a bound to move (set bound too)")
        spec.wall = WallDraw.parse("wall", data["wall"])
    if data.get("faults") is not None:
        spec.faults = FaultDraw.parse("faults", data["faults"])
    if data.get("impedance") is not None:
        spec.impedance = ImpedanceDraw.parse("impedance", data["impedance"])
    if data.get("record") is not None:
        rec = data["record"]
        if not isinstance(rec, list) or not all(isinstance(x, str) for x in rec):
            raise _fail("record", rec, "must be a list of summary field names")
        spec.record = rec
    _check_against_scenario(spec)
    return spec


def _check_against_scenario(spec: CampaignSpec) -> None:
    """Every field exists in the scenario and a draw of it builds; the generators' fields are not drawn twice."""
    try:
        scenario = spec.base_scenario()
    except MpicError as e:
        raise MpicError(f"set: {e}") from None
    owned = {"human": spec.pushes, "faults": spec.faults, "bounds.position_lower": spec.bound,
             "bounds.position_upper": spec.bound, "walls": spec.wall, "task.duration": True, "laws": True}
    for key in spec.set:
        if owned.get(key) is not None:
            raise MpicError(f"set.{key}: drawn by the campaign itself (pushes, bound, faults, duration, law)")
    for key in spec.fields:
        m = INDEXED_KEY.match(key)
        name = m.group("key") if m else key
        if owned.get(name) is not None:
            raise MpicError(f"fields.{key}: drawn by the campaign itself (pushes, bound, faults, duration, law)")
        try:
            value = base_value(scenario, name)
        except KeyError:
            raise MpicError(f"fields.{key}: not a field of scenario {spec.scenario!r}") from None
        if m and not (isinstance(value, list) and int(m.group("i")) < len(value)):
            raise MpicError(f"fields.{key}: {name} has no element {m.group('i')}")
    # A draw of episode 0 builds: the field values and the generators' times are checked by the scenario.
    try:
        spec.base_scenario(overrides_of(draw_episode(spec, 0)))
    except MpicError as e:
        raise MpicError(f"episode 0 does not build: {e}") from None


def load_spec(name_or_path: str, scenario: str | None = None) -> CampaignSpec:
    """A built-in spec by name, a YAML path, or a scenario name (the safety spec on that scenario)."""
    from mpic.sim.scenario import list_scenarios

    known = builtin_specs()
    if name_or_path in known:
        path = known[name_or_path]
    elif name_or_path in list_scenarios():
        data = read_yaml(known["safety"], "campaign spec")
        data["scenario"] = name_or_path
        return parse_spec(data)
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise MpicError(f"spec = {name_or_path!r}: not a file; built-in: {', '.join(known)} (or a scenario name)")
    data = read_yaml(path, "campaign spec")
    if scenario is not None:
        data["scenario"] = scenario
    return parse_spec(data)


