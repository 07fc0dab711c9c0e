"""Every backend on random problems whose limits may contradict each other, against an independent solver.

    python benchmarks/bench_contract.py [--instances 150] [--seed 1] [--repeats 3]

The instances of tests/python/qp_reference.py (Np 3–25, periods 1–10 ms, every discretisation, half-spaces across
the box, crossed bounds, starts outside), each one Mpic's first update after its reset (cold: the worst case), with
the default settings. Printed per backend: how many commands are the reference's (quadprog on the hard problem where
feasible, else on the soft one) within 1e-9 m and 1e-9 m/s (or a feasible plan of no higher cost:
tests/python/qp_reference.py agrees), how many updates the slowest instance took to reach it (a solve cut by the
work bound falls back and goes on in the next update), and the update times, median / p99 / max [µs], on the
feasible and on the infeasible instances. The soft problem is solved by the structured interior point
(solver.soft_interior_point, the default) whatever the backend; the first row is the dual backend with the soft
problem by the dual active set instead, the baseline of the medians' ratios, same run. Then the same instances run
on for 30 updates: the soft updates after the first. Every update runs --repeats times (the same update each time:
its bounds count work, not time) and its time is the least of them, so that a stall of the machine is not read as
the solver's; the slowest update of any one run is printed as well.
"""

from __future__ import annotations

import argparse
import pathlib
import platform
import sys

import mpic
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "tests" / "python"))
from qp_reference import agrees, first_update, instance, step  # noqa: E402

# (label, backend, soft problem by the structured interior point): the first row is the baseline of the ratios, the
# dual backend with the soft problem by the dual active set (solver.soft_interior_point = false).
CONFIGS = [("dual, soft by the dual active set", mpic.QpBackend.dual, False),
           ("dual", mpic.QpBackend.dual, True),
           ("qpoases", mpic.QpBackend.qpoases, True),
           ("eiquadprog", mpic.QpBackend.eiquadprog, True)]


def stats(t) -> str:
    t = np.asarray(t)
    return f"{np.median(t):.0f} / {np.percentile(t, 99):.0f} / {t.max():.0f}" if t.size else "-"


def run(problems, backend, interior_point: bool, check: bool) -> dict:
    """Every instance's first update and the 29 after it, on `backend`: the update times (first: feasible or not,
    and whether the period is <= 2 ms; later: the soft ones), and with `check` the agreement with the reference."""
    r = {"right": 0, "wrong": 0, "feasible": [], "first": [], "short": [], "later": [], "iterations": [],
         "reached": []}
    for problem in problems:
        _, Ts, _, _, f, ref, limits = problem
        problem[0].solver.soft_interior_point = interior_point
        ctrl, out = first_update(problem, backend)
        if out.status == mpic.Status.solved_unconstrained:
            continue
        ok, feasible, _ = agrees(ctrl, out, Ts) if check else (True, out.status == mpic.Status.solved, None)
        r["first"].append(out.info.solve_time_us)
        r["feasible"].append(feasible)
        r["short"].append(Ts <= 0.002)
        if not feasible:
            r["iterations"].append(out.info.iterations)
        r["right"] += ok
        r["wrong"] += not ok
        updates, a_prev = 1, np.array(out.command.a)
        for _ in range(29):
            o = step(ctrl, f, ref, limits)
            if check and not ok and o.status != mpic.Status.solved_unconstrained:
                ok = agrees(ctrl, o, Ts, a_prev)[0]
                updates += 1
            a_prev = np.array(o.command.a)
            if o.info.used_soft:
                r["later"].append(o.info.solve_time_us)
        r["reached"].append(updates if ok else np.inf)
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=150)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs of every update: its time is the least of them (the machine's own stalls left out)")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    problems = [instance(rng) for _ in range(args.instances)]
    rows = {}
    for label, backend, interior_point in CONFIGS:
        # The updates are the same in every run (their bounds count work, not time), so each one's least time is
        # its own cost; the largest time of any one run is printed beside it.
        runs = [run(problems, backend, interior_point, check=k == 0) for k in range(max(args.repeats, 1))]
        r = runs[0]
        first = np.min([x["first"] for x in runs], axis=0)
        later = np.min([x["later"] for x in runs], axis=0) if r["later"] else np.array([])
        feasible, short = np.asarray(r["feasible"], dtype=bool), np.asarray(r["short"], dtype=bool)
        worst = max(max(x["first"] + x["later"]) for x in runs)
        rows[label] = (r, {True: first[feasible], False: first[~feasible]}, later, first[short], worst)
    baseline = CONFIGS[0][0]
    base = {k: np.median(rows[baseline][1][k]) for k in (True, False)}
    base_later = np.median(rows[baseline][2])
    print(f"# {platform.machine()} / {platform.python_implementation()} {platform.python_version()}; "
          f"{args.instances} instances (seed {args.seed}); first update after reset, default settings; times in µs "
          f"(median / p99 / max), each update's least of {args.repeats} runs; medians as ratios to '{baseline}', "
          "same run")
    print("| backend (soft problem) | the reference's command at the first update | updates to reach it, most | "
          "feasible: instances, time | infeasible: instances, time | infeasible: iterations, median / max | "
          "soft updates after the first (30 per instance) | first updates at periods <= 2 ms: instances, time | "
          "slowest update of any one run |")
    print("|---|---|---|---|---|---|---|---|---|")
    for label, (r, times, later, short, worst) in rows.items():
        cells = [f"{r['right']} of {r['right'] + r['wrong']}", f"{max(r['reached']):g}"]
        for k in (True, False):
            cells.append(f"{len(times[k])}, {stats(times[k])} ({np.median(times[k]) / base[k]:.1f}×)")
        cells.append(f"{np.median(r['iterations']):.0f} / {np.max(r['iterations'])}")
        cells.append(f"{len(later)}, {stats(later)} ({np.median(later) / base_later:.1f}×)")
        cells.append(f"{len(short)}, {stats(short)}")
        cells.append(f"{worst:.0f}")
        print(f"| {label} | {' | '.join(cells)} |", flush=True)


if __name__ == "__main__":
    main()
