"""Whether `mpic play` holds real time: a session of --seconds simulated seconds (start pose held, a scripted
30 N push into the bound at 2 s) under Xvfb, its achieved real-time factor (1.0: the wall clock, the baseline
the loop is paced to; below 1: slower than real time). Software GL (Mesa llvmpipe) renders on the same CPUs.

    python benchmarks/bench_play.py [--seconds 20] [--scenario rectangle_hri] [--law mpic]
"""

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--scenario", default="rectangle_hri")
    ap.add_argument("--law", default="mpic")
    args = ap.parse_args()
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        sys.exit("xvfb-run is not installed (make sysdeps)")
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [xvfb, "-a", "-s", "-screen 0 1280x800x24", sys.executable, "-m", "mpic", "play", args.scenario,
               "--law", args.law, "--hold", "--duration", str(args.seconds), "--push", "2.0,3.0,30,0,0",
               "--out", tmp]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        summary = json.loads((Path(tmp) / "summary.json").read_text())
    rtf = summary["played"]["real_time_factor"]
    print(f"mpic play {args.scenario} --law {args.law}, {args.seconds:g} s under Xvfb (this machine)")
    print(f"  real-time factor {rtf:.3f} (1.0 = the wall clock it is paced to, never run ahead of); the loop fell "
          f"behind the clock by {1e3 * summary['played']['max_lag_s']:.1f} ms at most")
    print(f"  TCP bound excess {1e3 * summary['max_tcp_position_excess_m']:.3f} mm, commanded "
          f"{summary['max_commanded_bound_excess_m']:.2e} m")


if __name__ == "__main__":
    main()
