"""The command line: `mpic list`, `mpic run`, `mpic reproduce`, `mpic campaign`, `mpic play`, `mpic franka`."""

from __future__ import annotations

import os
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
    out: Path = typer.Option(Path("runs"), "--out", help="folder for logs, summaries and figures"),
    config: Path | None = typer.Option(None, "--config", help="YAML merged over the scenario"),  # noqa: UP007
    set_: list[str] = typer.Option([], "--set", help="dotted.key=value override, repeatable"),  # noqa: B008
    law: list[str] = typer.Option([], "--law", help="run only these laws (mpic, impedance, clamped_impedance)"),  # noqa: B008
    quick: bool = typer.Option(False, "--quick", help="the scenario's short version"),
    mcap: bool = typer.Option(False, "--mcap", help="also write log.mcap (ROS 2 messages: Foxglove, PlotJuggler)"),
) -> None:
    """Run one scenario with its laws; writes OUT/<scenario>/<law>/{log.npz,summary.json} (and log.mcap) and
    figures."""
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
            results = run_scenario(s, out, law or None, progress=tick, mcap=mcap)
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
    robot: str = typer.Option(None, "--robot", help="the arm of every run, a built-in one (ur3, ur5, ur10, panda, "
                              "xarm7, kinova, z1; a URDF of your own: mpic run --set robot.urdf=...); default: the "
                              "UR5, with a section on the other arms"),
) -> None:
    """Every scenario with MPIC, IC and clamped IC; one figure per paper figure; REPORT.md."""
    from mpic.report.reproduce import reproduce as go
    from mpic.robots import EXAMPLE_ROBOTS

    if robot is not None and robot not in EXAMPLE_ROBOTS:
        raise _fail(MpicError(f"--robot = {robot!r}: must be a built-in arm ({', '.join(EXAMPLE_ROBOTS)})"))

    with _progress() as bar:
        tasks = {}

        def tick(name, lw, k, n):
            key = (name, lw)
            if key not in tasks:
                tasks[key] = bar.add_task(f"{name} / {lw}", total=n)
            bar.update(tasks[key], completed=min(n, k + 500))

        report = go(out, quick, progress=tick, robot=robot)
    console.print(f"report: {report}")


