"""How fast the simulated experiment runs: a 60 s rectangle run at Ts = 2 ms (physics at 1 ms), as a
real-time factor, next to the bare MuJoCo plant stepped with zero torque in the same process (the
baseline: what the controller and the logging cost on top of physics).

    python benchmarks/bench_sim.py [--seconds 60]
"""

import argparse
import time

import mujoco
import numpy as np
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    args = ap.parse_args()
    # The rectangle takes about 49 s; hold its end for the rest of the minute.
    tail = max(1.0, args.seconds - 48.2)
    scenario = load_scenario("rectangle_free", overrides=[f"task.tail={tail}", f"task.duration={args.seconds}"])
    results = {law: run(scenario, law) for law in ("mpic", "impedance")}

    from mpic.robots import example_robot_data_dir, example_robot_urdf
    from mpic.sim.plant import MujocoPlant

    plant = MujocoPlant(example_robot_urdf("ur5"), "tool0", scenario.plant, [example_robot_data_dir().parent])
    plant.reset(np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0]))
    steps = int(args.seconds / 0.002)
    start = time.perf_counter()
    for _ in range(steps):
        plant.data.ctrl[:] = 0.0
        mujoco.mj_step(plant.model, plant.data, 2)
    bare = args.seconds / (time.perf_counter() - start)

    print(f"{args.seconds:.0f} s at Ts = 2 ms, physics 1 ms (this machine)")
    print(f"  bare MuJoCo plant, Python loop:        {bare:7.1f}x real time (baseline)")
    for law, r in results.items():
        s = r.summary
        rt = s["realtime_factor"]
        print(f"  full loop with {law:<10} + logging:  {rt:7.1f}x real time  ({rt / bare:.2f} of the baseline; "
              f"target >= 20x: {'met' if rt >= 20 else 'NOT met'})")
        u = s["controller_update_time_us"]
        print(f"    controller update median {u['median']:.1f} us, p99 {u['p99']:.1f} us, max {u['max']:.0f} us "
              f"= {2000 / u['p99']:.0f}x inside the 2 ms cycle at p99")


if __name__ == "__main__":
    main()
