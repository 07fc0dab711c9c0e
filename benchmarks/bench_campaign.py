"""How fast campaigns run: the same episodes of the safety spec in this process (--workers 1, the baseline),
as Ray tasks on one worker (Ray's own cost per episode) and on two (the scaling), in one run.

    python benchmarks/bench_campaign.py [--episodes 60] [--duration 4]

Each Ray instance is started and its workers warmed (their first episode imports MuJoCo and Pinocchio) before
the timed run; both are reported apart. Wall times include writing the table and the report (no replays).
Targets (issue "Validation campaigns at scale"): two workers within 1.3 x (serial / 2), that is a scaling
>= 1.54; Ray's overhead <= 5 % of an episode.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

from mpic.campaign import identical_tables, load_spec, parse_spec, read_rows, run_campaign


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=60)
    ap.add_argument("--duration", type=float, default=4.0)
    args = ap.parse_args()
    import ray
    from mpic.campaign import run_episode

    spec = parse_spec({**load_spec("safety").source, "duration": args.duration})
    n = args.episodes
    walls, rows = {}, {}
    run_episode(spec, 0)  # warm: imports, model loading and caches are not the baseline's to pay
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        run_campaign(spec, Path(tmp) / "serial", n, workers=1, worst=0)
        walls["serial"] = time.perf_counter() - start
        rows["serial"] = read_rows(Path(tmp) / "serial")
        for cpus in (1, 2):
            label = f"ray x{cpus}"
            start = time.perf_counter()
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False, configure_logging=False,
                     object_store_memory=200 * 1024 * 1024)
            walls[f"{label} start"] = time.perf_counter() - start
            start = time.perf_counter()
            # Warm each worker (its first episode imports mpic, MuJoCo and Pinocchio), in the instance above.
            run_campaign(spec, Path(tmp) / f"warm{cpus}", 2 * cpus, workers=0, worst=0)
            walls[f"{label} warm-up"] = time.perf_counter() - start
            start = time.perf_counter()
            run_campaign(spec, Path(tmp) / label.replace(" ", ""), n, workers=0, worst=0)
            walls[label] = time.perf_counter() - start
            ray.shutdown()
            rows[label] = read_rows(Path(tmp) / label.replace(" ", ""))
    serial = walls["serial"]
    per_episode = serial / n
    overhead = (walls["ray x1"] - serial) / n
    print(f"{n} episodes of {args.duration:g} s (safety spec), this machine; Ray instances warmed "
          "(start and warm-up reported apart)")
    print(f"  serial (--workers 1):  {serial:7.1f} s  {n / serial:5.2f} episodes/s  (baseline)")
    for cpus in (1, 2):
        label = f"ray x{cpus}"
        cold = walls[label] + walls[f"{label} start"] + walls[f"{label} warm-up"]
        print(f"  Ray, {cpus} worker{'s' if cpus > 1 else ' '}:        {walls[label]:7.1f} s  "
              f"{n / walls[label]:5.2f} episodes/s  scaling {serial / walls[label]:.2f}x "
              f"({walls[label] / (serial / cpus):.2f} x serial / {cpus}); start {walls[f'{label} start']:.1f} s, "
              f"warm-up {walls[f'{label} warm-up']:.1f} s (with them: scaling {serial / cold:.2f}x)")
    print(f"  Ray's overhead per episode (1 worker against serial): {1e3 * overhead:+.1f} ms = "
          f"{100 * overhead / per_episode:+.1f} % of an episode ({1e3 * per_episode:.0f} ms)")
    same = all(identical_tables(rows["serial"], r) for r in rows.values())
    print(f"  identical tables (wall times aside): {same}")
    print(json.dumps({"episodes": n, "walls_s": walls, "overhead_share": overhead / per_episode,
                      "identical": same}))


if __name__ == "__main__":
    main()
