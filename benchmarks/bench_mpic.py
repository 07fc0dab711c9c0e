"""MPIC update time per backend, against the 2 ms control cycle and against plain IC in the same run.

    make bench       (or: python benchmarks/bench_mpic.py [--cycles N])

The time is measured inside the C++ update (SolverInfo.solve_time_us), so binding overhead is excluded.
Printed figures are ratios: cycle budget / p99 update time, and update time / IC update time.
"""

from __future__ import annotations

import argparse
import time

import mpic
import numpy as np


def stream_bounds(c: mpic.ConstraintParameters) -> None:
    """The stream's box bounds |p_x|, |p_y| <= 0.01 m and speed cap |v_x| <= 0.005, |v_y|, |v_z| <= 0.05 m/s."""
    c.position_upper = [0.01, 0.01, np.inf]
    c.position_lower = [-0.01, -0.01, -np.inf]
    c.velocity_upper = [0.005, 0.05, 0.05]
    c.velocity_lower = [-0.005, -0.05, -0.05]


def stream_input(inp: mpic.MpicInput, t: float) -> None:
    """The stream's cycle at time t: a reference circling ±3 cm / ±2 cm, a 30 N push switching sign every ~6 s
    plus 10 N on y."""
    inp.hold_reference([0.03 * np.sin(t), 0.02 * np.cos(t), 0], [0.03 * np.cos(t), -0.02 * np.sin(t), 0], [0, 0, 0])
    inp.f_ext = [30.0 * np.sign(np.sin(0.5 * t)), 10.0, 0.0]


def run(backend: mpic.QpBackend, constrained: bool, cycles: int) -> np.ndarray:
    p = mpic.MpicParameters()
    p.solver.backend = backend
    if constrained:
        stream_bounds(p.constraints)
    ctrl = mpic.Mpic(p)
    ctrl.reset(np.zeros(3))
    inp, out = ctrl.make_input(), ctrl.make_output()
    times, active = np.empty(cycles), 0
    for k in range(cycles):
        stream_input(inp, k * ctrl.period)
        ctrl.update(inp, out)
        times[k] = out.info.solve_time_us
        active += out.status == mpic.Status.solved
    return times, active


def ic_time(cycles: int) -> float:
    ic = mpic.ImpedanceController(mpic.ImpedanceParameters())
    ic.reset(np.zeros(3))
    f, z = np.array([1.0, 0, 0]), np.zeros(3)
    t0 = time.perf_counter()
    for _ in range(cycles):
        ic.update(f, z)
    return (time.perf_counter() - t0) / cycles * 1e6  # includes the Python call


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=20000)
    args = ap.parse_args()
    budget_us = 2000.0
    ic_us = ic_time(args.cycles)
    print(f"IC update through Python: {ic_us:.2f} us per cycle (baseline, same run)")
    print(f"{'backend':<11}{'case':<13}{'median us':>10}{'p99 us':>9}{'max us':>9}{'QP cycles':>10}"
          f"{'budget/p99':>12}{'median/IC':>11}")
    for backend in [mpic.QpBackend.qpoases, mpic.QpBackend.eiquadprog]:
        for constrained in (False, True):
            t, active = run(backend, constrained, args.cycles)
            med, p99, mx = np.median(t), np.percentile(t, 99), t.max()
            print(f"{backend.name:<11}{'constrained' if constrained else 'free':<13}{med:10.2f}{p99:9.2f}{mx:9.1f}"
                  f"{active:10d}{budget_us / p99:11.0f}x{med / ic_us:10.1f}x")


if __name__ == "__main__":
    main()
