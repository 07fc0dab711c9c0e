"""One episode of a campaign: its draw (draws.py) run on the simulated arm, and the invariants (invariants.py) checked
on its log, as one flat row."""

from __future__ import annotations

import json
import time
import traceback

import numpy as np

from mpic.campaign.draws import draw_episode, overrides_of
from mpic.campaign.invariants import invariants
from mpic.campaign.spec import CampaignSpec

WALL_COLUMNS = ("episode_wall_s", "wall_time_s", "realtime_factor")  # what differs between two runs of one spec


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


