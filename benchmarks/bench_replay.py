"""Where Controller.update's time goes beyond its instructions: one closed-loop run of a scenario (MuJoCo steps
between the updates), then the same inputs replayed into fresh controllers in a tight loop, --replays times (no
simulator between the updates: the same torques, bit for bit). Printed: median / p99 / max of each [µs]; how many
updates of the first two replays took more than twice their median, and how many of those were the same cycles in
both (a code path repeats, an interruption of the machine does not); and per cycle the least of the replays (what
the code costs with most interruptions removed).

    python benchmarks/bench_replay.py [--scenario rectangle_hri] [--Np 10] [--backend dual] [--replays 5]
"""

from __future__ import annotations

import argparse

import mpic
import numpy as np
from mpic.sim import runner
from mpic.sim.scenario import load_scenario


def stats(u: np.ndarray) -> str:
    return f"{np.median(u):.1f} / {np.percentile(u, 99):.1f} / {u.max():.0f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="rectangle_hri")
    ap.add_argument("--Np", type=int, default=10)
    ap.add_argument("--backend", default="dual")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--replays", type=int, default=5)
    args = ap.parse_args()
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
    print(f"| closed loop | {stats(result.log['update_time_us'])} |")
    for i, (u, _) in enumerate(runs):
        print(f"| replay {i + 1} | {stats(u)} |")
    print(f"| per cycle the least of the {len(runs)} replays | {stats(np.min([u for u, _ in runs], axis=0))} |")
    s1, s2 = set(np.nonzero(u1 > 2 * np.median(u1))[0]), set(np.nonzero(u2 > 2 * np.median(u2))[0])
    print(f"updates over twice the median in replays 1 and 2: {len(s1)} and {len(s2)}, {len(s1 & s2)} of them the "
          f"same cycles")


if __name__ == "__main__":
    main()
