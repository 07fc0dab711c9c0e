"""The safety invariants of a campaign's episodes, measured on the arm's log (the plant's TCP, joints, torques),
with the margins they allow."""

from __future__ import annotations

import math

import numpy as np

from mpic._core import ControllerStatus
from mpic.sim.metrics import PORT_TOLERANCE_J

PUSH_RESISTED_N = 80.0  # pushes up to this are within what the UR5's torques resist in the built-in poses
SPEED_MARGIN = 1.10  # actual TCP speed allowed over the limit while a resisted push acts
RECOVERY_S = 0.2  # after an overpowering push the TCP is below the limit again within this
FAULT_REPORT_S = 0.025  # a fault longer than the staleness limit is reported within this

INVARIANTS = ("ok_command_excess", "ok_command_speed", "ok_tcp_speed", "ok_joints", "ok_finite_torque",
              "ok_fault_reported", "ok_port", "ok_tank_level")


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
    # Passivity at the human port, on the plant: W(t) >= −(E(0) + T(0)) − tolerance every cycle; the tank's level
    # within [minimum, maximum] (where it runs).
    tank = s["tank"]
    out["port_margin_j"] = tank["port_margin_j"]
    out["ok_port"] = bool(tank["port_margin_j"] >= -PORT_TOLERANCE_J)
    params = scenario.controller_parameters()
    tp = params.tank
    out["ok_tank_level"] = bool(not tank["enabled"] or (tank["min_level_j"] >= tp.minimum - 1e-12
                                                        and tank["max_level_j"] <= tp.maximum + 1e-12))
    out["ok_tcp_speed"] = bool(s["max_tcp_speed_mps"] <= SPEED_MARGIN * limit if resisted
                               else out["tcp_speed_after_push_mps"] <= limit)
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
