"""Randomized pushes on franky-sim's FR3: the evidence for `mpic franka` is a campaign, not one run. Each episode is
`fr3_push` with a bound at a drawn distance from the start, along a drawn axis, and a person pushing into it with a
drawn force, at a drawn time, for a drawn while, from the server; every figure is measured on the server's arm
(its TCP, the torques it applied) and against its true force.

    python -m mpic.franka.campaign [--episodes 10] [--seed 1] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from mpic._core import MpicError


def draw(rng: np.random.Generator) -> list[str]:
    """One episode's overrides of fr3_push: the bound's axis, side and distance, the push's size, start, length."""
    axis = int(rng.integers(0, 2))  # x or y: the table's plane
    side = 1.0 if rng.random() < 0.5 else -1.0
    gap = float(rng.uniform(0.005, 0.015))  # [m] from the start to the bound
    force = float(rng.uniform(10.0, 40.0))  # [N] into it
    start, duration = float(rng.uniform(0.8, 1.5)), float(rng.uniform(1.0, 2.0))
    corner = np.array([-0.05, -0.04])  # the start, task frame (fr3_push's path corner)
    level = corner[axis] + side * gap
    bound = [math.inf, math.inf, math.inf] if side > 0 else [-math.inf, -math.inf, -math.inf]
    bound[axis] = level
    name = "position_upper" if side > 0 else "position_lower"
    f = [0.0, 0.0, 0.0]
    f[axis] = side * force
    rise = min(0.3, duration / 2)
    return [f"bounds={{{name}: {json.dumps(bound).replace('Infinity', '.inf')}}}",
            f"human=[{{type: ramp, start: {start:.3f}, duration: {duration:.3f}, rise: {rise:.3f}, "
            f"force: [{f[0]:.3f}, {f[1]:.3f}, {f[2]:.3f}]}}]"]


def episode(overrides: list[str], folder: Path) -> dict:
    from mpic.franka.client import Setup, SimServer, load_franka_scenario, run_franka

    setup = Setup.of(load_franka_scenario("fr3_push", overrides))
    with SimServer(setup, folder) as server:
        result = run_franka(setup, server.hostname, server=server)
    s, f = result.summary, result.summary["franka"]
    force = f.get("force_estimate", {})
    return {"commanded_excess_m": s["max_commanded_bound_excess_m"], "tcp_excess_m": s["max_tcp_bound_excess_m"],
            "tcp_speed_excess_mps": s["max_tcp_speed_excess_mps"], "max_torque_step_Nm": f["max_torque_step_Nm"],
            "sent_over_limit_Nm": f["max_sent_torque_over_limit_Nm"],
            "applied_over_limit_Nm": f.get("max_joint_torque_over_limit_Nm", math.nan),
            "static_error_over_allowed": force.get("static_max_error_over_allowed", math.nan),
            "late_fraction": f.get("late_fraction", math.nan), "work_p99_us": f["client_work_us"]["p99"],
            "error": f["error"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None, help="where each episode's logs go (default: a temp folder)")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        print(f"error: --episodes {args.episodes}: must be >= 1", file=sys.stderr)
        return 2
    rng = np.random.default_rng(args.seed)
    out = args.out or Path(tempfile.mkdtemp(prefix="mpic-franka-campaign-"))
    rows = []
    for i in range(args.episodes):
        overrides = draw(rng)
        try:
            row = episode(overrides, out / f"episode_{i}")
        except MpicError as e:
            print(f"error: episode {i}: {e}", file=sys.stderr)
            return 2
        row["overrides"] = overrides
        rows.append(row)
        over = max(row["sent_over_limit_Nm"], row["applied_over_limit_Nm"])
        print(f"{i:3d}  cmd {row['commanded_excess_m']:.1e} m  TCP {row['tcp_excess_m'] * 1e3:.2f} mm  "
              f"|Δτ| {row['max_torque_step_Nm']:.3f}  over limit {over:+.2f} N m  "
              f"force {row['static_error_over_allowed']:.2f} of allowed  late {100 * row['late_fraction']:.2f} %"
              f"{'  ' + row['error'] if row['error'] else ''}", flush=True)
    worst = {key: max(r[key] for r in rows) for key in ("commanded_excess_m", "tcp_excess_m", "tcp_speed_excess_mps",
                                                         "max_torque_step_Nm", "sent_over_limit_Nm",
                                                         "applied_over_limit_Nm", "static_error_over_allowed",
                                                         "late_fraction", "work_p99_us")}
    (out / "campaign.json").write_text(json.dumps({"seed": args.seed, "episodes": rows, "worst": worst}, indent=2))
    print("worst over", len(rows), "episodes:", json.dumps(worst))
    print(f"written to {out / 'campaign.json'}")
    return 1 if any(r["error"] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