@app.command()
def campaign(
    spec: str = typer.Argument("safety", help="a built-in spec (safety, push_sweep, stiffness_sweep, moving_wall, "
                               "passivity, pumping), a YAML file, or a scenario name (the safety spec on it); or "
                               "`replay` DIR"),
    folder: Path = typer.Argument(None, help="replay only: the campaign folder"),
    out: Path = typer.Option(None, "--out", help="folder for the table, summary.json and REPORT.md (rerun into it "
                             "to resume); replay: where the episode goes (default DIR/replay/episode_i)"),
    episodes: int = typer.Option(0, "--episodes", help="how many episodes (0: the spec's)"),
    episode: int = typer.Option(None, "--episode", help="replay only: which episode"),
    seed: int = typer.Option(None, "--seed", help="campaign seed (default: the spec's); episode i draws from it"),
    workers: int = typer.Option(0, "--workers", help="Ray workers; 0 = all cores, 1 = in this process without Ray"),
    address: str = typer.Option(None, "--address", help="join the Ray cluster at ADDR instead of a local one"),
    duration: float = typer.Option(None, "--duration", help="simulated seconds per episode (default: the spec's)"),
    worst: int = typer.Option(3, "--worst", help="how many of the worst episodes the report replays"),
    gif: bool = typer.Option(True, "--gif/--no-gif", help="animate the replayed episodes (MuJoCo, offscreen)"),
    set_: list[str] = typer.Option([], "--set", help="dotted.key=value for every episode, repeatable"),  # noqa: B008
) -> None:
    """Randomized episodes of a scenario as a campaign spec draws them (pushes, bounds, tool-mass error, sensor
    faults, any field); one row per episode, the safety invariants measured on the arm, REPORT.md."""
    from mpic.campaign import INVARIANTS, load_folder_spec, load_spec, replay, run_campaign
    from mpic.campaign.spec import parse_spec

    if spec == "replay":
        try:
            if folder is None:
                raise MpicError("replay: name the campaign folder: mpic campaign replay DIR --episode i")
            if episode is None or episode < 0:
                raise MpicError(f"--episode {episode}: replay needs an episode >= 0")
            s = load_folder_spec(folder)
        except MpicError as e:
            raise _fail(e) from None
        dest = out or folder / "replay" / f"episode_{episode}"
        done = replay(s, episode, dest, gif=gif)
        summary = done["summary"]
        console.print(f"episode {episode}: max TCP speed {summary['max_tcp_speed_mps']:.4f} m/s, TCP excess "
                      f"{summary['max_tcp_position_excess_m']:.3g} m, faults {summary['fault_cycles']} cycles; "
                      f"written to {dest}" + (f" (no GIF: {done['gif_note']})" if done["gif_note"] else ""))
        return
    try:
        if folder is not None:
            raise MpicError(f"{folder}: unexpected argument (only `mpic campaign replay DIR` takes a folder)")
        if out is None:
            raise MpicError("--out: required (the campaign folder)")
        if episodes < 0:
            raise MpicError(f"--episodes {episodes}: must be >= 1 (0: the spec's)")
        if workers < 0:
            raise MpicError(f"--workers {workers}: must be >= 0 (0 = all cores)")
        if duration is not None and not (duration > 1.0):
            raise MpicError(f"--duration {duration}: must be > 1 [s]")
        if worst < 0:
            raise MpicError(f"--worst {worst}: must be >= 0")
        s = load_spec(spec)
        if seed is not None or duration is not None or set_:
            data = dict(s.source, scenario=s.scenario)
            if seed is not None:
                data["seed"] = seed
            if duration is not None:
                data["duration"] = duration
            data["set"] = dict(data.get("set") or {})
            from mpic.sim.scenario import parse_override

            for text in set_:
                key, value = parse_override(text)
                data["set"][key] = value
            s = parse_spec(data)
    except MpicError as e:
        raise _fail(e) from None
    n = episodes or s.episodes
    with _progress() as bar:
        task = bar.add_task(f"campaign {s.name or s.scenario}", total=n)

        def tick(k, total, counts):
            failed = ", ".join(f"{name} {c}" for name, c in counts.items() if c)
            bar.update(task, completed=k, description=f"campaign {s.name or s.scenario}"
                       + (f" (failed: {failed})" if failed else ""))

        try:
            summary = run_campaign(s, out, n, workers, address, progress=tick, worst=worst, gifs=gif)
        except MpicError as e:
            raise _fail(e) from None
    table = Table("invariant", "passed", "failed")
    for name in INVARIANTS:
        table.add_row(name, str(summary[name]["passed"]), str(summary[name]["failed"]))
    console.print(table)
    console.print(f"errors: {summary['errors']}; TCP excess <= 1 mm (pushes <= 80 N): "
                  f"{100 * summary['tcp_excess_within_1mm_share_pushes_le_80N']:.1f} %; "
                  f"{summary['wall_time_s']:.0f} s; written to {out} (REPORT.md)")
    if not summary["all_invariants_hold"]:
        raise typer.Exit(1)


