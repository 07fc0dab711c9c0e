"""The figures of a run (summary.json): tracking, bound and speed excess on the command and on the arm, solve and
update times, the safety limits, PFL, SSM and impedance changes."""

from __future__ import annotations

import math

import numpy as np

from mpic._core import ControllerStatus, Status
from mpic.sim.scenario import Scenario


def summarise(log: dict, law: str, scenario: Scenario, wall: float, params) -> dict:
    """The run's figures; every bound excess is ConstraintParameters.excess of the user's bounds (base frame:
    axis bounds, half-spaces, the speed limit), the one definition the MPIC and the clamped law use."""
    t = log["t"]
    mm = 1000.0
    e_ref = np.abs(log["p"] - log["p_d"]).mean(axis=0) * mm
    e_cmd = np.abs(log["p"] - log["p_c"]).mean(axis=0) * mm
    joint_rmse = np.sqrt(((log["q"] - log["q_c"]) ** 2).mean(axis=0))
    bounds = params.mpic.constraints
    pos_excess = lambda x: np.maximum([bounds.position_excess(r) for r in x], 0.0)  # noqa: E731
    vel_excess = lambda x: np.maximum([bounds.velocity_excess(r) for r in x], 0.0)  # noqa: E731
    solve = log["solve_time_us"]
    status = log["mpic_status"].astype(int)
    solved = {int(Status.solved.value), int(Status.solved_unconstrained.value), int(Status.solved_soft.value)}
    qp_not_solved = int(sum(1 for s in status if s not in solved)) if law == "mpic" else 0
    ctrl_status = log["status"].astype(int)
    return {
        "scenario": scenario.name,
        "law": law,
        "duration_s": float(t[-1] + (t[1] - t[0] if len(t) > 1 else 0.0)),
        "cycles": len(t),
        "mean_abs_tracking_error_mm": dict(zip("xyz", e_ref.round(5).tolist(), strict=True)),
        "mean_abs_command_error_mm": dict(zip("xyz", e_cmd.round(5).tolist(), strict=True)),
        "joint_rmse_rad": {f"J{i + 1}": float(f"{v:.4e}") for i, v in enumerate(joint_rmse)},
        "max_commanded_bound_excess_m": float(pos_excess(log["p_c"]).max() if not scenario.walls
                                              else log["position_excess_c"].max()),
        "max_tcp_bound_excess_m": float(pos_excess(log["p"]).max() if not scenario.walls
                                        else log["position_excess_tcp"].max()),
        "max_speed_excess_mps": float(vel_excess(log["v_c"]).max()),
        "max_tcp_speed_excess_mps": float(vel_excess(log["v"]).max()),
        "solve_time_us": {"median": float(np.median(solve)), "p99": float(np.percentile(solve, 99)),
                          "max": float(solve.max())},
        "controller_update_time_us": {"median": float(np.median(log["update_time_us"])),
                                      "p99": float(np.percentile(log["update_time_us"], 99)),
                                      "max": float(log["update_time_us"].max())},
        "qp_not_solved": qp_not_solved,
        **_safety_summary(log),
        **_limits_summary(log, scenario, params),
        "margin": _margin_summary(log, scenario, params),
        "tank": tank_summary(log, params, law),
        "invalid_input_cycles": int((ctrl_status == int(ControllerStatus.invalid_input.value)).sum()),
        "torque_saturated_cycles": int((ctrl_status == int(ControllerStatus.torque_saturated.value)).sum()),
        "realtime_factor": float((t[-1] if len(t) else 0.0) / wall) if wall > 0 else math.inf,
        "wall_time_s": float(wall),
    }


PORT_TOLERANCE_J = 0.01  # the port inequality's tolerance: W(t) >= -(E(0) + T(0)) - this


