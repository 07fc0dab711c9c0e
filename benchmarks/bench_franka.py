"""Whether mpic keeps a Franka's 1 kHz loop: the client's own work per cycle (from readOnce's return to writeOnce's
call) and the ticks the server ran without a fresh command (late), for the mpic client on an FR3 scenario and, as
the baseline in the same run against the same kind of server, a trivial client that sends zero torques (its work is
the bindings' and the array copies'). Both against the project's franky-sim server, each in its own process,
client and server on the same cores.

    python benchmarks/bench_franka.py [--scenario fr3_push] [--set key=value ...]
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TRIVIAL = """
import sys, time, numpy as np, pylibfranka as franka
robot = franka.Robot(sys.argv[1], franka.RealtimeConfig.kIgnore)
control = robot.start_torque_control()
torques, work = franka.Torques([0.0] * 7), []
n = int(sys.argv[2])
for k in range(n):
    state, _ = control.readOnce()
    start = time.perf_counter()
    q, dq, tau = np.asarray(state.q), np.asarray(state.dq), np.asarray(state.tau_J)
    torques.tau_J = [0.0] * 7
    torques.motion_finished = k == n - 1
    work.append((time.perf_counter() - start) * 1e6)
    control.writeOnce(torques)
np.save(sys.argv[3], np.array(work))
"""


def trivial_run(setup, folder: Path) -> dict:
    from mpic.franka.client import SimServer

    with SimServer(setup, folder / "trivial") as server:
        work_path = folder / "trivial_work.npy"
        subprocess.run([sys.executable, "-c", TRIVIAL, server.hostname, str(len(setup.ref.t)), str(work_path)],
                       check=True, timeout=300)
        time.sleep(0.1)
        server.stop()
        truth = server.truth()
    work = np.load(work_path)
    fresh = truth["fresh"]
    wall = truth["wall"]
    return {"work_p50_us": float(np.median(work)), "work_p99_us": float(np.percentile(work, 99)),
            "late_fraction": float((~fresh).mean()),
            "server_realtime_factor": float((len(fresh) - 1) * 1e-3 / (wall[-1] - wall[0]))}


def mpic_run(setup, folder: Path) -> dict:
    from mpic.franka.client import SimServer, run_franka

    with SimServer(setup, folder / "mpic") as server:
        result = run_franka(setup, server.hostname, server=server)
    f = result.summary["franka"]
    return {"work_p50_us": f["client_work_us"]["median"], "work_p99_us": f["client_work_us"]["p99"],
            "late_fraction": f["late_fraction"], "server_realtime_factor": f["server_realtime_factor"],
            "controller_update_p99_us": result.summary["controller_update_time_us"]["p99"],
            "error": f["error"]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="fr3_push")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    from mpic.franka.client import Setup, load_franka_scenario

    setup = Setup.of(load_franka_scenario(args.scenario, args.overrides))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        base = trivial_run(setup, folder)
        ours = mpic_run(setup, folder)
    print(f"{args.scenario}: {len(setup.ref.t)} cycles at 1 kHz, client and franky-sim server on the same cores")
    print(f"{'client':<10} {'work p50 [µs]':>14} {'work p99 [µs]':>14} {'late ticks':>11} {'server RTF':>11}")
    for name, r in (("trivial", base), ("mpic", ours)):
        print(f"{name:<10} {r['work_p50_us']:>14.1f} {r['work_p99_us']:>14.1f} {100 * r['late_fraction']:>10.2f}% "
              f"{r['server_realtime_factor']:>11.3f}")
    print(f"mpic / trivial: work p50 {ours['work_p50_us'] / base['work_p50_us']:.1f}×, "
          f"p99 {ours['work_p99_us'] / base['work_p99_us']:.1f}×; of it Controller.update p99 "
          f"{ours['controller_update_p99_us']:.1f} µs")
    print(json.dumps({"trivial": base, "mpic": ours}))


if __name__ == "__main__":
    main()
