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

from bench_margin import compare_on_off

RUNS = ("rectangle_hri", "contact_hand", "contact_wall")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="the scenarios' quick durations")
    args = ap.parse_args()
    print(f"# bench_contact: {platform.processor() or platform.machine()}, {args.repeats} repeats")
    compare_on_off(RUNS, "controller.contact.enabled", args.repeats, args.quick, 1.5)


if __name__ == "__main__":
    main()
