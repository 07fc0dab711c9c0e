"""Passivity at the human port: the energy tank on the plant (pumped_stiffness, with and without it), its output,
the report's section, the campaign's invariants, and a bad tank configuration named."""

from __future__ import annotations

import numpy as np
import pytest
from mpic._core import ControllerStatus, MpicError
from mpic.api import Controller
from mpic.campaign.draws import draw_episode
from mpic.campaign.episode import run_episode, simulate_episode
from mpic.campaign.spec import load_spec, parse_spec
from mpic.report.passivity import passivity_section, plot_passivity
from mpic.sim.metrics import PORT_TOLERANCE_J
from mpic.sim.runner import build_controller_model, run
from mpic.sim.scenario import load_scenario


def _run(name: str, overrides: list[str]):
    return run(load_scenario(name, quick=True, overrides=overrides), "mpic")


def test_the_tank_keeps_the_pumped_stiffness_passive_and_without_it_the_person_is_pumped(tmp_path):
    on, off = _run("pumped_stiffness", []), _run("pumped_stiffness", ["controller.tank.enabled=false"])
    t_on, t_off = on.summary["tank"], off.summary["tank"]
    # The port inequality on the plant, every cycle: W(t) >= -(E(0) + T(0)) - 0.01 J, W from the scripted person's
    # force and the plant's TCP (measured here: margin +0.094 J with the tank, -0.547 J without).
    bound = -(float(on.log["arm_energy_0"]) + float(on.log["tank_initial"]))
    assert (on.log["port_work"] >= bound - PORT_TOLERANCE_J).all()
    assert t_on["port_margin_j"] >= -PORT_TOLERANCE_J
    # The ablation breaks the same inequality by more than ten times the tolerance.
    assert t_off["port_margin_j"] <= -10 * PORT_TOLERANCE_J
    assert off.log["port_work"].min() == pytest.approx(t_off["port_work_min_j"])
    # The tank's level within [minimum, maximum] in every cycle; the ramps stretched, nothing forced.
    tank = on.scenario.controller_parameters().tank
    level = on.log["tank_level"]
    assert (level >= tank.minimum - 1e-12).all() and (level <= tank.maximum + 1e-12).all()
    assert t_on["ramp_delay_s"] > 0.5 and t_on["forced_j"] == 0.0
    assert on.log["tank_ramp_pace"].min() < 0.1
    # The person's work is the plant's: ∫ F_h·v over the run, from the logged force and TCP.
    w = np.concatenate([[0.0], np.cumsum((on.log["f_human"][:-1] * np.diff(on.log["p"], axis=0)).sum(axis=1))])
    np.testing.assert_allclose(on.log["port_work"], w, atol=1e-12)
    # Without the tank the controller says nothing of it.
    assert (off.log["tank_level"] == 0.0).all() and not t_off["enabled"]
    logs = {"pumped_stiffness": {"tank": on.log, "no tank": off.log}}
    plot_passivity(logs, tmp_path / "tank.png")
    assert (tmp_path / "tank.png").stat().st_size > 0
    lines = passivity_section({"pumped_stiffness": {"tank": on.summary, "no tank": off.summary}})
    assert any("**no**" in line for line in lines) and any("| yes |" in line for line in lines)


def test_where_the_tank_can_pay_it_changes_nothing():
    # A free run (no person, no bound): the reference's and the law's storage stay within the tank: bit-identical.
    on, off = _run("rectangle_free", ["task.duration=2.0"]), _run("rectangle_free", ["task.duration=2.0",
                                                                                     "controller.tank.enabled=false"])
    assert on.log["tank_reference_pace"].min() == 1.0
    np.testing.assert_array_equal(on.log["tau"], off.log["tau"])


def test_a_bad_tank_is_named_before_anything_runs():
    with pytest.raises(MpicError, match=r"controller\.tank\.minimum = 2: must be below maximum"):
        load_scenario("pumped_stiffness", quick=True, overrides=["controller.tank.minimum=2.0"])
    # The core checks too, whoever builds the parameters.
    good = load_scenario("pumped_stiffness", quick=True)
    params = good.controller_parameters()
    model = build_controller_model(good, params)
    params.tank.initial = 5.0
    with pytest.raises(MpicError, match=r"tank\.initial"):
        Controller(model, params)


def test_the_passivity_campaign_draws_in_phase_changes_and_checks_the_port():
    spec = parse_spec({**load_spec("passivity").source, "duration": 3.0})
    draw = draw_episode(spec, 2)
    assert draw["impedance_changes"] and all(c["time"] < 3.0 for c in draw["impedance_changes"])
    assert [c["time"] for c in draw["impedance_changes"]] == sorted(c["time"] for c in draw["impedance_changes"])
    row = run_episode(spec, 2)
    assert row["error"] == ""
    assert row["ok_port"] and row["ok_tank_level"] and row["port_margin_j"] >= -PORT_TOLERANCE_J


def test_the_pumping_campaign_breaks_the_port_without_the_tank_and_holds_with_it():
    # Episode 1 of the randomized pumped stiffness (measured over 100 episodes: ok_port in 100 with the tank, margin
    # >= +0.065 J; in 20 without it, margin down to -1.03 J).
    spec = load_spec("pumping")
    on = run_episode(spec, 1)
    off = run_episode(parse_spec({**spec.source, "set": {"controller.tank.enabled": False}}), 1)
    assert on["error"] == "" and off["error"] == ""
    assert on["ok_port"] and on["ok_tank_level"]
    assert not off["ok_port"] and off["port_margin_j"] <= -10 * PORT_TOLERANCE_J



def test_a_fault_hold_under_a_hard_push_gives_back_no_more_than_the_person_put_in():
    # Safety campaign episode 128: an F/T fault latches a stop at 1.63 s, then a 90 N push for 1.2 s. The hold's
    # observer rejects the push, an integrator: unpaid, it drove the arm back against the push and, lagging its
    # release, on past the hold (measured: margin -0.114 J without the tank). Paid by the tank it cancels less of the
    # push as the tank runs low, none at T_min, and the arm goes back to the hold once the push ends.
    spec = load_spec("safety")
    on = simulate_episode(spec, 128, draw_episode(spec, 128))[2]
    off_spec = parse_spec({**spec.source, "set": {"controller.tank.enabled": False}})
    off = simulate_episode(off_spec, 128, draw_episode(off_spec, 128))[2]
    stopped = on.log["status"].astype(int) == int(ControllerStatus.fault.value)
    assert stopped[-1] and stopped.sum() > 1000
    assert on.summary["tank"]["port_margin_j"] >= -PORT_TOLERANCE_J
    assert off.summary["tank"]["port_margin_j"] <= -10 * PORT_TOLERANCE_J
    assert on.summary["tank"]["min_hold_rejection"] < 0.1  # the tank ran low in the hold and the rejection fell
    assert (on.log["tank_hold_rejection"][~stopped] == 1.0).all()
    # As the push ends (3.17-3.22 s, under 7 N): the arm back at the hold; unpaid, it overshot it by 10 mm.
    for result, least, most in ((on, 0.0, 1e-3), (off, 5e-3, np.inf)):
        t = result.log["t"]
        ending = (t > 3.17) & (t < 3.22)
        gap = np.linalg.norm(result.log["p"][ending] - result.log["p_c"][ending], axis=1).max()
        assert least < gap < most