def tank_summary(log: dict, params, law: str) -> dict:
    """The energy tank and the port inequality on the plant: W(t) = ∫ F_hᵀ v dt (the scripted person's force, the
    TCP's velocity) against −(E(0) + T(0)), E(0) the arm's and the impedance's energy at the start, T(0) the tank's
    initial energy (the same bound with the tank off). port_margin_j = min_t W(t) + E(0) + T(0): the inequality holds
    where it is >= −PORT_TOLERANCE_J."""
    w = log["port_work"]
    bound = -(float(log["arm_energy_0"]) + float(log["tank_initial"]))
    on = bool(params.tank.enabled and law == "mpic")
    level = log["tank_level"]
    return {
        "enabled": on,
        "min_level_j": float(level.min()) if on and len(level) else 0.0,
        "max_level_j": float(level.max()) if on and len(level) else 0.0,
        "ramp_delay_s": float(log["tank_ramp_delay"][-1]) if len(level) else 0.0,
        "reference_delay_s": float(log["tank_reference_delay"][-1]) if len(level) else 0.0,
        "forced_j": float(log["tank_forced"][-1]) if len(level) else 0.0,
        "min_ramp_pace": float(log["tank_ramp_pace"].min()) if len(level) else 1.0,
        "max_reference_lag_m": float(log["tank_reference_lag"].max()) if len(level) else 0.0,
        "min_hold_rejection": float(log["tank_hold_rejection"].min()) if len(level) else 1.0,
        "port_work_min_j": float(w.min()) if len(w) else 0.0,
        "port_work_end_j": float(w[-1]) if len(w) else 0.0,
        "port_bound_j": bound,
        "port_margin_j": float(w.min()) - bound if len(w) else -bound,
    }


PUSH_INTO_N = 5.0  # a person pushes into a bound with at least this force along its outward normal [N]


def _margin_summary(log: dict, scenario: Scenario, params) -> dict:
    """The tracking margin: the largest margins, the cycles they were dropped, and where the arm is while the command
    holds its tightened axis bound (the user's levels, a wall's of that cycle): the TCP's gap to the bound itself
    (positive: inside; its median the price in workspace, its least the arm's excess), over every such cycle and
    over those a person pushes into the bound."""
    bounds = params.mpic.constraints
    n = len(log["t"])
    levels = {}
    for side, sign in (("position_upper", 1.0), ("position_lower", -1.0)):
        vec = np.asarray(getattr(bounds, side), dtype=float)
        for axis in range(3):
            if np.isfinite(vec[axis]):
                levels[(axis, sign)] = np.full(n, vec[axis])
    for j, w in enumerate(scenario.walls):
        levels[(w.axis, 1.0 if w.bound.endswith("upper") else -1.0)] = log["wall_level"][:, j]
    gaps, pushed = [], []
    margin = log["margin_position"]
    for (axis, sign), level in levels.items():
        held = sign * (log["p_c"][:, axis] - level) >= -margin[:, axis] - 1e-6
        gap = sign * (level - log["p"][:, axis])
        gaps.append(gap[held])
        pushed.append(gap[held & (sign * log["f_human"][:, axis] >= PUSH_INTO_N)])
    gaps_all = np.concatenate(gaps) if gaps else np.zeros(0)
    gaps_pushed = np.concatenate(pushed) if pushed else np.zeros(0)
    stat = lambda g: {"cycles": int(g.size), "median_m": float(np.median(g)) if g.size else None,  # noqa: E731
                      "min_m": float(g.min()) if g.size else None}
    return {
        "enabled": bool(params.margin.enabled and params.cartesian_law.name == "mpic"),
        "max_position_m": float(max(margin.max(), log["margin_halfspace"].max())),
        "max_velocity_mps": float(max(log["margin_velocity"].max(), log["margin_speed"].max())),
        "dropped_cycles": int(log["margin_dropped"].astype(bool).sum()),
        "tcp_gap_at_bound": stat(gaps_all),
        "tcp_gap_pushed_into_bound": stat(gaps_pushed),
    }


