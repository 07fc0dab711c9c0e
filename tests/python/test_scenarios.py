"""Short versions of every scenario on the MuJoCo plant, asserting what the paper claims; the log, the
summary and the CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest
from mpic.sim.runner import LOG_FIELDS, run
from mpic.sim.scenario import list_scenarios, load_scenario

SUMMARY_KEYS = {"mean_abs_tracking_error_mm", "mean_abs_command_error_mm", "joint_rmse_rad",
                "max_commanded_bound_excess_m", "max_tcp_bound_excess_m", "max_speed_excess_mps", "solve_time_us",
                "qp_not_solved", "realtime_factor"}


@pytest.fixture(scope="module")
def quick_runs():
    cache = {}

    def get(name, law):
        if (name, law) not in cache:
            cache[(name, law)] = run(load_scenario(name, quick=True), law)
        return cache[(name, law)]

    return get


def test_every_builtin_scenario_loads():
    names = set(list_scenarios())
    assert {"rectangle_free", "rectangle_position", "rectangle_hri", "rectangle_velocity", "semicircle_free",
            "semicircle_position", "semicircle_velocity"} <= names
    for name in names:
        s = load_scenario(name)
        assert s.figures and s.laws


@pytest.mark.parametrize("name", ["rectangle_position", "semicircle_position", "rectangle_hri"])
def test_mpic_holds_the_position_bound_while_ic_crosses_it(quick_runs, name):
    m, ic = quick_runs(name, "mpic").summary, quick_runs(name, "impedance").summary
    assert m["max_commanded_bound_excess_m"] <= 1e-9
    assert m["max_tcp_bound_excess_m"] < 1e-3
    assert m["qp_not_solved"] == 0
    assert ic["max_commanded_bound_excess_m"] > 5e-3
    assert ic["max_tcp_bound_excess_m"] > 5e-3


@pytest.mark.parametrize("name", ["rectangle_velocity", "semicircle_velocity"])
def test_mpic_holds_the_velocity_cap_while_ic_exceeds_it(quick_runs, name):
    m, ic = quick_runs(name, "mpic").summary, quick_runs(name, "impedance").summary
    assert m["max_speed_excess_mps"] <= 1e-9
    assert ic["max_speed_excess_mps"] > 1e-3
    log = quick_runs(name, "mpic").log
    # It does move, at the cap tightened by the tracking margin (at most half of it: docs/tracking-margin.md).
    cap, v = log["velocity_upper"][0], log["v_c"][:, 0]
    assert v.max() >= 0.5 * cap
    assert (v >= cap - log["margin_velocity"][:, 0] - 1e-4).any()


def test_hri_push_away_is_compliant_push_into_is_held(quick_runs):
    r = quick_runs("rectangle_hri", "mpic")
    log, s = r.log, r.scenario
    bound = log["position_upper"][0]
    t = log["t"]
    away, into = s.human[0], s.human[1]
    assert away.force[0] < 0 < into.force[0]
    in_away = (t > away.start + away.rise) & (t < away.start + away.duration - away.rise)
    in_into = (t > into.start) & (t < into.start + into.duration)
    # Away: the command follows the hand off the bound (compliance), by centimetres.
    assert (bound - log["p_c"][in_away, 0]).max() > 0.01
    # Into: held at the bound, command exactly, the arm within a millimetre, while the hand pushes 20 N.
    assert (log["p_c"][in_into, 0] - bound).max() <= 1e-9
    assert (log["p"][in_into, 0] - bound).max() < 1e-3
    assert (bound - log["p_c"][in_into, 0]).max() < 2e-3
    assert np.abs(log["f_ext"][in_into, 0]).max() > 10.0  # the sensor saw the push


@pytest.mark.parametrize("name", ["rectangle_free", "semicircle_free"])
def test_free_run_tracking_error_is_bounded(quick_runs, name):
    s = quick_runs(name, "mpic").summary
    assert s["mean_abs_tracking_error_mm"]["x"] < 0.5 and s["mean_abs_tracking_error_mm"]["y"] < 0.5
    assert max(s["joint_rmse_rad"][j] for j in ("J1", "J2", "J3")) < 1.5e-3
    assert s["max_commanded_bound_excess_m"] == 0.0 and s["qp_not_solved"] == 0
    # Unconstrained, MPIC and IC give the same command (the solver is skipped), to rounding.
    ic = quick_runs(name, "impedance")
    np.testing.assert_allclose(quick_runs(name, "mpic").log["p_c"], ic.log["p_c"], rtol=0, atol=1e-9)


def test_log_and_summary_have_the_documented_fields(quick_runs, tmp_path):
    r = quick_runs("rectangle_position", "mpic")
    n = len(r.log["t"])
    # Per-scenario widths (one column per moving wall, three per person: none here); columns documented as
    # "inf: off" (or none) are inf in a run without that limit, never NaN.
    widths = {"wall_level": 0, "human_points": 0, **{k: 6 for k, (w, _, _) in LOG_FIELDS.items() if w == "n"}}
    for name, (width, _, doc) in LOG_FIELDS.items():
        arr = np.asarray(r.log[name])
        assert arr.shape[0] == n, name
        assert (arr.shape[1] if arr.ndim == 2 else 1) == widths.get(name, width), name
        if "inf: " in doc:
            assert not np.isnan(arr).any(), name
        else:
            assert np.all(np.isfinite(arr)), name
    assert SUMMARY_KEYS <= set(r.summary)
    assert set(r.summary["joint_rmse_rad"]) == {f"J{i}" for i in range(1, 7)}
    assert set(r.summary["solve_time_us"]) == {"median", "p99", "max"}
    out = r.save(tmp_path / "run")
    saved = json.loads((out / "summary.json").read_text())
    assert saved == json.loads(json.dumps(r.summary))
    assert set(np.load(out / "log.npz").files) >= set(LOG_FIELDS)


def test_torque_stays_within_limits_and_finite(quick_runs):
    r = quick_runs("rectangle_hri", "clamped_impedance")
    assert np.all(np.isfinite(r.log["tau"]))
    assert r.summary["invalid_input_cycles"] == 0


def test_cli_list_run_and_set(tmp_path):
    cli = [sys.executable, "-m", "mpic"]
    listing = subprocess.run(cli + ["list"], capture_output=True, text=True, check=True)
    assert "rectangle_hri" in listing.stdout
    out = tmp_path / "cli"
    subprocess.run(cli + ["run", "rectangle_position", "--quick", "--law", "mpic", "--out", str(out),
                          "--set", "task.duration=4.0", "--set", "bounds.position_upper=[0.0, .inf, .inf]",
                          "--set", "controller.mpic.impedance.K=[400, 400, 50]"],
                   capture_output=True, text=True, check=True)
    summary = json.loads((out / "rectangle_position" / "mpic" / "summary.json").read_text())
    assert summary["duration_s"] == pytest.approx(4.002)
    assert summary["max_commanded_bound_excess_m"] <= 1e-9
    assert list((out / "figures").glob("fig11_*.png"))
    config = tmp_path / "mine.yaml"
    config.write_text("bounds: {position_upper: [.inf, 0.0, .inf]}\n"
                      "human: [{type: bump, start: 1.0, duration: 1.0, force: [0, 30, 0]}]\n"
                      "task: {duration: 3.0}\n")
    subprocess.run(cli + ["run", "rectangle_free", "--config", str(config), "--law", "mpic", "--law", "impedance",
                          "--out", str(out)], capture_output=True, text=True, check=True)
    # Without --out: into runs/ under the working directory, and it says so.
    default = subprocess.run(cli + ["run", "rectangle_position", "--quick", "--law", "mpic",
                                    "--set", "task.duration=0.5"], capture_output=True, text=True, check=True,
                             cwd=tmp_path)
    assert (tmp_path / "runs" / "rectangle_position" / "mpic" / "summary.json").is_file()
    assert "written to runs/rectangle_position" in " ".join(default.stdout.split())
    mine = {law: json.loads((out / "rectangle_free" / law / "summary.json").read_text())
            for law in ("mpic", "impedance")}
    assert mine["mpic"]["max_commanded_bound_excess_m"] <= 1e-9  # a y bound the scenario never had, pushed into
    assert mine["impedance"]["max_commanded_bound_excess_m"] > 0.01
    bad = subprocess.run(cli + ["run", "rectangle_position", "--out", str(out), "--set", "controller.adrc.h0=-1"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "controller.adrc.h0 = -1" in bad.stderr
    bad = subprocess.run(cli + ["run", "rectangle_position", "--out", str(out), "--law", "pid"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "--law 'pid': must be one of mpic" in bad.stderr
    bad = subprocess.run(cli + ["run", "rectangle_position", "--out", str(out), "--set", "task.spead=1"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "task.spead: unknown field" in bad.stderr


def test_scenario_errors_name_the_field():
    from mpic import MpicError

    with pytest.raises(MpicError, match=r"human\[0\]\.type = 'shove': must be one of step, ramp, bump"):
        load_scenario("rectangle_hri", overrides=["human=[{type: shove}]"])
    with pytest.raises(MpicError, match=r"task\.path\.type = 'spiral'"):
        load_scenario("rectangle_free", overrides=["task.path={type: spiral}"])
    with pytest.raises(MpicError, match=r"laws: 'admittance'"):
        load_scenario("rectangle_free", overrides=["laws=[admittance]"])
    with pytest.raises(MpicError, match=r"scenario = 'nope'"):
        load_scenario("nope")
