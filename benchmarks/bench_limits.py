"""What limits that move cost: per-cycle bound values, a moving wall with a preview, PFL, and impedance changes.

    python benchmarks/bench_limits.py [--cycles N]

Every figure is a ratio against a baseline measured in the same run, on the same problems:
- the MPIC (Np = 10 and 50) on the stream of benchmarks/bench_mpic.py (a reference circling past box bounds, a
  push switching sign): the bounds fixed at configuration, the same values passed every cycle (the per-cycle path's
  own cost), the upper x bound moving as a wall with a preview over the horizon, and a half-space whose normal
  turns every cycle (the backend refactors);
- an impedance change: the update during a ramp (the Hessian, the residual map and the factor rebuilt, the backend
  refactoring) against the update just before it;
- the whole Controller.update on the HRI run (MuJoCo plant): as configured, with PFL along +x, and with the bound
  passed every cycle as a slowly moving wall with a preview.
Times are those the C++ measures itself (SolverInfo.solve_time_us, ControllerOutput.update_time_us).
"""

from __future__ import annotations

import argparse

import mpic
import numpy as np
from bench_mpic import stream_bounds, stream_input


def _stats(t: np.ndarray) -> tuple[float, float, float]:
    return float(np.median(t)), float(np.percentile(t, 99)), float(t.max())


def mpic_case(case: str, Np: int, cycles: int) -> np.ndarray:
    p = mpic.MpicParameters()
    p.Np = Np
    stream_bounds(p.constraints)
    if case == "turning":
        p.constraints.halfspaces = [mpic.HalfSpace([0.0, 1.0, 0.0], 0.015)]
    m = mpic.Mpic(p)
    m.reset(np.zeros(3))
    inp, out = m.make_input(), m.make_output()
    if case != "fixed":
        inp.limits.assign(p.constraints, Np)
    upper = np.array(inp.limits.position_upper) if case == "wall" else None
    times = np.empty(cycles)
    for k in range(cycles):
        t = k * m.period
        stream_input(inp, t)
        if case == "wall":  # the x bound breathing ±1 mm at 0.5 Hz (3.1 mm/s, under the stream's 5 mm/s cap on
            # v_x, so the arm can follow it), its next Np levels known
            steps = t + m.period * np.arange(1, Np + 1)
            upper[0, :] = 0.01 + 0.001 * np.sin(np.pi * steps)
            inp.limits.position_upper = upper
        if case == "turning":
            th = 0.3 * np.sin(2.0 * t)
            inp.limits.halfspace_normals = np.array([[np.sin(th)], [np.cos(th)], [0.0]])
        m.update(inp, out)
        times[k] = out.info.solve_time_us
    return times


def ramp_cost(Np: int, cycles: int) -> tuple[np.ndarray, np.ndarray]:
    """Update times in a ramp (K 500 → 50 over `cycles` updates) and in as many updates just before it."""
    p = mpic.MpicParameters()
    p.Np = Np
    p.solver.work_rate = np.inf  # the ramp's whole cost is what is measured (the work bound would cut Np = 100)
    stream_bounds(p.constraints)
    m = mpic.Mpic(p)
    m.reset(np.zeros(3))
    inp, out = m.make_input(), m.make_output()
    before, during = np.empty(cycles), np.empty(cycles)
    for k in range(cycles):
        stream_input(inp, k * m.period)
        m.update(inp, out)
        before[k] = out.info.solve_time_us
    soft = mpic.ImpedanceParameters()
    soft.K = [50.0, 50.0, 50.0]
    m.set_impedance(soft, cycles * m.period)
    for k in range(cycles):
        stream_input(inp, (cycles + k) * m.period)
        m.update(inp, out)
        during[k] = out.info.solve_time_us
    return before, during


def controller_case(case: str, duration: float) -> np.ndarray:
    from mpic.sim.runner import run
    from mpic.sim.scenario import load_scenario

    overrides = [f"task.duration={duration}"]
    if case == "pfl":
        overrides += ["controller.pfl.enabled=true", "controller.pfl.region=chest",
                      "controller.pfl.direction=[1, 0, 0]"]
    scenario = load_scenario("rectangle_hri", overrides=overrides)
    if case in ("wall", "pfl"):
        from mpic.sim.scenario import WallSpec

        # The bound x <= 0.01 passed every cycle with a preview, moving 1 mm out and back (slowly).
        scenario.walls = [WallSpec("position_upper", 0, [[0.0, 0.01], [duration / 2, 0.011], [duration, 0.01]])]
    return run(scenario, "mpic").log["update_time_us"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=8000)
    ap.add_argument("--seconds", type=float, default=20.0, help="of the HRI run for the controller figures")
    args = ap.parse_args()
    print("MPIC update on the stream [µs]: median / p99 / max, and p99 against the fixed bounds (same run)")
    for Np in (10, 50):
        cycles = args.cycles if Np == 10 else args.cycles // 4
        base = None
        for case, label in (("fixed", "bounds fixed at configuration"), ("same", "the same values every cycle"),
                            ("wall", "a wall moving, with a preview"), ("turning", "a half-space turning")):
            med, p99, mx = _stats(mpic_case(case, Np, cycles))
            base = base or p99
            print(f"  Np = {Np:3d}  {label:<32} {med:8.1f} / {p99:8.1f} / {mx:8.0f}   p99 {p99 / base:5.2f}x")
    print("Impedance ramp (K 500 -> 50), MPIC update [µs]: before / during the ramp, median and p99")
    for Np in (10, 50, 100):
        before, during = ramp_cost(Np, 500 if Np == 10 else 200)
        b, d = _stats(before), _stats(during)
        print(f"  Np = {Np:3d}  before {b[0]:8.1f} / {b[1]:8.1f}   during {d[0]:8.1f} / {d[1]:8.1f}   "
              f"median {d[0] / b[0]:5.2f}x, p99 {d[1] / b[1]:5.2f}x")
    print(f"Controller.update on rectangle_hri ({args.seconds:g} s, MuJoCo) [µs]: median / p99 / max; the three cases"
          " interleaved, twice, p99 against the first 'as configured'")
    base = None
    for rep in range(2):
        for case, label in (("fixed", "as configured"), ("wall", "bound passed every cycle (preview)"),
                            ("pfl", "... and PFL along +x")):
            med, p99, mx = _stats(controller_case(case, args.seconds))
            base = base or p99
            print(f"  run {rep + 1}: {label:<36} {med:8.1f} / {p99:8.1f} / {mx:8.0f}   p99 {p99 / base:5.2f}x")


if __name__ == "__main__":
    main()
