"""Every number of every built-in scenario's MPIC summary with and without an override, and the ones that move:

    python benchmarks/summary_diff.py controller.tank.enabled=false [--quick] [--share 0.01] [--ignore tank.]

For a change that is meant to leave the reports' figures nearly alone (a stage on by default that should not bind in
the paper's runs): each scenario runs as configured and with the override (the baseline: e.g. the stage switched off);
printed per scenario, the summary fields (nested ones dotted) that differ by more than `share` of their value with the
override, largest first, as "with the override -> as configured". Timing
fields (update and solve times, wall time, real-time factor) are left out: they are noise here; bench_*.py measure
them. Not a test: it lives here as a tool for the code, like torque_digest.py.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

from mpic.sim import runner
from mpic.sim.scenario import list_scenarios, load_scenario

NOISE = ("time_us", "wall_time", "realtime")


def _flat(summary: dict, prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    for key, value in summary.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out[prefix + key] = float(value)
    return out


def _one(job: tuple[str, list[str], bool]) -> dict[str, float]:
    name, overrides, quick = job
    return _flat(runner.run(load_scenario(name, quick=quick, overrides=overrides), "mpic").summary)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("override", help="dotted.key=value, the change compared against the scenario as configured")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--share", type=float, default=0.01, help="print the fields that move by more than this share")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--ignore", action="append", default=[], help="leave out the fields starting with this")
    args = ap.parse_args()
    names = list(list_scenarios())
    jobs = [(n, ov, args.quick) for n in names for ov in ([], [args.override])]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_one, jobs))
    for i, name in enumerate(names):
        base, changed = results[2 * i + 1], results[2 * i]  # the run with the override is the baseline
        moved = []
        for key, y in base.items():
            x = changed.get(key)
            if x is None or x == y or any(n in key for n in NOISE) or any(key.startswith(p) for p in args.ignore):
                continue
            share = abs(x - y) / max(abs(y), 1e-12)
            if share > args.share:
                moved.append((share, key, y, x))
        print(f"{name}: {len(moved)} fields move by more than {100 * args.share:g} %")
        for share, key, y, x in sorted(moved, reverse=True):
            print(f"  {key}: {y:.6g} (with {args.override}) -> {x:.6g} ({100 * share:.1f} %)")


if __name__ == "__main__":
    main()
