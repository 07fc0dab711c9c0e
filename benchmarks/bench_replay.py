"""Where Controller.update's time goes beyond its instructions: one closed-loop run of a scenario (MuJoCo steps
between the updates), then the same inputs replayed into fresh controllers in a tight loop, --replays times (no
simulator between the updates: the same torques, bit for bit). Printed: median / p99 / max of each [µs]; how many
updates of the first two replays took more than twice their median, and how many of those were the same cycles in
both (a code path repeats, an interruption of the machine does not); and per cycle the least of the replays (what
the code costs with most interruptions removed). Beside them, the baseline: the same closed loop with plain
impedance control (the same sensor path, joint map and ADRC, no QP), and the machine's own interruptions, measured
by a loop that reads the clock and counts the gaps over 3 µs: an update of length T is hit with a chance of about
T times their rate, and where that is over 1 %, the p99 is an update plus an interruption.

With --every-run: instead, every run of `mpic reproduce` with the MPIC (full length; --quick: those of `mpic
reproduce --quick`), one after another: Controller.update in its closed loop, plain impedance control's in the same
closed loop, and per cycle the least of the replays of its inputs (the limits that move fed as the run fed them; the
replays' torques checked equal to the run's in every cycle), median / p99 / max.

    python benchmarks/bench_replay.py [--scenario rectangle_hri] [--Np 10] [--backend dual] [--replays 5]
    python benchmarks/bench_replay.py --every-run [--quick] [--no-arms]
"""

from __future__ import annotations

import argparse

import mpic
import numpy as np
from mpic.report.arms import ARM_SCENARIOS
from mpic.report.machine import describe, interruptions
from mpic.report.reproduce import variants
from mpic.robots import EXAMPLE_ROBOTS
from mpic.sim import runner
from mpic.sim.scenario import Scenario, list_scenarios, load_scenario


def stats(u: np.ndarray) -> str:
    return f"{np.median(u):.1f} / {np.percentile(u, 99):.1f} / {u.max():.0f}"


def print_machine(gaps: np.ndarray) -> None:
    """The machine's interruptions over the one second measured (mpic.report.machine.describe)."""
    d = describe(gaps)
    if d["per_second"]:
        print(f"the machine: {d['per_second']:.0f} interruptions a second over 3 µs, median {d['median_us']:.1f} µs, "
              f"p90 {d['p90_us']:.1f} µs, {d['share_percent']:.2f} % of the time")


class Recorded:
    """One closed-loop run with the MPIC, and what its controller was given: its construction, its reset, and each
    cycle's readings and reference preview (the limits that move are a function of the cycle: MovingLimits)."""

    def __init__(self, scenario: Scenario):
        self.scenario, self.inputs, built = scenario, [], {}
        inputs = self.inputs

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
            self.result = runner.run(scenario, "mpic")
        finally:
            runner.Controller = original
        self.args, self.reset = built["args"], built["reset"]
        self.closed = self.result.log["update_time_us"]

    def replay(self) -> tuple[np.ndarray, bool]:
        """The recorded inputs into a fresh controller in a tight loop, the moving limits fed as the run fed them:
        each update's time [µs], and whether every cycle's torque equals the run's, bit for bit."""
        ctrl = runner.Controller(*self.args)
        ctrl.reset(*self.reset)
        ref, out = ctrl.make_reference(), mpic.ControllerOutput()
        ref.R_d = runner.TOOL_DOWN
        moving = runner.MovingLimits(self.scenario, ctrl)
        tau = self.result.log["tau"]
        times, same = np.empty(len(self.inputs)), True
        for k, (t, q, qd, w, p, v, a) in enumerate(self.inputs):
            ref.p_d[:], ref.v_d[:], ref.a_d[:] = p, v, a
            moving.apply(k, ctrl, ref)
            ctrl.update(t, q, qd, w, ref, out)
            times[k] = out.update_time_us
            same = same and np.array_equal(out.tau, tau[k])
        return times, same


