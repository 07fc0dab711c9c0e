"""`mpic campaign`: many randomized episodes of one scenario, one row each, and the safety invariants.

Each episode i is drawn from its own generator seeded with (campaign seed, i), so it can be rerun alone
(`draw_episode`). An episode is the base scenario with: 0-2 pushes of 0-150 N in any direction (one in five
straight up) at any time; a position bound on a random axis and side, placed from 2 cm behind the start (the
arm starts outside it) to 6 cm ahead (never below the rigid surface the tool rests on: that is out of
reach); the tool mass ±40 %; and, in half the episodes, one sensor fault
(F/T NaN, inf, spike, stuck; a joint offset or frozen joint readings) of 2-200 ms.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mpic._core import ControllerStatus
from mpic.sim.faults import KINDS as FAULT_KINDS
from mpic.sim.scenario import load_scenario
from mpic.sim.trajectory import build_path

PUSH_RESISTED_N = 80.0  # pushes up to this are within what the UR5's torques resist in the built-in poses
SPEED_MARGIN = 1.10  # actual TCP speed allowed over the limit while a resisted push acts
RECOVERY_S = 0.2  # after an overpowering push the TCP is below the limit again within this
FAULT_REPORT_S = 0.025  # a fault longer than the staleness limit is reported within this


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def draw_episode(base: str, i: int, seed: int, duration: float = 4.0) -> dict:
    """The overrides (dotted keys, as `--set`) of episode i, and what was drawn."""
    rng = np.random.default_rng([seed, i])
    scenario = load_scenario(base)
    start = build_path(scenario.task.path).sample(scenario.period,
                                                  scenario.task.lead_in, scenario.task.tail).p[0]
    pushes = []
    for _ in range(int(rng.integers(0, 3))):
        direction = np.array([0.0, 0.0, 1.0]) if rng.random() < 0.2 else _unit(rng)
        kind = str(rng.choice(["step", "ramp", "bump"]))
        dur = float(rng.uniform(0.1, 1.2))
        push = {"type": kind, "start": float(rng.uniform(0.2, duration - 0.6)), "duration": dur,
                "force": (float(rng.uniform(0.0, 150.0)) * direction).round(3).tolist()}
        if kind == "ramp":
            push["rise"] = min(0.2, dur / 2)
        pushes.append(push)
    axis, upper = int(rng.integers(0, 3)), bool(rng.random() < 0.5)
    offset = float(rng.uniform(-0.02, 0.06))  # < 0: the start is outside the bound
    if axis == 2 and upper:  # not below the rigid surface the tool rests on: out of reach, not a bound
        offset = max(offset, 0.0)
    lower_b, upper_b = [-math.inf] * 3, [math.inf] * 3
    if upper:
        upper_b[axis] = float(start[axis] + offset)
    else:
        lower_b[axis] = float(start[axis] - offset)
    faults = []
    if rng.random() < 0.5:
        kind = str(rng.choice(FAULT_KINDS))
        fault = {"type": kind, "start": float(rng.uniform(0.5, duration - 0.5)),
                 "duration": float(rng.uniform(0.002, 0.2)), "channel": int(rng.integers(0, 6))}
        if kind == "wrench_spike":
            fault["channel"] = int(rng.integers(0, 3))
            fault["magnitude"] = float(rng.choice([-1, 1]) * rng.uniform(250.0, 450.0))
        if kind == "joint_offset":
            fault["magnitude"] = float(rng.choice([-1, 1]) * rng.uniform(0.05, 2 * math.pi))
        faults.append(fault)
    return {
        "task.duration": duration,
        "human": pushes,
        "bounds.position_lower": lower_b,
        "bounds.position_upper": upper_b,
        "plant.tool.mass": float(scenario.plant.tool.mass * rng.uniform(0.6, 1.4)),
        "faults": faults,
        "laws": ["mpic"],
    }


def _overrides(draw: dict) -> list[str]:
    return [f"{k}={json.dumps(v).replace('Infinity', '.inf')}" for k, v in draw.items()]


def run_episode(base: str, i: int, seed: int, duration: float, overrides: tuple[str, ...] = ()) -> dict:
    """One episode: its drawn parameters, its summary and the invariants, as one flat row. `overrides`
    (dotted `key=value`, as `--set`) apply to every episode before the draw."""
    from mpic.sim.runner import run

    wall = time.perf_counter()
    draw = draw_episode(base, i, seed, duration)
    row: dict = {"episode": i, "seed": seed}
    pushes, faults = draw["human"], draw["faults"]
    row["pushes"] = json.dumps(pushes)
    row["bound"] = json.dumps({"lower": draw["bounds.position_lower"], "upper": draw["bounds.position_upper"]})
    row["tool_mass_kg"] = draw["plant.tool.mass"]
    row["fault"] = json.dumps(faults[0]) if faults else ""
    try:
        scenario = load_scenario(base, overrides=list(overrides) + _overrides(draw))
        result = run(scenario, "mpic")
        log, s = result.log, result.summary
        row["push_max_n"] = float(np.linalg.norm(log["f_human"], axis=1).max())  # pushes may overlap: their sum
        row.update({k: v for k, v in s.items() if not isinstance(v, dict)})
        row.update(_invariants(log, s, pushes, faults, scenario))
        row["error"] = ""
    except Exception:  # an episode that raises is recorded, never lost
        row["error"] = traceback.format_exc()
    row["episode_wall_s"] = time.perf_counter() - wall
    return row


def _invariants(log: dict, s: dict, pushes: list, faults: list, scenario) -> dict:
    t, limit = log["t"], s["speed_limit_mps"]
    v = np.linalg.norm(log["v"], axis=1)
    pushing = np.linalg.norm(log["f_human"], axis=1) > 0
    saturated_in_push = bool((log["saturated"][pushing] > 0).any()) if pushing.any() else False
    resisted = float(np.linalg.norm(log["f_human"], axis=1).max()) <= PUSH_RESISTED_N and not saturated_in_push
    push_end = max((p["start"] + p["duration"] for p in pushes), default=0.0)
    after = t >= push_end + RECOVERY_S
    out = {
        "resisted": resisted,
        "ok_command_excess": s["commanded_excess_growth_m"] <= 1e-9,
        "ok_command_speed": s["max_commanded_speed_mps"] <= limit + 1e-9,
        "ok_joints": s["max_joint_limit_excess_rad"] <= 0.0,
        "ok_finite_torque": s["nonfinite_torque_cycles"] == 0,
        "tcp_speed_after_push_mps": float(v[after].max()) if after.any() else 0.0,
    }
    out["ok_tcp_speed"] = (s["max_tcp_speed_mps"] <= SPEED_MARGIN * limit if resisted
                           else out["tcp_speed_after_push_mps"] <= limit)
    params = scenario.controller_parameters()
    out["fault_expected"] = bool(faults and faults[0]["duration"] > params.safety.fault_time + params.period)
    detected = None
    if faults:
        f = faults[0]
        fault = log["status"].astype(int) == int(ControllerStatus.fault.value)
        hit = fault & (t >= f["start"])
        detected = float(t[np.argmax(hit)] - f["start"]) if hit.any() else None
    out["fault_latency_s"] = detected
    out["ok_fault_reported"] = (not out["fault_expected"]) or (detected is not None and detected <= FAULT_REPORT_S)
    return out




INVARIANTS = ("ok_command_excess", "ok_command_speed", "ok_tcp_speed", "ok_joints", "ok_finite_torque",
              "ok_fault_reported")


def summarise(rows: list[dict]) -> dict:
    good = [r for r in rows if not r["error"]]
    out: dict = {"episodes": len(rows), "errors": len(rows) - len(good)}
    for name in INVARIANTS:
        failed = [r["episode"] for r in good if not r[name]]
        out[name] = {"passed": len(good) - len(failed), "failed": len(failed), "failed_episodes": failed[:50]}
    light = [r for r in good if r["push_max_n"] <= PUSH_RESISTED_N]
    within = [r for r in light if r["max_tcp_position_excess_m"] - r["start_position_excess_m"] <= 1e-3]
    out["tcp_excess_within_1mm_share_pushes_le_80N"] = len(within) / len(light) if light else 1.0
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
    out["all_invariants_hold"] = out["errors"] == 0 and all(out[n]["failed"] == 0 for n in INVARIANTS)
    return out


def campaign(base: str, episodes: int, out: Path, seed: int = 0, workers: int | None = None,
             duration: float = 4.0, progress=None, overrides: tuple[str, ...] = ()) -> dict:
    """Runs the episodes (in `workers` processes; 1 = in this process), writes episodes.csv and summary.json."""
    out.mkdir(parents=True, exist_ok=True)
    workers = workers or os.cpu_count() or 1
    rows: list[dict] = []
    wall = time.perf_counter()
    if workers == 1:
        for i in range(episodes):
            rows.append(run_episode(base, i, seed, duration, overrides))
            if progress:
                progress(len(rows), episodes)
    else:
        with ProcessPoolExecutor(workers) as pool:
            for row in pool.map(run_episode, [base] * episodes, range(episodes), [seed] * episodes,
                                [duration] * episodes, [tuple(overrides)] * episodes, chunksize=4):
                rows.append(row)
                if progress:
                    progress(len(rows), episodes)
    summary = summarise(rows)
    summary.update({"scenario": base, "seed": seed, "duration_s": duration, "overrides": list(overrides),
                    "workers": workers,
                    "wall_time_s": time.perf_counter() - wall})
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(rows)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