@app.command()
def play(
    scenario: str = typer.Argument("rectangle_hri", help="a built-in scenario (mpic list) or a YAML file"),
    law: str = typer.Option("mpic", "--law", help="mpic | impedance | clamped_impedance (Insert switches it)"),
    out: Path = typer.Option(Path("play"), "--out", help="where the session's log.npz + summary.json go"),
    hold: bool = typer.Option(False, "--hold", help="hold the start pose instead of running the reference"),
    duration: float = typer.Option(None, "--duration", help="stop after this many simulated seconds"),
    push: list[str] = typer.Option([], "--push", help="START,DURATION,FX,FY,FZ: a scripted force on the tool "  # noqa: B008
                                   "body, as the viewer's perturbation applies it (repeatable)"),
    set_: list[str] = typer.Option([], "--set", help="dotted.key=value override, repeatable"),  # noqa: B008
    mcap: bool = typer.Option(False, "--mcap", help="also write log.mcap (ROS 2 messages: Foxglove, PlotJuggler)"),
) -> None:
    """The scenario's arm in MuJoCo's viewer, the controller in closed loop at the wall clock; push the tool with
    the mouse (Ctrl + right-drag) and feel it yield and stop at the bound."""
    from mpic.play import ScriptedPush, check_display
    from mpic.play import play as go
    from mpic.sim.scenario import LAWS, load_scenario

    try:
        if law not in LAWS:
            raise MpicError(f"--law {law!r}: must be one of {', '.join(LAWS)}")
        if duration is not None and not (duration > 0 and duration < float("inf")):
            raise MpicError(f"--duration {duration}: must be > 0 [s]")
        pushes = [ScriptedPush.parse(p) for p in push]
        s = load_scenario(scenario, overrides=list(set_) + ["human=[]"])
        check_display()
    except MpicError as e:
        raise _fail(e) from None
    go(s, law, out, hold, duration, pushes, mcap=mcap)
    sys.stdout.flush()
    os._exit(0)  # the viewer's GL teardown at interpreter exit can crash; everything is written


FRANKA_PROMISE = ("mpic will take torque control of the FR3 at {ip} for {duration:.1f} s: first a joint motion to the "
                  "start pose {q} (at most {speed} rad/s), then the scenario {name} at 1 kHz, torques within the FR3's "
                  "limits and 1 N m per ms. The robot's own safety stays on (its reflexes, joint and Cartesian "
                  "limits, collision thresholds, the user stop): keep the user stop in your hand.")


@app.command()
def franka(
    scenario: str = typer.Argument(None, help="a built-in FR3 scenario (mpic franka --list) or a YAML file"),
    ip: str = typer.Option(None, "--ip", help="the address of a real FR3 (FCI on, the user stop released)"),
    sim: bool = typer.Option(False, "--sim", help="start the project's franky-sim server and drive that instead"),
    yes: bool = typer.Option(False, "--yes", help="with --ip: start without asking"),
    out: Path = typer.Option(Path("runs"), "--out", help="folder for OUT/<scenario>/franka/{log.npz,summary.json}"),
    set_: list[str] = typer.Option([], "--set", help="dotted.key=value override, repeatable"),  # noqa: B008
    quick: bool = typer.Option(False, "--quick", help="the scenario's short version"),
    mcap: bool = typer.Option(False, "--mcap", help="also write log.mcap (ROS 2 messages: Foxglove, PlotJuggler)"),
    move: bool = typer.Option(True, "--move/--no-move", help="bring the arm to the start pose first (else it must "
                              "be there within 0.02 rad)"),
    list_only: bool = typer.Option(False, "--list", help="list the built-in FR3 scenarios and stop"),
) -> None:
    """Drive a Franka FR3 through libfranka at 1 kHz (the force from the joints: no wrist sensor), a real one
    (--ip) or franky-sim's (--sim: a table, the scenario's person pushing from the server, the ground truth logged
    there); writes the same log and summary as mpic run, and a report: bounds, torques, force, loop timing."""
    from mpic.franka.client import MOVE_SPEED, Setup, SimServer, franka_scenarios, load_franka_scenario, run_franka

    if list_only:
        for name, path in franka_scenarios().items():
            console.print(f"{name}: {' '.join(load_franka_scenario(str(path)).description.split())}")
        return
    try:
        if scenario is None:
            raise MpicError("mpic franka: which scenario? (mpic franka --list)")
        if (ip is None) == (not sim):
            raise MpicError("mpic franka: give exactly one of --ip ADDRESS (a real FR3) and --sim (franky-sim)")
        s = load_franka_scenario(scenario, set_, quick)
        setup = Setup.of(s)
        if ip is not None and not yes:
            promise = FRANKA_PROMISE.format(ip=ip, duration=setup.ref.t[-1], q=setup.q_start.round(3).tolist(),
                                            speed=MOVE_SPEED, name=s.name)
            if not sys.stdin.isatty():
                raise MpicError(f"--ip {ip}: not confirmed; {promise} Run it again with --yes to go on")
            console.print(promise)
            if not typer.confirm("Go on?", default=False):
                raise MpicError("--ip: not confirmed; nothing was sent to the robot")
    except MpicError as e:
        raise _fail(e) from None
    folder = out / s.name / "franka"
    folder.mkdir(parents=True, exist_ok=True)
    try:
        if sim:
            with SimServer(setup, folder) as server:
                result = run_franka(setup, server.hostname, server=server, move=move)
        else:
            result = run_franka(setup, ip, move=move)
    except MpicError as e:
        raise _fail(e) from None
    result.save(folder)
    if mcap:
        from mpic.report.mcap_log import write_mcap
        from mpic.robots import load_robot

        write_mcap(result.log, folder / "log.mcap", list(load_robot("fr3").joint_names))
    _franka_table(result.summary)
    console.print(f"written to {folder}")
    if result.error:
        print(f"error: {result.error}; the log up to then is in {folder}", file=sys.stderr)
        raise typer.Exit(1)