def reproduce_runs(quick: bool, arms: bool) -> list[tuple[str, Scenario]]:
    """The runs of `mpic reproduce` (`--quick`) with the MPIC: every scenario on the UR5, the variants it adds,
    and with `arms` rectangle_free and rectangle_hri on every other built-in arm (the posture runs aside)."""
    names = list(list_scenarios())
    runs = [(name, load_scenario(name, quick=quick)) for name in names]
    runs += [(v.name, v) for v in variants(names, quick)]
    if arms:
        runs += [(f"{name} ({arm})", load_scenario(name, quick=quick, overrides=[f"robot.urdf={arm}"]))
                 for arm in EXAMPLE_ROBOTS if arm != "ur5" for name in ARM_SCENARIOS]
    return runs


def every_run(quick: bool, arms: bool, replays: int) -> None:
    """Controller.update in every run of mpic reproduce: the closed loop's, plain impedance control's in the same
    closed loop, and per cycle the least of `replays` tight-loop replays of the MPIC's inputs (the code's own
    cost, with most of the machine's interruptions and the simulator's cache traffic removed)."""
    print(f"Controller.update [µs] in every run of `mpic reproduce{' --quick' if quick else ''}` with the MPIC: "
          f"median / p99 / max; the replays' torques equal to the run's in every cycle")
    print(f"| run | cycles | closed loop, MPIC | closed loop, plain impedance control | per cycle the least of "
          f"{replays} replays | replays bit-identical |")
    print("|---|---|---|---|---|---|")
    worst = {"closed": [0.0, 0.0], "baseline": [0.0, 0.0], "least": [0.0, 0.0]}
    for name, scenario in reproduce_runs(quick, arms):
        rec = Recorded(scenario)
        baseline = runner.run(scenario, "impedance").log["update_time_us"]
        runs = [rec.replay() for _ in range(replays)]
        least = np.min([u for u, _ in runs], axis=0)
        for key, u in (("closed", rec.closed), ("baseline", baseline), ("least", least)):
            worst[key] = [max(worst[key][0], np.percentile(u, 99)), max(worst[key][1], u.max())]
        print(f"| {name} | {least.size} | {stats(rec.closed)} | {stats(baseline)} | {stats(least)} | "
              f"{all(same for _, same in runs)} |", flush=True)
    for key, label in (("closed", "closed loop, MPIC"), ("baseline", "closed loop, plain impedance control"),
                       ("least", f"least of {replays} replays")):
        print(f"{label}: largest p99 {worst[key][0]:.1f} µs, largest max {worst[key][1]:.0f} µs")
    print_machine(interruptions())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="rectangle_hri")
    ap.add_argument("--Np", type=int, default=10)
    ap.add_argument("--backend", default="dual")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--replays", type=int, default=5)
    ap.add_argument("--every-run", action="store_true", help="every run of mpic reproduce instead (full length)")
    ap.add_argument("--quick", action="store_true", help="with --every-run: those of mpic reproduce --quick")
    ap.add_argument("--no-arms", action="store_true", help="with --every-run: the UR5's runs only")
    args = ap.parse_args()
    if args.every_run:
        return every_run(args.quick, not args.no_arms, max(2, args.replays))
    scenario = load_scenario(args.scenario, quick=True,
                             overrides=[f"controller.mpic.Np={args.Np}", f"task.duration={args.duration}",
                                        f"controller.mpic.solver.backend={args.backend}"])
    rec = Recorded(scenario)
    baseline = runner.run(scenario, "impedance").log["update_time_us"]
    runs = [rec.replay() for _ in range(max(2, args.replays))]
    same = all(ok for _, ok in runs)
    u1, u2 = runs[0][0], runs[1][0]
    print(f"{args.scenario}, Np = {args.Np}, {args.backend}: Controller.update [µs], median / p99 / max "
          f"({len(rec.inputs)} cycles; every replay's torques equal to the run's in every cycle: {same})")
    closed = rec.closed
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
    print_machine(gaps)


if __name__ == "__main__":
    main()
