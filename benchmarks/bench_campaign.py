"""How fast campaigns run: the same episodes of the safety spec in this process (--workers 1, the baseline),
as Ray tasks on one worker (Ray's own cost per episode) and on two (the scaling), in one run.

    python benchmarks/bench_campaign.py [--episodes 60] [--duration 4]

Wall times include starting the local Ray instance (reported apart) and writing the table and the report (no
replays). Targets (issue "Validation campaigns at scale"): two workers within 1.3 x (serial / 2), that is a
scaling >= 1.54; Ray's overhead <= 5 % of an episode.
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
    spec = parse_spec({**load_spec("safety").source, "duration": args.duration})
    n = args.episodes
    walls, rows = {}, {}
    from mpic.campaign import run_episode

    run_episode(spec, 0)  # warm: imports, model loading and caches are not the baseline's to pay
    with tempfile.TemporaryDirectory() as tmp:
        for label, workers in (("serial", 1), ("ray x1", -1), ("ray x2", 2)):
            out = Path(tmp) / label.replace(" ", "")
            start = time.perf_counter()
            if workers == -1:
                import ray

                ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, configure_logging=False,
                         object_store_memory=200 * 1024 * 1024)
                walls["ray init"] = time.perf_counter() - start
                start = time.perf_counter()
                run_campaign(spec, out, n, workers=0, worst=0)  # joins the instance started above (1 CPU)
                walls[label] = time.perf_counter() - start
                ray.shutdown()
            else:
                run_campaign(spec, out, n, workers=workers, worst=0)
                walls[label] = time.perf_counter() - start
            rows[label] = read_rows(out)
    serial = walls["serial"]
    per_episode = serial / n
    overhead = (walls["ray x1"] - serial) / n
    scaling = serial / walls["ray x2"]
    print(f"{n} episodes of {args.duration:g} s (safety spec), this machine")
    print(f"  serial (--workers 1):        {serial:7.1f} s  {n / serial:5.2f} episodes/s  (baseline)")
    print(f"  Ray, 1 worker:               {walls['ray x1']:7.1f} s  {n / walls['ray x1']:5.2f} episodes/s  "
          f"overhead {1e3 * overhead:+.1f} ms/episode = {100 * overhead / per_episode:+.1f} % of one "
          f"(instance start {walls['ray init']:.1f} s apart)")
    print(f"  Ray, 2 workers (with start): {walls['ray x2']:7.1f} s  {n / walls['ray x2']:5.2f} episodes/s  "
          f"scaling {scaling:.2f}x; {walls['ray x2'] / (serial / 2):.2f} x (serial / 2)")
    same = all(identical_tables(rows["serial"], r) for r in rows.values())
    print(f"  identical tables (wall times aside): {same}")
    print(json.dumps({"episodes": n, "walls_s": walls, "scaling": scaling,
                      "overhead_share": overhead / per_episode, "identical": same}))


if __name__ == "__main__":
    main()
