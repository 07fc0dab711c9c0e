"""The report's "The bound on the arm" section: the paper's constrained runs on every built-in arm with the tracking
margin (the default) and without it (controller.margin.enabled=false): how far the TCP goes past the bound, how far
inside it the arm stays while the command holds the bound (the price in workspace), and the free runs' tracking."""

from __future__ import annotations

from pathlib import Path

from mpic.report.jobs import pooled
from mpic.robots import EXAMPLE_ROBOTS
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario

POSITION_RUNS = ("rectangle_position", "semicircle_position", "rectangle_hri")
VELOCITY_RUNS = ("rectangle_velocity", "semicircle_velocity")
FREE_RUNS = ("rectangle_free", "semicircle_free")
RUNS = POSITION_RUNS + VELOCITY_RUNS + FREE_RUNS
# The targets (issue "The bound on the arm"): TCP excess, TCP speed over the cap, the gap left while pushed into the
# bound, the free runs' tracking error against the run without the margin.
TARGET_EXCESS_M, TARGET_SPEED_MPS, TARGET_GAP_M, TARGET_FREE_RATIO = 1e-4, 5e-4, 5e-4, 1.1


def _one(job: tuple[str, str, bool, bool, str]) -> tuple[str, str, bool, dict]:
    arm, name, margin, quick, out = job
    scenario = load_scenario(name, quick=quick, overrides=[f"robot.urdf={arm}",
                                                           f"controller.margin.enabled={str(margin).lower()}"])
    result = run(scenario, "mpic")
    result.save(Path(out) / "margin" / arm / name / ("on" if margin else "off"))
    return arm, name, margin, result.summary


def run_margin(out: Path, quick: bool, arms: list[str] | None = None, workers: int | None = None,
               progress=None) -> dict:
    """Every run of RUNS on every arm with and without the margin (logs under out/margin/ARM/RUN/{on,off});
    {arm: {run: {"on": summary, "off": summary}}}. The runs go to `workers` processes (default: every core)."""
    jobs = [(arm, name, margin, quick, str(out)) for arm in arms or list(EXAMPLE_ROBOTS) for name in RUNS
            for margin in (True, False)]
    results: dict = {}
    for arm, name, margin, summary in pooled(_one, jobs, "bound on the arm", lambda r: f"{r[0]} {r[1]}", workers,
                                             progress):
        results.setdefault(arm, {}).setdefault(name, {})["on" if margin else "off"] = summary
    return results


def _mm(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x * 1e3:.{digits}f}"


def margin_section(results: dict) -> list[str]:
    """The section's lines, with how many runs meet each target."""
    lines = ["", "## The bound on the arm", "",
             "The command keeps its bounds exactly; the arm follows it with a tracking error. The tracking margin "
             "(`controller.margin`, on by default; docs/tracking-margin.md) tightens each bound by gain × the "
             "envelope of the arm's measured deviation from the command along that bound's normal, so that the arm, "
             "not only the command, stays inside. Each constrained run of the paper on every built-in arm, with the "
             "margin and without it (`--set controller.margin.enabled=false`). *TCP excess*: the TCP's largest "
             "excess over the bound. *Gap held / pushed*: the median distance of the TCP inside the bound while "
             "the command holds it (its tightened level), over the whole run and while a person pushes into it "
             "(>= 5 N): the price in workspace. Velocity runs: the TCP's speed over the cap.", "",
             f"Targets: TCP excess <= {TARGET_EXCESS_M * 1e3:g} mm, TCP speed over the cap <= "
             f"{TARGET_SPEED_MPS * 1e3:g} mm/s, gap pushed into the bound <= {TARGET_GAP_M * 1e3:g} mm, free runs' "
             f"tracking error within {100 * (TARGET_FREE_RATIO - 1):.0f} % of the run without the margin.", "",
             "| arm | run | TCP excess, without / with [mm] | gap held / pushed, with [mm] | largest margin [mm] | "
             "error x, without / with [mm] |", "|---|---|---|---|---|---|"]
    met = {"excess": [0, 0], "speed": [0, 0], "gap": [0, 0], "free": [0, 0]}
    for arm, runs in results.items():
        for name in POSITION_RUNS:
            on, off = runs[name]["on"], runs[name]["off"]
            m = on["margin"]
            gap, pushed = m["tcp_gap_at_bound"]["median_m"], m["tcp_gap_pushed_into_bound"]["median_m"]
            met["excess"][0] += on["max_tcp_bound_excess_m"] <= TARGET_EXCESS_M
            met["excess"][1] += 1
            if pushed is not None:
                met["gap"][0] += pushed <= TARGET_GAP_M
                met["gap"][1] += 1
            lines.append(f"| {arm} | {name} | {_mm(off['max_tcp_bound_excess_m'])} / "
                         f"{_mm(on['max_tcp_bound_excess_m'])} | {_mm(gap)} / {_mm(pushed)} | "
                         f"{_mm(m['max_position_m'])} | {off['mean_abs_tracking_error_mm']['x']:.2f} / "
                         f"{on['mean_abs_tracking_error_mm']['x']:.2f} |")
    lines += ["", "| arm | run | TCP speed over the cap, without / with [mm/s] | largest margin [mm/s] | "
              "error x, without / with [mm] |", "|---|---|---|---|---|"]
    for arm, runs in results.items():
        for name in VELOCITY_RUNS:
            on, off = runs[name]["on"], runs[name]["off"]
            met["speed"][0] += on["max_tcp_speed_excess_mps"] <= TARGET_SPEED_MPS
            met["speed"][1] += 1
            err_off, err_on = off["mean_abs_tracking_error_mm"]["x"], on["mean_abs_tracking_error_mm"]["x"]
            lines.append(f"| {arm} | {name} | {_mm(off['max_tcp_speed_excess_mps'], 2)} / "
                         f"{_mm(on['max_tcp_speed_excess_mps'], 2)} | {_mm(on['margin']['max_velocity_mps'], 2)} | "
                         f"{err_off:.2f} / {err_on:.2f} |")
    worst_free = 0.0
    for runs in results.values():
        for name in FREE_RUNS:
            on, off = runs[name]["on"], runs[name]["off"]
            for axis in "xy":
                ratio = on["mean_abs_tracking_error_mm"][axis] / max(off["mean_abs_tracking_error_mm"][axis], 1e-12)
                worst_free = max(worst_free, ratio)
                met["free"][0] += ratio <= TARGET_FREE_RATIO
                met["free"][1] += 1
    lines += ["", f"Met: TCP excess in {met['excess'][0]} of {met['excess'][1]} position runs, TCP speed in "
              f"{met['speed'][0]} of {met['speed'][1]} velocity runs, the gap pushed into the bound in "
              f"{met['gap'][0]} of {met['gap'][1]} runs with such a push; the free runs' tracking error (x and y, "
              f"{', '.join(FREE_RUNS)}) within the target in {met['free'][0]} of {met['free'][1]} (largest ratio "
              f"with / without {worst_free:.3f})."]
    return lines
