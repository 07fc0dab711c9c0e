"""One episode of a campaign: what is drawn for it, its run on the simulated arm, and the invariants checked on
its log, as one flat row."""

from __future__ import annotations

import json
import math
import time
import traceback

import numpy as np

from mpic._core import ControllerStatus
from mpic.campaign.spec import _INDEX, CampaignSpec, _yaml, base_value, rng_for
from mpic.sim.trajectory import build_path

PUSH_RESISTED_N = 80.0  # pushes up to this are within what the UR5's torques resist in the built-in poses
SPEED_MARGIN = 1.10  # actual TCP speed allowed over the limit while a resisted push acts
RECOVERY_S = 0.2  # after an overpowering push the TCP is below the limit again within this
FAULT_REPORT_S = 0.025  # a fault longer than the staleness limit is reported within this

INVARIANTS = ("ok_command_excess", "ok_command_speed", "ok_tcp_speed", "ok_joints", "ok_finite_torque",
              "ok_fault_reported")
WALL_COLUMNS = ("episode_wall_s", "wall_time_s", "realtime_factor")  # what differs between two runs of one spec


def draw_episode(spec: CampaignSpec, i: int) -> dict:
    """The overrides of episode i (dotted keys, as `--set`), each drawn from its own generator."""
    scenario = spec.base_scenario()
    duration = spec.duration
    draw: dict = {"task.duration": duration}
    if spec.pushes is not None:
        draw["human"] = spec.pushes.draw(rng_for(spec.seed, i, "pushes"), duration)
    if spec.bound is not None:
        start = build_path(scenario.task.path).sample(scenario.period, scenario.task.lead_in,
                                                      scenario.task.tail).p[0]
        draw.update(spec.bound.draw(rng_for(spec.seed, i, "bound"), start))
        if spec.wall is not None:
            draw["walls"] = spec.wall.draw(rng_for(spec.seed, i, "wall"), draw, start, duration)
    for key, dist in spec.fields.items():
        m = _INDEX.match(key)
        name = m.group("key") if m else key
        rng = rng_for(spec.seed, i, key)
        if m:
            current = list(draw.get(name, base_value(scenario, name)))
            k = int(m.group("i"))
            current[k] = dist.draw(rng, current[k])
            draw[name] = current
        else:
            draw[name] = dist.draw(rng, base_value(scenario, name))
    if spec.faults is not None:
        draw["faults"] = spec.faults.draw(rng_for(spec.seed, i, "faults"), duration)
    draw["laws"] = [spec.law]
    return draw


def overrides_of(draw: dict) -> list[str]:
    return [f"{k}={_yaml(v)}" for k, v in draw.items()]


def _cell(value):
    """A table cell: numbers and strings as they are, anything else as JSON."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.generic):
        return value.item()
    return json.dumps(value)


def simulate_episode(spec: CampaignSpec, i: int, draw: dict | None = None):
    """Episode i in full: (what was drawn, the scenario, the RunResult with its log); `draw`: episode i's
    draw_episode, when the caller has it already."""
    from mpic.sim.runner import run

    if draw is None:
        draw = draw_episode(spec, i)
    scenario = spec.base_scenario(overrides_of(draw))
    return draw, scenario, run(scenario, spec.law)


def run_episode(spec: CampaignSpec, i: int) -> dict:
    """Episode i as one flat row: what was drawn, the summary (the fields in spec.record, or all), the invariants,
    the wall time. An episode that raises is a row with its traceback in `error`, never lost."""
    wall = time.perf_counter()
    row: dict = {"episode": i, "seed": spec.seed, "error": ""}
    try:
        draw = draw_episode(spec, i)
        for key, value in draw.items():
            if key not in ("task.duration", "laws"):
                row[key] = _cell(value)
        draw, scenario, result = simulate_episode(spec, i, draw)
        log, s = result.log, result.summary
        row["push_max_n"] = float(np.linalg.norm(log["f_human"], axis=1).max())  # overlapping pushes: their sum
        keep = set(spec.record) if spec.record is not None else None
        for k, v in s.items():
            if not isinstance(v, dict) and (keep is None or k in keep or k in _NEEDED):
                row[k] = _cell(v)
        row.update(invariants(log, s, draw.get("human", []), draw.get("faults", []), scenario))
    except Exception:  # recorded, never lost
        row["error"] = traceback.format_exc()
    row["episode_wall_s"] = time.perf_counter() - wall
    return row


# Summary fields the invariants and the campaign's figures read, kept whatever spec.record says.
_NEEDED = ("commanded_excess_growth_m", "max_commanded_speed_mps", "max_tcp_speed_mps", "max_joint_limit_excess_rad",
           "nonfinite_torque_cycles", "max_tcp_position_excess_m", "start_position_excess_m", "speed_limit_mps",
           "fault_cycles", "first_fault_s")


def invariants(log: dict, s: dict, pushes: list, faults: list, scenario) -> dict:
    """The safety invariants of "Safety below the command", measured on the arm's log."""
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
    out["ok_tcp_speed"] = bool(s["max_tcp_speed_mps"] <= SPEED_MARGIN * limit if resisted
                               else out["tcp_speed_after_push_mps"] <= limit)
    params = scenario.controller_parameters()
    # A fault is expected to latch if it lasts longer than the staleness limit and ends inside the episode.
    end = float(t[-1]) if len(t) else 0.0
    out["fault_expected"] = bool(faults and faults[0]["duration"] > params.safety.fault_time + params.period
                                 and faults[0]["start"] + params.safety.fault_time + FAULT_REPORT_S <= end)
    detected = None
    if faults:
        f = faults[0]
        fault = log["status"].astype(int) == int(ControllerStatus.fault.value)
        hit = fault & (t >= f["start"])
        detected = float(t[np.argmax(hit)] - f["start"]) if hit.any() else None
    out["fault_latency_s"] = detected
    out["ok_fault_reported"] = bool((not out["fault_expected"])
                                    or (detected is not None and detected <= FAULT_REPORT_S))
    return out


def excess_growth(row: dict) -> float:
    """How far the TCP went past the bounds beyond where it started [m]."""
    x = row.get("max_tcp_position_excess_m", math.nan)
    return float(x) - float(row.get("start_position_excess_m", 0.0))
