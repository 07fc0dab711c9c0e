"""The time budget under the machine's interruptions: the issue's stream (no norm limits) at a long horizon under a
budget tight enough that most cycles run out of it, with and without solver.time_budget_margin_us, the runs
interleaved. "over": cycles that ran out (status over_budget: the previous plan shifted and completed by braking,
every hard bound kept); "late": cycles whose whole update took longer than the budget, and by how much at most. An
interruption that comes after the solve's last check makes a cycle late; the margin keeps time back for it.

    python benchmarks/bench_budget.py [--Np 200] [--budget-us 250] [--margins 0 25] [--repeats 2]
"""

from __future__ import annotations

import argparse

import bench_qp
import mpic


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--Np", type=int, default=200)
    ap.add_argument("--budget-us", type=float, default=250.0)
    ap.add_argument("--margins", type=float, nargs="*", default=[0.0, 25.0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--cycles", type=int, default=bench_qp.FULL_CYCLES)
    args = ap.parse_args()
    bench_qp.NORM_LIMITS = False
    print(f"Np = {args.Np}, budget {args.budget_us:g} µs, {args.cycles} cycles; update [µs]: median / p99 / p99.9 / "
          "max")
    print("| margin [µs] | update | over | late | late by at most [µs] |")
    print("|---|---|---|---|---|")
    for _ in range(args.repeats):
        for margin in args.margins:
            bench_qp.BUDGET_MARGIN_US = margin
            t, st, _ = bench_qp.run_stream(args.Np, mpic.QpBackend.dual, args.cycles, budget_us=args.budget_us)
            over = sum(s == mpic.Status.over_budget for s in st)
            late = t[t > args.budget_us] - args.budget_us
            worst = f"{late.max():.1f}" if late.size else "-"
            print(f"| {margin:g} | {bench_qp.stats(t)} | {over} | {late.size} | {worst} |", flush=True)


if __name__ == "__main__":
    main()
