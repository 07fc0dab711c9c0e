"""Every backend on random problems whose limits may contradict each other, against an independent solver.

    python benchmarks/bench_contract.py [--instances 150] [--seed 1]

The instances of tests/python/qp_reference.py (Np 3–25, periods 1–10 ms, every discretisation, half-spaces across
the box, crossed bounds, starts outside), each one Mpic's first update after its reset (cold: the worst case), with
the default settings. Printed per backend: how many commands are the reference's (quadprog on the hard problem where
feasible, else on the soft one) within 1e-9 m and 1e-9 m/s (or a feasible plan of no higher cost:
tests/python/qp_reference.py agrees), how many updates the slowest instance took to reach it (a solve cut by the
work bound falls back and goes on in the next update), and the update times, median / p99 / max [µs], on the
feasible and on the infeasible instances. The soft problem is solved by the structured interior point
(solver.soft_interior_point, the default) whatever the backend; the first row is the dual backend with the soft
problem by the dual active set instead, the baseline of the medians' ratios, same run. Then the same instances run
on for 30 updates: the soft updates after the first.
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=150)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    problems = [instance(rng) for _ in range(args.instances)]
    rows = {}
    for label, backend, interior_point in CONFIGS:
        right = wrong = 0
        times = {True: [], False: []}
        later, iterations, reached, short = [], [], [], []
        for problem in problems:
            _, Ts, _, _, f, ref, limits = problem
            problem[0].solver.soft_interior_point = interior_point
            ctrl, out = first_update(problem, backend)
            if out.status == mpic.Status.solved_unconstrained:
                continue
            ok, feasible, _ = agrees(ctrl, out, Ts)
            times[feasible].append(out.info.solve_time_us)
            if Ts <= 0.002:
                short.append(out.info.solve_time_us)
            if not feasible:
                iterations.append(out.info.iterations)
            right += ok
            wrong += not ok
            updates, a_prev = 1, np.array(out.command.a)
            for _ in range(29):
                o = step(ctrl, f, ref, limits)
                if not ok and o.status != mpic.Status.solved_unconstrained:
                    ok = agrees(ctrl, o, Ts, a_prev)[0]
                    updates += 1
                a_prev = np.array(o.command.a)
                if o.info.used_soft:
                    later.append(o.info.solve_time_us)
            reached.append(updates if ok else np.inf)
        rows[label] = (right, wrong, times, later, iterations, reached, short)
    baseline = CONFIGS[0][0]
    base = {k: np.median(rows[baseline][2][k]) for k in (True, False)}
    base_later = np.median(rows[baseline][3])
    print(f"# {platform.machine()} / {platform.python_implementation()} {platform.python_version()}; "
          f"{args.instances} instances (seed {args.seed}); first update after reset, default settings; times in µs "
          f"(median / p99 / max), medians as ratios to '{baseline}', same run")
    print("| backend (soft problem) | the reference's command at the first update | updates to reach it, most | "
          "feasible: instances, time | infeasible: instances, time | infeasible: iterations, median / max | "
          "soft updates after the first (30 per instance) | first updates at periods <= 2 ms: instances, time |")
    print("|---|---|---|---|---|---|---|---|")
    for label, (right, wrong, times, later, iterations, reached, short) in rows.items():
        cells = [f"{right} of {right + wrong}", f"{max(reached):g}"]
        for k in (True, False):
            cells.append(f"{len(times[k])}, {stats(times[k])} ({np.median(times[k]) / base[k]:.1f}×)")
        cells.append(f"{np.median(iterations):.0f} / {np.max(iterations)}")
        cells.append(f"{len(later)}, {stats(later)} ({np.median(later) / base_later:.1f}×)")
        cells.append(f"{len(short)}, {stats(short)}")
        print(f"| {label} | {' | '.join(cells)} |", flush=True)


if __name__ == "__main__":
    main()
