"""Campaigns: the spec (distributions, per-field seeds, one-line errors), the engines (in-process and Ray give
the identical table), resuming a killed run, error rows, a worker that dies, replay and the report."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from mpic._core import MpicError
from mpic.campaign import (
    draw_episode,
    identical_tables,
    load_spec,
    parse_spec,
    read_rows,
    replay,
    run_campaign,
)


def _short(**extra) -> dict:
    data = {"scenario": "rectangle_hri", "seed": 3, "duration": 2.0,
            "fields": {"plant.tool.mass": {"uniform": [0.6, 1.4], "scale": True}},
            "pushes": {"count": {"integer": [1, 2]}, "force": {"uniform": [0, 150]}},
            "bound": {}, "faults": {"probability": 0.7}}
    data.update(extra)
    return data


def test_builtin_specs_load_and_draw():
    for name in ("safety", "push_sweep", "stiffness_sweep", "moving_wall"):
        spec = load_spec(name)
        draw = draw_episode(spec, 5)
        assert draw["laws"] == [spec.law] and draw["task.duration"] == spec.duration
    sweep = draw_episode(load_spec("stiffness_sweep"), 1)
    k = sweep["controller.mpic.impedance.K"]
    assert 100 <= k[0] <= 2000 and 100 <= k[1] <= 2000 and k[2] == 50  # one element drawn, the rest as written
    # A scenario name is the safety spec on it.
    assert load_spec("rectangle_free").scenario == "rectangle_free"


def test_a_drawn_wall_closes_in_within_its_speed_and_acceleration_and_opens_again():
    spec = parse_spec(_short(bound={"axes": [0, 1], "offset": {"uniform": [0.0, 0.05]}},
                             wall={"travel": {"uniform": [0.01, 0.04]}, "speed": {"uniform": [0.05, 0.15]},
                                   "accel": {"uniform": [1.0, 5.0]}}))
    walls = 0
    for i in range(20):
        draw = draw_episode(spec, i)
        assert draw == draw_episode(spec, i)  # reproducible
        for w in draw["walls"]:
            walls += 1
            pts = np.asarray(w["points"])
            t, level = pts[:, 0], pts[:, 1]
            assert np.all(np.diff(t) >= 0) and w["axis"] in (0, 1) and w["preview"]
            start = draw[f"bounds.{w['bound']}"][w["axis"]]
            inward = -1 if w["bound"] == "position_upper" else 1
            closed = inward * (level - start)
            assert closed.min() >= -1e-12 and 0.01 - 1e-9 <= closed.max() <= 0.04 + 1e-9
            assert abs(closed[-1]) < 1e-9, "it opens again"
            dt = np.diff(t)
            v = np.diff(level)[dt > 0] / dt[dt > 0]
            assert np.abs(v).max() <= 0.15 + 1e-9
            dv = np.diff(v)
            assert np.abs(dv).max() <= 5.0 * 0.01 * 2 + 1e-9  # a 10 ms sampling of a trapezoid of speed
    assert walls >= 15


def test_each_field_draws_from_its_own_seed():
    spec = parse_spec(_short())
    more = parse_spec(_short(fields={"plant.tool.mass": {"uniform": [0.6, 1.4], "scale": True},
                                     "controller.adrc.omega0": {"uniform": [40, 150]}}))
    for i in (0, 7):
        a, b = draw_episode(spec, i), draw_episode(more, i)
        assert a == {k: v for k, v in b.items() if k != "controller.adrc.omega0"}  # adding a field changes no other
        assert 40 <= b["controller.adrc.omega0"] <= 150
    assert draw_episode(spec, 1) != draw_episode(spec, 2)
    assert draw_episode(spec, 4) == draw_episode(parse_spec(_short()), 4)  # episode i alone, again
    scaled = draw_episode(spec, 0)["plant.tool.mass"]
    assert 0.6 * 0.6 <= scaled <= 1.4 * 0.6  # times the scenario's 0.6 kg


@pytest.mark.parametrize("data, message", [
    (_short(fields={"plant.tool.mas": {"uniform": [0, 1]}}), "fields.plant.tool.mas: not a field"),
    (_short(fields={"plant.tool.mass": {"uniform": [2, 1]}}), "fields.plant.tool.mass.uniform = [2, 1]"),
    (_short(fields={"plant.tool.mass": {"gauss": [0, 1]}}), "fields.plant.tool.mass.gauss: unknown key"),
    (_short(fields={"plant.tool.mass": {"normal": [1, 0]}}), "standard deviation"),
    (_short(fields={"plant.tool.mass": {"log_uniform": [0, 1]}}), "must be > 0"),
    (_short(fields={"human": {"choice": [[]]}}), "fields.human: drawn by the campaign"),
    (_short(fields={"controller.mpic.impedance.K[3]": {"uniform": [1, 2]}}), "has no element 3"),
    (_short(fields={"controller.adrc.omega0": {"uniform": [-5, -1]}}), "omega0"),
    (_short(pushes={"forse": {"uniform": [0, 1]}}), "pushes.forse: unknown key"),
    (_short(faults={"kinds": ["wrench_nan", "gremlin"]}), "faults.kinds"),
    (_short(episodes=0), "episodes = 0"),
    (_short(laws="mpic"), "spec.laws: unknown key"),
    (_short(set={"human": []}), "set.human: drawn by the campaign"),
    ({**_short(wall={}), "bound": None}, "wall = {}: needs a bound"),
    (_short(wall={"speed": {"uniform": [-1, 0.1]}}), "wall.speed"),
    (_short(wall={"preview_probability": 2}), "wall.preview_probability"),
])
def test_spec_errors_name_the_field(data, message):
    with pytest.raises(MpicError, match=None) as e:
        parse_spec(data)
    assert message in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_cli_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario: rectangle_hri\nfields: {plant.tool.mass: {uniform: [1]}}\n")
    for args in (["--episodes", "-1", "--out", str(tmp_path / "x")], [str(bad), "--out", str(tmp_path / "x")],
                 ["nope", "--out", str(tmp_path / "x")], ["replay", str(tmp_path), "--episode", "0"]):
        p = subprocess.run([sys.executable, "-m", "mpic", "campaign", *args], capture_output=True, text=True)
        assert p.returncode == 2, (args, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stdout + p.stderr, p.stderr


def _failing_spec() -> dict:
    # omega0 = -1 is refused when the scenario builds: the episodes that draw it raise (episode 0 does not).
    return _short(seed=5, fields={"plant.tool.mass": {"uniform": [0.6, 1.4], "scale": True},
                                  "controller.adrc.omega0": {"choice": [90, -1]}})


def test_serial_and_ray_give_the_identical_table(tmp_path, monkeypatch):
    spec = parse_spec(_failing_spec())
    assert draw_episode(spec, 0)["controller.adrc.omega0"] == 90
    serial = run_campaign(spec, tmp_path / "serial", 6, workers=1, worst=1, gifs=False)
    rows = read_rows(tmp_path / "serial")
    errors = [r for r in rows if r["error"]]
    assert serial["errors"] == len(errors) >= 1 and "omega0" in errors[0]["error"]  # a row, with its traceback
    # One Ray worker process dies mid-episode (once): the task is retried, nothing is lost.
    monkeypatch.setenv("MPIC_CAMPAIGN_DIE_ONCE", str(tmp_path / "died"))
    distributed = run_campaign(spec, tmp_path / "ray", 6, workers=2, worst=0)
    assert (tmp_path / "died").exists()
    assert identical_tables(rows, read_rows(tmp_path / "ray"))
    strip = ("wall_time_s", "workers")
    assert {k: v for k, v in serial.items() if k not in strip} == {k: v for k, v in distributed.items()
                                                                   if k not in strip}
    table = pq.read_table(tmp_path / "ray" / "episodes.parquet").to_pylist()
    assert [r["episode"] for r in table] == list(range(6))
    assert (tmp_path / "ray" / "episodes.csv").read_text().count("\n") >= 7
    report = (tmp_path / "serial" / "REPORT.md").read_text()
    assert "ok_command_excess (pass)" in report and "figures/histograms.png" in report
    assert (tmp_path / "serial" / "figures" / "scatter_push.png").is_file()
    assert (tmp_path / "serial" / "figures" / "scatter_fields.png").is_file()  # against the drawn tool mass
    assert "### Episode" in report  # the worst one (one that raised), with its traceback


def test_a_killed_run_resumes(tmp_path):
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(json.dumps(_short()))
    out = tmp_path / "camp"
    cmd = [sys.executable, "-m", "mpic", "campaign", str(spec_file), "--out", str(out), "--episodes", "8",
           "--workers", "1", "--worst", "0"]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(read_rows(out)) < 3:
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    first = read_rows(out)
    assert 3 <= len(first) < 8 and not (out / "summary.json").exists()
    with open(out / "episodes.jsonl", "a") as f:  # a row the kill cut short: dropped, and nothing glued onto it
        f.write('{"episode": 99, "seed"')
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode in (0, 1), done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 8 and summary["resumed_episodes"] == len(first)
    rows = read_rows(out)
    assert sorted(r["episode"] for r in rows) == list(range(8))
    # Resumed or not, the same rows as a run without a break.
    whole = tmp_path / "whole"
    run_campaign(parse_spec(_short()), whole, 8, workers=1, worst=0)
    assert identical_tables(rows, read_rows(whole))
    # Another spec into the same folder is refused.
    with pytest.raises(MpicError, match="another spec"):
        run_campaign(parse_spec(_short(seed=4)), out, 8, workers=1, worst=0)


def test_replay_reproduces_the_row(tmp_path):
    spec = parse_spec(_short())
    run_campaign(spec, tmp_path, 3, workers=1, worst=0)
    row = read_rows(tmp_path)[2]
    done = replay(spec, 2, tmp_path / "again", gif=False)
    for key in ("max_tcp_speed_mps", "max_tcp_position_excess_m", "commanded_excess_growth_m", "fault_cycles"):
        assert done["summary"][key] == row[key], key
    assert (tmp_path / "again" / "log.npz").is_file() and (tmp_path / "again" / "timeline.png").is_file()
    p = subprocess.run([sys.executable, "-m", "mpic", "campaign", "replay", str(tmp_path), "--episode", "1",
                        "--out", str(tmp_path / "cli"), "--no-gif"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "cli" / "summary.json").is_file()


def test_the_docs_spec_example_parses_and_draws():
    import pathlib

    import yaml

    text = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "snippets" / "campaign_spec.yaml").read_text()
    spec = parse_spec(yaml.safe_load(text))
    draw = draw_episode(spec, 3)
    assert 100 <= draw["controller.mpic.impedance.K"][0] <= 2000 and draw["controller.adrc.omega0"] in (60, 90, 120)