def _franka_table(summary: dict) -> None:
    from rich.markup import escape

    f = summary.get("franka", {})
    table = Table("figure", "value")

    def row(label: str, value: str) -> None:
        table.add_row(escape(label), value)  # units in [brackets], not markup

    if "max_commanded_bound_excess_m" in summary:
        row("commanded bound excess [m]", f"{summary['max_commanded_bound_excess_m']:.2e}")
        row("TCP bound excess [m]" + (" (server)" if "late_ticks" in f else " (model FK)"),
            f"{summary['max_tcp_bound_excess_m']:.2e}")
        row("speed excess, command / TCP [m/s]",
            f"{summary['max_speed_excess_mps']:.2e} / {summary['max_tcp_speed_excess_mps']:.2e}")
    row("max |Δτ| sent per cycle [N m]", f"{f.get('max_torque_step_Nm', 0.0):.3f} "
        f"(limit {f.get('torque_rate_limit_Nm_per_cycle', 0.0):.3f})")
    row("max |τ| sent over the limits [N m]", f"{f.get('max_sent_torque_over_limit_Nm', 0.0):.3f}")
    if "max_joint_torque_over_limit_Nm" in f:
        row("max |τ| applied over the limits [N m]", f"{f['max_joint_torque_over_limit_Nm']:.3f}")
    force = f.get("force_estimate", {})
    if "static_max_error_N" in force:
        row("force error, static [N]", f"{force['static_max_error_N']:.2f} max, "
            f"{force['static_max_error_over_allowed']:.2f} of max(2 N, 10 %)")
    if "all_p95_error_N" in force:
        row("force error, all cycles [N]", f"{force['all_p95_error_N']:.2f} p95, "
            f"{force['all_max_error_N']:.2f} max")
    work = f.get("client_work_us", {})
    row("client work per cycle [µs]", f"{work.get('median', 0.0):.0f} median, {work.get('p99', 0.0):.0f} "
        f"p99, {work.get('max', 0.0):.0f} max")
    if "late_fraction" in f:
        row("late cycles (server)", f"{f['late_ticks']} ({100 * f['late_fraction']:.2f} %)")
        row("server real-time factor", f"{f['server_realtime_factor']:.3f}")
    row("states missed / stale", f"{f.get('states_missed', 0)} / {f.get('stale_states', 0)}")
    console.print(table)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
