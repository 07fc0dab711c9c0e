"""The command line: `mpic list`, `mpic run`, `mpic reproduce`."""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from mpic._core import MpicError

app = typer.Typer(add_completion=False, help="MPIC + ADRC interaction control: scenarios on a simulated arm.")
console = Console(width=None if sys.stdout.isatty() else 160)


def _fail(e: Exception) -> typer.Exit:
    """A configuration error: one line naming the field, exit code 2, no traceback."""
    print(f"error: {e}", file=sys.stderr)
    return typer.Exit(2)


def _progress():
    return Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                    TimeElapsedColumn(), console=console)


@app.command("list")
def list_() -> None:
    """The built-in scenarios."""
    from mpic.sim.scenario import list_scenarios, load_scenario

    table = Table("scenario", "laws", "paper figures", "description")
    for name in list_scenarios():
        s = load_scenario(name)
        table.add_row(name, ", ".join(s.laws), ", ".join(s.figures), s.description)
    console.print(table)


@app.command()
def run(
    scenario: str = typer.Argument(..., help="a built-in scenario (mpic list) or a YAML file"),
    out: Path = typer.Option(..., "--out", help="folder for logs, summaries and figures"),
    config: Path | None = typer.Option(None, "--config", help="YAML merged over the scenario"),  # noqa: UP007
    set_: list[str] = typer.Option([], "--set", help="dotted.key=value override, repeatable"),  # noqa: B008
    law: list[str] = typer.Option([], "--law", help="run only these laws (mpic, impedance, clamped_impedance)"),  # noqa: B008
    quick: bool = typer.Option(False, "--quick", help="the scenario's short version"),
) -> None:
    """Run one scenario with its laws; writes OUT/<scenario>/<law>/{log.npz,summary.json} and figures."""
    from mpic.report.reproduce import run_scenario
    from mpic.sim.scenario import LAWS, load_scenario

    try:
        s = load_scenario(scenario, str(config) if config else None, set_, quick)
        for lw in law:
            if lw not in LAWS:
                raise MpicError(f"--law {lw!r}: must be one of {', '.join(LAWS)}")
    except MpicError as e:
        raise _fail(e) from None
    with _progress() as bar:
        tasks = {}

        def tick(name, lw, k, n):
            if lw not in tasks:
                tasks[lw] = bar.add_task(f"{name} / {lw}", total=n)
            bar.update(tasks[lw], completed=k + 500)

        try:
            results = run_scenario(s, out, law or None, progress=tick)
        except MpicError as e:  # found only once the arm is built (a start pose out of reach)
            raise _fail(e) from None
    table = Table("law", "track err x/y [mm]", "cmd excess [m]", "TCP excess [m]", "speed excess [m/s]",
                  "QP p99 [µs]", "not solved", "RT factor")
    for lw, r in results.items():
        m = r.summary
        e = m["mean_abs_tracking_error_mm"]
        table.add_row(lw, f"{e['x']:.3f} / {e['y']:.3f}", f"{m['max_commanded_bound_excess_m']:.2e}",
                      f"{m['max_tcp_bound_excess_m']:.2e}", f"{m['max_speed_excess_mps']:.2e}",
                      f"{m['solve_time_us']['p99']:.1f}", str(m["qp_not_solved"]), f"{m['realtime_factor']:.1f}")
    console.print(table)
    console.print(f"written to {out / s.name}")


@app.command()
def reproduce(
    out: Path = typer.Option(..., "--out", help="folder for REPORT.md, figures and logs"),
    quick: bool = typer.Option(False, "--quick", help="short versions of every scenario (minutes → seconds)"),
) -> None:
    """Every scenario with MPIC, IC and clamped IC; one figure per paper figure; REPORT.md."""
    from mpic.report.reproduce import reproduce as go

    with _progress() as bar:
        tasks = {}

        def tick(name, lw, k, n):
            key = (name, lw)
            if key not in tasks:
                tasks[key] = bar.add_task(f"{name} / {lw}", total=n)
            bar.update(tasks[key], completed=min(n, k + 500))

        report = go(out, quick, progress=tick)
    console.print(f"report: {report}")


@app.command()
def campaign(
    scenario: str = typer.Argument("rectangle_hri", help="the base scenario (mpic list) or a YAML file"),
    out: Path = typer.Option(..., "--out", help="folder for episodes.csv and summary.json"),
    episodes: int = typer.Option(100, "--episodes", help="how many randomized episodes"),
    seed: int = typer.Option(0, "--seed", help="campaign seed: episode i is drawn from (seed, i)"),
    workers: int = typer.Option(0, "--workers", help="processes; 0 = all cores, 1 = in this process"),
    duration: float = typer.Option(4.0, "--duration", help="simulated seconds per episode"),
    set_: list[str] = typer.Option([], "--set", help="dotted.key=value for every episode, repeatable"),  # noqa: B008
) -> None:
    """Randomized episodes (pushes 0-150 N, bounds anywhere incl. the start outside, tool-mass error, sensor
    faults); one row per episode and the safety invariants, measured on the arm."""
    from mpic.campaign import INVARIANTS
    from mpic.campaign import campaign as go
    from mpic.sim.scenario import load_scenario

    try:
        if episodes < 1:
            raise MpicError(f"--episodes {episodes}: must be >= 1")
        if workers < 0:
            raise MpicError(f"--workers {workers}: must be >= 0 (0 = all cores)")
        if not (duration > 1.0):
            raise MpicError(f"--duration {duration}: must be > 1 [s]")
        load_scenario(scenario, overrides=set_)
    except MpicError as e:
        raise _fail(e) from None
    with _progress() as bar:
        task = bar.add_task(f"campaign {scenario}", total=episodes)
        summary = go(scenario, episodes, out, seed, workers or None, duration,
                     progress=lambda k, n: bar.update(task, completed=k), overrides=tuple(set_))
    table = Table("invariant", "passed", "failed")
    for name in INVARIANTS:
        table.add_row(name, str(summary[name]["passed"]), str(summary[name]["failed"]))
    console.print(table)
    console.print(f"errors: {summary['errors']}; TCP excess <= 1 mm (pushes <= 80 N): "
                  f"{100 * summary['tcp_excess_within_1mm_share_pushes_le_80N']:.1f} %; written to {out}")
    if not summary["all_invariants_hold"]:
        raise typer.Exit(1)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
