"""The cost of the tracking margin in the controller's update: the paper's constrained runs with it and without it.

    python benchmarks/bench_margin.py [--repeats 3] [--quick]

Each run of RUNS on the UR5 with controller.margin on (the default) and off, alternated `repeats` times in this
process, so both see the same machine. Printed per run: Controller.update's median / p99 / max [µs] (the C++
update's own clock, ControllerOutput.update_time_us) with and without, and the ratios with / without of the median
and the p99 over all repeats (target of the p99: <= 1.3).
"""

from __future__ import annotations

import argparse
import platform

import numpy as np
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario

RUNS = ("rectangle_position", "semicircle_position", "rectangle_hri", "rectangle_velocity")


def compare_on_off(runs: tuple[str, ...], switch: str, repeats: int, quick: bool, target: float) -> None:
    """Prints Controller.update's times of each run with the boolean `switch` (a dotted parameter) off and on,
    alternated `repeats` times, and the ratios on / off of the median and the p99; last the largest p99 ratio."""
    print("| run | update without [µs] med / p99 / max | with | ratio median | ratio p99 |")
    print("|---|---|---|---|---|")
    worst = 0.0
    for name in runs:
        times: dict[bool, list[np.ndarray]] = {True: [], False: []}
        for _ in range(repeats):
            for on in (False, True):
                scenario = load_scenario(name, quick=quick, overrides=[f"{switch}={str(on).lower()}"])
                times[on].append(run(scenario, "mpic").log["update_time_us"])
        with_, without = np.concatenate(times[True]), np.concatenate(times[False])

        def fmt(t):
            return f"{np.median(t):.1f} / {np.percentile(t, 99):.1f} / {t.max():.0f}"

        r_med = np.median(with_) / np.median(without)
        r_p99 = np.percentile(with_, 99) / np.percentile(without, 99)
        worst = max(worst, r_p99)
        print(f"| {name} | {fmt(without)} | {fmt(with_)} | {r_med:.2f} | {r_p99:.2f} |", flush=True)
    print(f"\nlargest p99 ratio with / without: {worst:.2f} (target <= {target})")


def on_off_main(doc: str, name: str, runs: tuple[str, ...], switch: str, target: float) -> None:
    """The command line of an on / off benchmark (--repeats, --quick), then compare_on_off."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="the scenarios' quick durations")
    args = ap.parse_args()
    print(f"# {name}: {platform.processor() or platform.machine()}, {args.repeats} repeats")
    compare_on_off(runs, switch, args.repeats, args.quick, target)


def main() -> None:
    on_off_main(__doc__, "bench_margin", RUNS, "controller.margin.enabled", 1.3)


if __name__ == "__main__":
    main()
