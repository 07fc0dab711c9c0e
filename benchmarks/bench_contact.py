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

from bench_margin import on_off_main

RUNS = ("rectangle_hri", "contact_hand", "contact_wall")


def main() -> None:
    on_off_main(__doc__, "bench_contact", RUNS, "controller.contact.enabled", 1.5)


if __name__ == "__main__":
    main()
