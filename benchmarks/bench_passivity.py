"""The cost of the energy tank in the controller's update: with the tank and without it.

    python benchmarks/bench_passivity.py [--repeats 3] [--quick]

Each run of RUNS on the UR5 with controller.tank on (the default) and off, alternated `repeats` times in this
process, so both see the same machine: the paper's runs (free, bounded, the person's push; in the HRI run the tank
makes the reference wait at the bound) and the three scenarios of the report's "Passivity" section, where the tank
prices the reference and stretches impedance ramps (each ramp step rebuilds the MPIC's Hessian, as without the tank).
Printed per run: Controller.update's median / p99 / max [µs] (the C++ update's own clock,
ControllerOutput.update_time_us) without and with, and the ratios with / without of the median and the p99 over all
repeats (issue 34's target of the p99: <= 1.2).
"""

from __future__ import annotations

from bench_margin import on_off_main

RUNS = ("rectangle_free", "rectangle_position", "rectangle_velocity", "rectangle_hri", "semicircle_free",
        "semicircle_position", "semicircle_velocity", "pumped_stiffness", "variable_impedance", "moving_wall")


def main() -> None:
    on_off_main(__doc__, "bench_passivity", RUNS, "controller.tank.enabled", 1.2)


if __name__ == "__main__":
    main()