def _limits_summary(log: dict, scenario: Scenario, params) -> dict:
    """Power and force limiting, separation monitoring, impedance changes: what the command and the arm did."""
    out: dict = {}
    period = float(log["t"][1] - log["t"][0]) if len(log["t"]) > 1 else params.period
    if params.pfl.enabled:
        u = np.asarray(params.pfl.direction, dtype=float)
        along = (lambda v: v @ (u / np.linalg.norm(u))) if np.linalg.norm(u) > 0 else (
            lambda v: np.linalg.norm(v, axis=1))
        limit = log["pfl_speed_limit"]
        out["pfl"] = {
            "direction": u.tolist(), "region": params.pfl.region.name,
            "min_limit_mps": float(limit.min()), "max_limit_mps": float(limit.max()),
            "effective_mass_kg": {"min": float(log["effective_mass"].min()), "max": float(log["effective_mass"].max())},
            "max_command_over_limit": float((along(log["v_c"]) / limit).max()),
            "max_tcp_over_limit": float((along(log["v"]) / limit).max()),
            "max_command_speed_along_mps": float(along(log["v_c"]).max()),
        }
    if scenario.people:
        points = log["human_points"].reshape(len(log["t"]), -1, 3)
        d_c = np.linalg.norm(log["p_c"][:, None, :] - points, axis=2).min(axis=1)
        limit = log["applied_speed_limit"]
        out["ssm"] = {
            "min_separation_m": float(log["separation"].min()),
            "min_command_clearance_m": float(d_c.min() - params.ssm.keep_out),
            "min_speed_limit_mps": float(log["ssm_speed_limit"].min()),
            "max_command_over_limit_mps": float((np.linalg.norm(log["v_c"], axis=1) - limit).max()),
            "max_tcp_over_limit_mps": float((np.linalg.norm(log["v"], axis=1) - limit).max()),
        }
    if scenario.impedance_changes:
        # Each change: the command's largest jerk and velocity step while it ramps (and 0.1 s after), against the
        # largest jerk in the second before it.
        t = log["t"]
        jerk = np.linalg.norm(np.diff(log["a_c"], axis=0), axis=1) / period
        dv = np.linalg.norm(np.diff(log["v_c"], axis=0), axis=1)
        changes = []
        for ch in sorted(scenario.impedance_changes, key=lambda c: c.time):
            during = (t[1:] >= ch.time) & (t[1:] <= ch.time + ch.ramp + 0.1)
            before = (t[1:] >= ch.time - 1.0) & (t[1:] < ch.time)
            if not during.any():
                continue
            changes.append({
                "time_s": ch.time, "ramp_s": ch.ramp,
                "max_jerk_mps3": float(jerk[during].max()),
                "max_jerk_before_mps3": float(jerk[before].max()) if before.any() else 0.0,
                "max_velocity_step_mps": float(dv[during].max()),
            })
        out["impedance_changes"] = {
            "changes": changes,
            "velocity_step_allowed_mps": float(params.mpic.constraints.acceleration_limit * period),
        }
    return out


def _safety_summary(log: dict) -> dict:
    """What the arm and the command did against the safety limits (measured on the plant and the command)."""
    t, status = log["t"], log["status"].astype(int)
    v_c, v = np.linalg.norm(log["v_c"], axis=1), np.linalg.norm(log["v"], axis=1)
    fault = status == int(ControllerStatus.fault.value)
    q, lo, hi = log["q"], log["q_lower"], log["q_upper"]
    joint_excess = float(np.maximum(np.maximum(q - hi[None, :], lo[None, :] - q), 0.0).max()) if len(q) else 0.0
    ex = log["position_excess_c"]
    start = float(ex[0]) if len(ex) else 0.0
    # A start outside the bounds is allowed; the command may then only come closer (running minimum).
    growth = float((ex - np.minimum.accumulate(ex)).max()) if len(ex) else 0.0
    return {
        "speed_limit_mps": float(log["speed_limit"]),
        "max_commanded_speed_mps": float(v_c.max()) if len(v_c) else 0.0,
        "max_tcp_speed_mps": float(v.max()) if len(v) else 0.0,
        "start_position_excess_m": start,
        "commanded_excess_growth_m": growth,
        "max_commanded_position_excess_m": float(ex.max()) if len(ex) else 0.0,
        "max_tcp_position_excess_m": float(log["position_excess_tcp"].max()) if len(ex) else 0.0,
        "max_joint_limit_excess_rad": joint_excess,
        "nonfinite_torque_cycles": int((~np.isfinite(log["tau"])).any(axis=1).sum()),
        "fault_cycles": int(fault.sum()),
        "first_fault_s": float(t[np.argmax(fault)]) if fault.any() else None,
        "fault_reason": int(log["fault_reason"][np.argmax(fault)]) if fault.any() else 0,
        "recovering_cycles": int((status == int(ControllerStatus.recovering.value)).sum()),
        "joint_limited_cycles": int(log["joint_limited"].sum()),
    }
