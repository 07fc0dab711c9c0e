"""A behaviour fingerprint of the controller: the SHA-256 of every cycle's torque, bit for bit, in every run of
`mpic reproduce` (every scenario with the MPIC, plain and clamped impedance control, the variants it adds, and
rectangle_free / rectangle_hri on every other arm) and in the first episodes of the built-in safety campaigns (their
sensor faults, pushes and holds). Written before a change that must not change behaviour and checked after it:

    python benchmarks/torque_digest.py --write before.json [--quick] [--episodes 20]
    python benchmarks/torque_digest.py --check before.json      # exit 1 and the runs that differ

Not a benchmark of speed; it lives here because it is a tool for the code, not a test (a full pass takes minutes).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
from mpic.campaign.episode import simulate_episode
from mpic.campaign.spec import load_spec
from mpic.report.arms import ARM_SCENARIOS
from mpic.report.reproduce import variants
from mpic.robots import EXAMPLE_ROBOTS
from mpic.sim import runner
from mpic.sim.scenario import list_scenarios, load_scenario

LAWS = ("mpic", "impedance", "clamped_impedance")
CAMPAIGNS = ("safety", "push_sweep", "moving_wall")


def digest(tau: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(tau, dtype=np.float64).tobytes()).hexdigest()


def runs(quick: bool, episodes: int):
    """(name, a function giving that run's torques (cycles, joints))."""
    names = list(list_scenarios())
    for name in names:
        for law in LAWS:
            yield f"{name} {law}", lambda name=name, law=law: runner.run(load_scenario(name, quick=quick), law)
    for v in variants(names, quick):
        yield f"{v.name} mpic", lambda v=v: runner.run(v, "mpic")
    for arm in EXAMPLE_ROBOTS:
        if arm == "ur5":
            continue
        for name in ARM_SCENARIOS:
            scenario = load_scenario(name, quick=quick, overrides=[f"robot.urdf={arm}"])
            yield f"{name} ({arm}) mpic", lambda s=scenario: runner.run(s, "mpic")
    for campaign in CAMPAIGNS:
        spec = load_spec(campaign)
        for i in range(episodes):
            yield f"campaign {campaign} #{i}", lambda spec=spec, i=i: simulate_episode(spec, i)[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path)
    group.add_argument("--check", type=Path)
    ap.add_argument("--quick", action="store_true", help="the runs of `mpic reproduce --quick`")
    ap.add_argument("--episodes", type=int, default=20, help="episodes of each built-in campaign")
    args = ap.parse_args()
    expected = json.loads(args.check.read_text()) if args.check else None
    quick = expected["quick"] if expected else args.quick
    episodes = expected["episodes"] if expected else args.episodes
    found, differ = {}, []
    for name, simulate in runs(quick, episodes):
        found[name] = digest(simulate().log["tau"])
        same = expected is None or expected["runs"].get(name) == found[name]
        if not same:
            differ.append(name)
        print(f"{name}: {found[name][:16]}{'' if same else '  DIFFERS'}", flush=True)
    if args.write:
        args.write.write_text(json.dumps({"quick": quick, "episodes": episodes, "runs": found}, indent=1))
        print(f"{len(found)} runs written to {args.write}")
        return 0
    missing = sorted(set(expected["runs"]) - set(found))
    print(f"{len(found)} runs: {len(found) - len(differ)} bit-identical, {len(differ)} differ, {len(missing)} missing")
    return 1 if differ or missing else 0


if __name__ == "__main__":
    sys.exit(main())
