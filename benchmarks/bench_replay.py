"""Where Controller.update's time goes beyond its instructions: one closed-loop run of a scenario (MuJoCo steps
between the updates), then the same inputs replayed into fresh controllers in a tight loop, --replays times (no
simulator between the updates: the same torques, bit for bit). Printed: median / p99 / max of each [µs]; how many
updates of the first two replays took more than twice their median, and how many of those were the same cycles in
both (a code path repeats, an interruption of the machine does not); and per cycle the least of the replays (what
the code costs with most interruptions removed). Beside them, the baseline: the same closed loop with plain
impedance control (the same sensor path, joint map and ADRC, no QP), and the machine's own interruptions, measured
by a loop that reads the clock and counts the gaps over 3 µs: an update of length T is hit with a chance of about
T times their rate, and where that is over 1 %, the p99 is an update plus an interruption.

With --every-scenario: instead, Controller.update in the closed loop of every scenario `mpic reproduce` runs (their
quick versions, one after another), the MPIC's and plain impedance control's, median / p99 / max.

    python benchmarks/bench_replay.py [--scenario rectangle_hri] [--Np 10] [--backend dual] [--replays 5]
    python benchmarks/bench_replay.py --every-scenario
"""

from __future__ import annotations

import argparse
import time

import mpic
import numpy as np
from mpic.sim import runner
from mpic.sim.scenario import list_scenarios, load_scenario


def stats(u: np.ndarray) -> str:
    return f"{np.median(u):.1f} / {np.percentile(u, 99):.1f} / {u.max():.0f}"


def interruptions(seconds: float = 1.0, threshold_us: float = 3.0) -> np.ndarray:
    """Gaps over threshold_us [µs] in a loop that only reads the clock for `seconds`: the machine's interruptions."""
    clock, threshold = time.perf_counter_ns, int(threshold_us * 1000)
    end = clock() + int(seconds * 1e9)
    gaps, last = [], clock()
    while last < end:
        now = clock()
        if now - last > threshold:
            gaps.append(now - last)
        last = now
    return np.array(gaps, dtype=float) / 1000.0


def every_scenario() -> None:
    """Controller.update of the MPIC and of plain impedance control in every scenario's closed loop (quick)."""
    print("Controller.update [µs] in the closed loop of every scenario (quick versions): median / p99 / max")
    print("| scenario | cycles | MPIC | plain impedance control (baseline) | ratio of the p99s |")
    print("|---|---|---|---|---|")
    worst = {"p99": 0.0, "max": 0.0}
    for name in list_scenarios():
        times = {law: runner.run(load_scenario(name, quick=True), law).log["update_time_us"]
                 for law in ("mpic", "impedance")}
        u, b = times["mpic"], times["impedance"]
        worst = {"p99": max(worst["p99"], np.percentile(u, 99)), "max": max(worst["max"], u.max())}
        print(f"| {name} | {u.size} | {stats(u)} | {stats(b)} | {np.percentile(u, 99) / np.percentile(b, 99):.2f} |",
              flush=True)
    print(f"the MPIC's largest p99 {worst['p99']:.1f} µs, largest max {worst['max']:.0f} µs")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="rectangle_hri")
    ap.add_argument("--Np", type=int, default=10)
    ap.add_argument("--backend", default="dual")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--replays", type=int, default=5)
    ap.add_argument("--every-scenario", action="store_true", help="every scenario's closed loop instead")
    args = ap.parse_args()
    if args.every_scenario:
        return every_scenario()
    scenario = load_scenario(args.scenario, quick=True,
                             overrides=[f"controller.mpic.Np={args.Np}", f"task.duration={args.duration}",
                                        f"controller.mpic.solver.backend={args.backend}"])
    if scenario.walls:
        raise SystemExit(f"{args.scenario}: its bounds move per cycle, which the replay does not pass")
    built: dict = {}
    inputs: list = []

    class Recording(runner.Controller):
        def __init__(self, robot, params):
            super().__init__(robot, params)
            built["args"] = (robot, params)

        def reset(self, *a):
            built["reset"] = tuple(np.copy(x) if isinstance(x, np.ndarray) else x for x in a)
            return super().reset(*a)

        def update(self, t, q, qd, wrench, reference, out):
            inputs.append((t, q.copy(), qd.copy(), wrench.copy(), reference.p_d.copy(), reference.v_d.copy(),
                           reference.a_d.copy()))
            return super().update(t, q, qd, wrench, reference, out)

    original, runner.Controller = runner.Controller, Recording
    try:
        result = runner.run(scenario, "mpic")
    finally:
        runner.Controller = original
    baseline = runner.run(scenario, "impedance").log["update_time_us"]

    def replay() -> tuple[np.ndarray, np.ndarray]:
        ctrl = runner.Controller(*built["args"])
        ctrl.reset(*built["reset"])
        ref, out = ctrl.make_reference(), mpic.ControllerOutput()
        ref.R_d = runner.TOOL_DOWN
        times = np.empty(len(inputs))
        for k, (t, q, qd, w, p, v, a) in enumerate(inputs):
            ref.p_d[:], ref.v_d[:], ref.a_d[:] = p, v, a
            ctrl.update(t, q, qd, w, ref, out)
            times[k] = out.update_time_us
        return times, np.array(out.tau)

    runs = [replay() for _ in range(max(2, args.replays))]
    same = all(np.array_equal(tau, result.log["tau"][-1]) for _, tau in runs)
    u1, u2 = runs[0][0], runs[1][0]
    print(f"{args.scenario}, Np = {args.Np}, {args.backend}: Controller.update [µs], median / p99 / max "
          f"({len(inputs)} cycles; the replays' last torque equal to the run's: {same})")
    closed = result.log["update_time_us"]
    print(f"| closed loop | {stats(closed)} |")
    print(f"| closed loop, plain impedance control (baseline) | {stats(baseline)} |")
    print(f"| ratio MPIC / baseline | {np.median(closed) / np.median(baseline):.2f} / "
          f"{np.percentile(closed, 99) / np.percentile(baseline, 99):.2f} / {closed.max() / baseline.max():.2f} |")
    for i, (u, _) in enumerate(runs):
        print(f"| replay {i + 1} | {stats(u)} |")
    print(f"| per cycle the least of the {len(runs)} replays | {stats(np.min([u for u, _ in runs], axis=0))} |")
    s1, s2 = set(np.nonzero(u1 > 2 * np.median(u1))[0]), set(np.nonzero(u2 > 2 * np.median(u2))[0])
    print(f"updates over twice the median in replays 1 and 2: {len(s1)} and {len(s2)}, {len(s1 & s2)} of them the "
          f"same cycles")
    gaps = interruptions()
    rate = gaps.size  # per second
    for name, u in (("the closed loop's", closed), ("the baseline's", baseline)):
        over = np.mean(u > np.median(u) + np.median(gaps)) * 100 if gaps.size else 0.0
        print(f"{name} median update is hit with a chance of {rate * np.median(u) * 1e-6 * 100:.1f} %; "
              f"{over:.1f} % of its updates took longer than the median plus a median interruption")
    if gaps.size:
        print(f"the machine: {rate} interruptions a second over 3 µs, median {np.median(gaps):.1f} µs, p90 "
              f"{np.percentile(gaps, 90):.1f} µs, {gaps.sum() / 1e4:.2f} % of the time")


if __name__ == "__main__":
    main()
