"""Runs a campaign's episodes in this process or as Ray tasks, streams the rows to disk as they finish
(resumable), and writes the table, the summary and the report.

The folder holds: spec.yaml (what was run; a rerun into it must be the same spec), episodes.jsonl (one row per
finished episode, appended as they arrive: what a resumed run skips), and, at the end, episodes.parquet,
episodes.csv, summary.json and REPORT.md with its figures.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
import traceback
from collections.abc import Callable
from pathlib import Path

import yaml

from mpic._core import MpicError
from mpic.campaign.episode import WALL_COLUMNS, run_episode
from mpic.campaign.invariants import INVARIANTS, PUSH_RESISTED_N, excess_growth
from mpic.campaign.spec import CampaignSpec, parse_spec

Progress = Callable[[int, int, dict], None]  # (done, total, running counts of failed invariants)


def _spec_record(spec: CampaignSpec) -> dict:
    data = dict(spec.source)
    data.update({"scenario": spec.scenario, "seed": spec.seed, "duration": spec.duration, "law": spec.law,
                 "set": dict(spec.set)})
    return data


def _complete_lines(out: Path) -> list[str]:
    """The lines of episodes.jsonl that hold a whole row (a line cut short by a kill does not)."""
    path = out / "episodes.jsonl"
    lines = []
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                json.loads(line)
            except json.JSONDecodeError:
                continue
            lines.append(line)
    return lines


def read_rows(out: Path) -> list[dict]:
    """The rows finished so far (a line cut short by a kill is dropped)."""
    return [json.loads(line) for line in _complete_lines(out)]


def _open_folder(spec: CampaignSpec, out: Path) -> list[dict]:
    out.mkdir(parents=True, exist_ok=True)
    record = _spec_record(spec)
    path = out / "spec.yaml"
    if path.is_file():
        before = yaml.safe_load(path.read_text())
        if before != json.loads(json.dumps(record)):
            raise MpicError(f"--out {out}: holds a campaign of another spec (see its spec.yaml); "
                            "use a new --out, or the same spec and seed to resume")
    else:
        path.write_text(yaml.safe_dump(json.loads(json.dumps(record)), sort_keys=False))
    # Only whole rows stay: the rows this run appends must not be glued onto a line a kill cut short.
    lines = _complete_lines(out)
    (out / "episodes.jsonl").write_text("".join(line + "\n" for line in lines))
    return [json.loads(line) for line in lines]


def load_folder_spec(out: Path) -> CampaignSpec:
    path = out / "spec.yaml"
    if not path.is_file():
        raise MpicError(f"DIR = {str(out)!r}: no spec.yaml: not a campaign folder")
    return parse_spec(yaml.safe_load(path.read_text()), "spec.yaml")


def _count(counts: dict, row: dict) -> None:
    """Adds a row to the running counts of errors and failed invariants."""
    if row.get("error"):
        counts["errors"] += 1
    else:
        for name in INVARIANTS:
            counts[name] += not row.get(name, True)


def _ray_episode(spec: CampaignSpec, i: int) -> dict:
    # Test hook: the first task to see this file missing creates it and kills its worker process, as a crash
    # would (the task is then retried by Ray).
    marker = os.environ.get("MPIC_CAMPAIGN_DIE_ONCE")
    if marker and not os.path.exists(marker):
        Path(marker).touch()
        os._exit(1)
    return run_episode(spec, i)


def _run_ray(spec: CampaignSpec, todo: list[int], workers: int, address: str | None, emit) -> None:
    try:
        import ray
    except ImportError:
        raise MpicError("--workers: Ray is not installed (pip install ray), so only --workers 1 runs") from None
    started = not ray.is_initialized()
    if started:
        kwargs = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        if address:
            ray.init(address=address, **kwargs)
        else:
            # A private local instance: all cores, or --workers of them; a small object store (rows are small).
            ray.init(num_cpus=workers or os.cpu_count(), object_store_memory=200 * 1024 * 1024, **kwargs)
    try:
        task = ray.remote(num_cpus=1, max_retries=3)(_ray_episode)  # a worker that dies is retried
        ref = ray.put(spec)  # parsed and checked once, shared by every task
        pending = {task.remote(ref, i): i for i in todo}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                i = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except Exception:  # retries used up: an error row, never a lost episode
                    row = {"episode": i, "seed": spec.seed, "error": traceback.format_exc(), "episode_wall_s": 0.0}
                emit(row)
    finally:
        if started:
            ray.shutdown()


def run_campaign(spec: CampaignSpec, out: Path, episodes: int | None = None, workers: int = 0,
                 address: str | None = None, progress: Progress | None = None, worst: int = 3,
                 gifs: bool = True) -> dict:
    """Runs episodes 0..N-1 of `spec` (N = episodes or spec.episodes) not yet in `out`, with `workers` Ray
    workers (0: all cores; 1: in this process, without Ray) or on the cluster at `address`; then writes the
    table, summary.json and REPORT.md (replaying the `worst` worst episodes)."""
    n = episodes or spec.episodes
    rows = [r for r in _open_folder(spec, out) if r["episode"] < n]
    done = {r["episode"] for r in rows}
    todo = [i for i in range(n) if i not in done]
    wall = time.perf_counter()
    skipped = len(done)
    counts = dict.fromkeys(("errors", *INVARIANTS), 0)
    for row in rows:
        _count(counts, row)
    with open(out / "episodes.jsonl", "a") as sink:
        def emit(row: dict) -> None:
            sink.write(json.dumps(row, default=str) + "\n")
            sink.flush()
            rows.append(row)
            _count(counts, row)
            if progress:
                progress(len(rows), n, dict(counts))

        if progress:
            progress(len(rows), n, dict(counts))
        if workers == 1 and not address:
            for i in todo:
                emit(run_episode(spec, i))
        elif todo:
            _run_ray(spec, todo, workers, address, emit)
    rows.sort(key=lambda r: r["episode"])
    summary = summarise(rows)
    summary.update({"name": spec.name, "scenario": spec.scenario, "seed": spec.seed, "duration_s": spec.duration,
                    "law": spec.law, "workers": workers if not address else address, "resumed_episodes": skipped,
                    "wall_time_s": time.perf_counter() - wall})
    write_table(rows, out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    from mpic.campaign.report import write_report

    write_report(spec, rows, summary, out, worst=worst, gifs=gifs)
    return summary


def columns(rows: list[dict]) -> list[str]:
    keys: list[str] = []
    seen = set()
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                keys.append(k)
    return keys


def write_table(rows: list[dict], out: Path) -> None:
    """episodes.parquet (pyarrow) and episodes.csv, one row per episode, sorted by episode."""
    keys = columns(rows)
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(rows)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return
    table = {}
    for k in keys:
        values = [r.get(k) for r in rows]
        kinds = {type(v) for v in values if v is not None}
        if kinds <= {int, float} and kinds:
            values = [None if v is None else float(v) for v in values] if float in kinds else values
        elif not kinds <= {bool} and not kinds <= {str}:
            values = [None if v is None else str(v) for v in values]
        table[k] = values
    pq.write_table(pa.table(table), out / "episodes.parquet")


def identical_tables(a: list[dict], b: list[dict]) -> bool:
    """The same rows, wall-time columns aside."""
    def strip(rows):
        return [{k: v for k, v in r.items() if k not in WALL_COLUMNS} for r in sorted(rows, key=lambda r: r["episode"])]
    return strip(a) == strip(b)


def _pct(values: list[float], q: float) -> float | None:
    if not values:
        return None
    values = sorted(values)
    k = (len(values) - 1) * q
    lo = math.floor(k)
    hi = min(lo + 1, len(values) - 1)
    return values[lo] + (values[hi] - values[lo]) * (k - lo)


def summarise(rows: list[dict]) -> dict:
    """The campaign's figures: counts, invariants (which failed where), maxima and percentiles."""
    good = [r for r in rows if not r.get("error")]
    out: dict = {"episodes": len(rows), "errors": len(rows) - len(good),
                 "error_episodes": [r["episode"] for r in rows if r.get("error")][:50]}
    for name in INVARIANTS:
        failed = [r["episode"] for r in good if not r.get(name, False)]
        out[name] = {"passed": len(good) - len(failed), "failed": len(failed), "failed_episodes": failed[:50]}
    light = [r for r in good if r["push_max_n"] <= PUSH_RESISTED_N]
    within = [r for r in light if excess_growth(r) <= 1e-3]
    out["tcp_excess_within_1mm_share_pushes_le_80N"] = len(within) / len(light) if light else 1.0
    within_half = [r for r in light if excess_growth(r) <= 5e-4]
    out["tcp_excess_within_0_5mm_share_pushes_le_80N"] = len(within_half) / len(light) if light else 1.0
    out["max_commanded_excess_growth_m"] = max((r["commanded_excess_growth_m"] for r in good), default=0.0)
    out["max_commanded_speed_mps"] = max((r["max_commanded_speed_mps"] for r in good), default=0.0)
    res = [r["max_tcp_speed_mps"] for r in good if r["resisted"]]
    out["max_tcp_speed_resisted_mps"] = max(res, default=0.0)
    out["max_tcp_speed_after_overpowering_push_mps"] = max(
        (r["tcp_speed_after_push_mps"] for r in good if not r["resisted"]), default=0.0)
    lat = [r["fault_latency_s"] for r in good if r["fault_expected"] and r["fault_latency_s"] is not None]
    out["max_fault_latency_s"] = max(lat, default=None)
    out["faults_expected"] = sum(1 for r in good if r["fault_expected"])
    out["max_joint_limit_excess_rad"] = max((r["max_joint_limit_excess_rad"] for r in good), default=0.0)
    for key, values in (("tcp_excess_growth_m", [excess_growth(r) for r in good]),
                        ("max_tcp_speed_mps", [r["max_tcp_speed_mps"] for r in good])):
        out[f"{key}_percentiles"] = {f"p{int(100 * q)}": _pct(values, q) for q in (0.5, 0.9, 0.99, 1.0)}
    out["all_invariants_hold"] = out["errors"] == 0 and all(out[n]["failed"] == 0 for n in INVARIANTS)
    return out
