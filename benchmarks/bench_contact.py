"""The cost of the force in the prediction in the controller's update: with the contact model and without it.

    python benchmarks/bench_contact.py [--repeats 3] [--quick]

Each run of RUNS on the UR5 with controller.contact on (the default) and off, alternated `repeats` times in this
process, so both see the same machine: the paper's HRI run (a person's push read as a contact, a push being no
spring) and the contacts of the report, where the model is in the prediction and the MPIC's Hessian is rebuilt while
the estimate moves. Printed per run: Controller.update's median / p99 / max [µs] (the C++ update's own clock,
ControllerOutput.update_time_us) without and with, and the ratios with / without of the median and the p99 over all
repeats (issue 37's target of the p99: <= 1.5).
"""

from __future__ import annotations

import argparse
import platform

import numpy as np
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario

RUNS = ("rectangle_hri", "contact_hand", "contact_wall")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="the scenarios' quick durations")
    args = ap.parse_args()
    print(f"# bench_contact: {platform.processor() or platform.machine()}, {args.repeats} repeats")
    print("| run | update without [µs] med / p99 / max | with | ratio median | ratio p99 |")
    print("|---|---|---|---|---|")
    worst = 0.0
    for name in RUNS:
        times: dict[bool, list[np.ndarray]] = {True: [], False: []}
        for _ in range(args.repeats):
            for contact in (False, True):
                scenario = load_scenario(name, quick=args.quick,
                                         overrides=[f"controller.contact.enabled={str(contact).lower()}"])
                times[contact].append(run(scenario, "mpic").log["update_time_us"])
        on, off = np.concatenate(times[True]), np.concatenate(times[False])

        def fmt(t):
            return f"{np.median(t):.1f} / {np.percentile(t, 99):.1f} / {t.max():.0f}"

        r_med = np.median(on) / np.median(off)
        r_p99 = np.percentile(on, 99) / np.percentile(off, 99)
        worst = max(worst, r_p99)
        print(f"| {name} | {fmt(off)} | {fmt(on)} | {r_med:.2f} | {r_p99:.2f} |", flush=True)
    print(f"\nlargest p99 ratio with / without: {worst:.2f} (target <= 1.5)")


if __name__ == "__main__":
    main()
