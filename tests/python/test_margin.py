"""The bound on the arm: the tracking margin on the paper's constrained runs, measured on the plant's TCP."""

from __future__ import annotations

import numpy as np
from mpic.report.margin import margin_section, run_margin
from mpic.report.plots import plot_margin
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario


def _run(name: str, margin: bool):
    scenario = load_scenario(name, quick=True, overrides=[f"controller.margin.enabled={str(margin).lower()}"])
    return run(scenario, "mpic")


def test_the_margin_keeps_the_tcp_inside_the_bound(tmp_path):
    on, off = _run("rectangle_position", True), _run("rectangle_position", False)
    s_on, s_off = on.summary, off.summary
    # Without: the command keeps the bound and the TCP does not (0.21 mm on this run); with: both do.
    assert s_off["max_commanded_bound_excess_m"] <= 1e-9 and s_off["max_tcp_bound_excess_m"] > 1e-4
    assert s_on["max_commanded_bound_excess_m"] <= 1e-9
    assert s_on["max_tcp_bound_excess_m"] <= 1e-4
    m = s_on["margin"]
    assert m["enabled"] and 0.0 < m["max_position_m"] <= 0.002 and m["dropped_cycles"] == 0
    # The command keeps the tightened level every cycle, and the arm ends near the bound, not a cap away from it.
    log = on.log
    level = log["position_upper"][0]
    assert (log["p_c"][:, 0] <= level - log["margin_position"][:, 0] + 1e-9).all()
    assert 0.0 <= m["tcp_gap_at_bound"]["median_m"] <= 5e-4
    assert not s_off["margin"]["enabled"] and s_off["margin"]["max_position_m"] == 0.0
    plot_margin({"mpic": log}, "margin", tmp_path / "margin.png")
    assert (tmp_path / "margin.png").stat().st_size > 0


def test_no_margin_without_a_bound_near():
    # The free run: the reach sphere and the speed limit are far, so the margin is zero and the run unchanged.
    on, off = _run("rectangle_free", True), _run("rectangle_free", False)
    assert on.summary["margin"]["max_position_m"] == 0.0 and on.summary["margin"]["max_velocity_mps"] == 0.0
    np.testing.assert_array_equal(on.log["p_c"], off.log["p_c"])


def test_the_report_section_counts_what_it_measures(tmp_path):
    results = run_margin(tmp_path, quick=True, arms=["ur5"], workers=2)
    assert set(results["ur5"]) >= {"rectangle_position", "rectangle_hri", "rectangle_velocity", "rectangle_free"}
    assert (tmp_path / "margin" / "ur5" / "rectangle_hri" / "on" / "log.npz").exists()
    text = "\n".join(margin_section(results))
    assert "## The bound on the arm" in text and "| ur5 | rectangle_hri |" in text
    hri = results["ur5"]["rectangle_hri"]
    assert hri["on"]["max_tcp_bound_excess_m"] < hri["off"]["max_tcp_bound_excess_m"]
    assert "Met: TCP excess in" in text
