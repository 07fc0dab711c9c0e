"""Cartesian references: jerk-limited S-curve straight segments (ruckig) and fifth-order polynomial
arcs, chained into the paper's closed semicircle and rectangle (spec §9), sampled at the control period."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory

from mpic._core import MpicError


@dataclass
class Sampled:
    """A reference sampled every Ts: t (N,), p, v, a (N, 3) in the task frame [s, m, m/s, m/s²]."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


def _s_curve(length: float, v_max: float, a_max: float, j_max: float):
    """Time-optimal jerk-limited rest-to-rest profile s(t) over `length` (ruckig); returns (duration, fn)."""
    otg, inp, traj = Ruckig(1), InputParameter(1), Trajectory(1)
    inp.current_position, inp.target_position = [0.0], [length]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v_max], [a_max], [j_max]
    result = otg.calculate(inp, traj)
    if result not in (Result.Working, Result.Finished):
        raise MpicError(f"task.path: ruckig could not plan a {length} m segment ({result})")

    def at(t: float) -> tuple[float, float, float]:
        p, v, a = traj.at_time(min(max(t, 0.0), traj.duration))
        return p[0], v[0], a[0]

    return traj.duration, at


def _quintic(length: float, duration: float):
    """Rest-to-rest fifth-order polynomial s(t) over `length` in `duration`."""

    def at(t: float) -> tuple[float, float, float]:
        x = min(max(t / duration, 0.0), 1.0)
        s = length * (10 * x**3 - 15 * x**4 + 6 * x**5)
        v = length / duration * (30 * x**2 - 60 * x**3 + 30 * x**4)
        a = length / duration**2 * (60 * x - 180 * x**2 + 120 * x**3)
        return s, v, a

    return at


class Path:
    """Chain of segments, each rest to rest, in the task plane z = 0."""

    def __init__(self, start: tuple[float, float]):
        self.segments: list[tuple[float, object]] = []  # (duration, fn(t) -> p, v, a)
        self.end = np.array([start[0], start[1], 0.0])

    def line(self, to: tuple[float, float], v_max: float, a_max: float, j_max: float) -> Path:
        a, b = self.end.copy(), np.array([to[0], to[1], 0.0])
        length = float(np.linalg.norm(b - a))
        u = (b - a) / length
        duration, s = _s_curve(length, v_max, a_max, j_max)

        def fn(t, a=a, u=u, s=s):
            si, vi, ai = s(t)
            return a + si * u, vi * u, ai * u

        self.segments.append((duration, fn))
        self.end = b
        return self

    def arc(self, center: tuple[float, float], sweep: float, v_max: float) -> Path:
        c = np.array([center[0], center[1], 0.0])
        r_vec = self.end - c
        radius = float(np.linalg.norm(r_vec))
        phi0 = math.atan2(r_vec[1], r_vec[0])
        length = abs(sweep) * radius
        duration = 1.875 * length / v_max  # the quintic's peak speed is 1.875 L / T
        s = _quintic(sweep, duration)  # angle profile

        def fn(t, c=c, radius=radius, phi0=phi0, s=s):
            phi, w, al = s(t)
            ang = phi0 + phi
            e_r = np.array([math.cos(ang), math.sin(ang), 0.0])
            e_t = np.array([-math.sin(ang), math.cos(ang), 0.0])
            return c + radius * e_r, radius * w * e_t, radius * al * e_t - radius * w * w * e_r

        self.segments.append((duration, fn))
        self.end = c + radius * np.array([math.cos(phi0 + sweep), math.sin(phi0 + sweep), 0.0])
        return self

    @property
    def duration(self) -> float:
        return sum(d for d, _ in self.segments)

    def sample(self, Ts: float, lead_in: float = 0.0, tail: float = 0.0) -> Sampled:
        """Samples every Ts over lead_in (holding the start) + the path + tail (holding the end)."""
        n = int(round((lead_in + self.duration + tail) / Ts)) + 1
        t = np.arange(n) * Ts
        p, v, a = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        start = lead_in
        p[:] = self.segments[0][1](0.0)[0]
        for duration, fn in self.segments:
            idx = np.nonzero(t >= start)[0]
            for k in idx:
                local = t[k] - start
                p[k], v[k], a[k] = fn(min(local, duration))
                if local > duration:  # rest at the segment's end until the next one takes over
                    v[k] = a[k] = 0.0
                    p[idx[idx >= k]] = p[k]
                    break
            start += duration
        return Sampled(t, p, v, a)


def semicircle(center=(0.0675, 0.46), radius=0.0825, v_max=0.02, a_max=0.05, j_max=0.5) -> Path:
    """Paper's simulation path (Sec. 4): the diameter by an S-curve from the left end to the right, then the
    arc (fifth-order polynomial in angle) back over the +y side."""
    cx, cy = center
    return Path((cx - radius, cy)).line((cx + radius, cy), v_max, a_max, j_max).arc(center, math.pi, v_max)


def rectangle(corner=(-0.05, -0.04), length=0.15, width=0.08, v_max=0.01, a_max=0.05, j_max=0.5) -> Path:
    """Paper's experiment path (Sec. 5): length along +x, width along +y, S-curve on every side."""
    x0, y0 = corner
    pts = [(x0 + length, y0), (x0 + length, y0 + width), (x0, y0 + width), (x0, y0)]
    path = Path(corner)
    for pt in pts:
        path.line(pt, v_max, a_max, j_max)
    return path


def line(start=(0.0, 0.0), end=(0.1, 0.0), v_max=0.1, a_max=1.0, j_max=10.0) -> Path:
    """One straight S-curve from start to end (the contact scenarios drive the tool into an obstacle with it)."""
    return Path(tuple(start)).line(tuple(end), v_max, a_max, j_max)


def build_path(spec: dict) -> Path:
    """A Path from a scenario's task.path mapping: {type: rectangle | semicircle | line, ...its arguments}."""
    kinds = {"rectangle": rectangle, "semicircle": semicircle, "line": line}
    spec = dict(spec)
    kind = spec.pop("type", None)
    if kind not in kinds:
        raise MpicError(f"task.path.type = {kind!r}: must be one of {', '.join(kinds)}")
    try:
        return kinds[kind](**{k: tuple(v) if isinstance(v, list) else v for k, v in spec.items()})
    except TypeError as e:
        raise MpicError(f"task.path = {spec!r}: {e}") from None
