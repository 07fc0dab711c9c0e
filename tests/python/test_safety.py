"""Safety below the command, measured on the simulated arm: each reproduction of the safety issue as a
regression, the campaign, and property tests that feed Controller.update random hostile inputs."""

from __future__ import annotations

import math

import mpic
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mpic.campaign import INVARIANTS, load_spec, parse_spec, run_campaign
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario

LIMIT = mpic.ConstraintParameters().speed_limit


def _run(*overrides, name="rectangle_hri"):
    return run(load_scenario(name, overrides=list(overrides)), "mpic")


def test_a_lift_cannot_drag_the_command_out_of_reach():
    r = _run("task.duration=4", "human=[{type: step, start: 1.0, duration: 1.5, force: [0, 0, 40]}]")
    s = r.summary
    assert s["max_commanded_speed_mps"] <= LIMIT + 1e-9
    assert s["max_tcp_speed_mps"] <= 1.1 * LIMIT  # was 11.8 m/s
    assert np.abs(r.log["q_c"]).max() < 2 * math.pi  # was 276 rad
    assert s["max_joint_limit_excess_rad"] == 0.0 and s["fault_cycles"] == 0


def test_a_start_beyond_a_bound_returns_within_the_limits():
    r = _run("task.duration=2", "bounds.position_upper=[-0.06, .inf, .inf]")
    s = r.summary
    assert s["start_position_excess_m"] > 0.009
    assert s["commanded_excess_growth_m"] <= 1e-12
    assert s["max_commanded_speed_mps"] <= LIMIT + 1e-9
    assert s["max_tcp_speed_mps"] <= 1.1 * LIMIT  # was 15.6 m/s
    assert s["recovering_cycles"] > 0
    inside = np.argmax(r.log["position_excess_c"] <= 1e-9)
    assert 0 < r.log["t"][inside] < 0.15


@pytest.mark.parametrize("offset", [0.3, 2 * math.pi, 10.0])
def test_one_bad_joint_sample_is_replaced(offset):
    r = _run("task.duration=2",
             f"faults=[{{type: joint_offset, start: 1.5, duration: 0.002, channel: 1, magnitude: {offset}}}]")
    s = r.summary
    assert s["invalid_input_cycles"] == 1 and s["fault_cycles"] == 0
    assert s["max_tcp_speed_mps"] < 0.05  # was 0.54 m/s (0.3 rad), 6 m/s (2π), a drop (10 rad)


def test_a_lasting_wrench_glitch_latches_a_fault_and_the_arm_stays():
    r = _run("task.duration=2.5", "faults=[{type: wrench_spike, start: 1.5, duration: 0.02, channel: 0, "
             "magnitude: -450}]")
    s = r.summary
    assert s["first_fault_s"] is not None and s["first_fault_s"] - 1.5 <= 0.025
    assert s["fault_reason"] == int(mpic.FaultReason.wrench.value)
    assert s["max_tcp_speed_mps"] <= LIMIT  # was 1.15 m/s and a 63 mm excursion
    assert np.abs(r.log["p"] - r.log["p"][0]).max() < 0.03


def test_a_one_cycle_wrench_spike_is_not_fed_forward():
    r = _run("task.duration=2", "faults=[{type: wrench_spike, start: 1.5, duration: 0.002, channel: 0, "
             "magnitude: 450}]")
    assert r.summary["invalid_input_cycles"] == 1 and r.summary["max_tcp_speed_mps"] < 0.05


def test_frozen_joint_readings_latch_a_fault():
    r = _run("task.duration=2.5", "faults=[{type: joint_frozen, start: 1.5, duration: 0.2}]")
    s = r.summary
    assert s["first_fault_s"] is not None and s["first_fault_s"] - 1.5 <= 0.025
    assert s["max_tcp_speed_mps"] < 0.05  # was 0.76 m/s


def test_the_arm_keeps_the_speed_limit_when_a_push_lets_go():
    # A 106 N push for 1 s, released at once: the command returns toward the reference at the speed limit and
    # the arm, catching up its tracking lag, overshoots it by 6 % without the speed feedback (campaign episode
    # 532 of seed 0); with it the measured TCP speed stays under the limit.
    push = ("human=[{type: step, start: 0.73, duration: 0.99, force: [-49.967, -3.5, 93.717]}, "
            "{type: bump, start: 0.26, duration: 0.6, force: [-19.278, 52.266, 48.638]}]")
    bound = "bounds.position_upper=[-0.0577, .inf, .inf]"
    off = _run("task.duration=3", push, bound, "controller.safety.speed_feedback=0").summary
    on = _run("task.duration=3", push, bound).summary
    assert off["max_commanded_speed_mps"] <= LIMIT + 1e-9 and on["max_commanded_speed_mps"] <= LIMIT + 1e-9
    assert off["max_tcp_speed_mps"] > 1.05 * LIMIT, off["max_tcp_speed_mps"]
    assert on["max_tcp_speed_mps"] <= 1.02 * LIMIT, on["max_tcp_speed_mps"]


def test_a_tool_pinned_between_a_bound_and_the_surface_does_not_wind_up():
    # The bound holds the command on the rigid surface while a person lifts the tool: the MPIC cannot yield
    # to the measured force, and the whole Jᵀw feed-forward cancels the surface's reaction to the arm's own
    # push, which grows until the joints saturate and the arm runs (campaign episode 343 of seed 0). Clamped to
    # wrench.feedforward_limit the loop is bounded. (The episode as it ran then, without the tracking margin: the
    # margin's yield to the force takes some of the runaway away on its own.)
    push = "human=[{type: step, start: 1.29, duration: 0.57, force: [26.09, -37.7, 59.55]}]"
    bound = "bounds.position_upper=[.inf, .inf, 0.0]"
    unlimited = _run("task.duration=2.2", push, bound, "controller.wrench.feedforward_limit=.inf",
                     "controller.margin.enabled=false").summary
    assert unlimited["max_tcp_speed_mps"] > 0.5 and unlimited["max_tcp_position_excess_m"] > 0.02
    s = _run("task.duration=2.2", push, bound).summary
    assert s["max_tcp_speed_mps"] <= 1.1 * LIMIT and s["max_tcp_position_excess_m"] < 2e-3
    assert s["fault_cycles"] == 0 and s["commanded_excess_growth_m"] <= 1e-12


def test_the_fault_hold_does_not_wind_up_on_the_surface():
    # After a joint fault the arm rests on the rigid surface in the active hold, its held command a few µm inside
    # it. The full wrench feed-forward cancels the surface's reaction to the arm's own push, which grows until the
    # torque saturates (campaign episode 544 of an earlier seed-0 campaign: 300 N); half of it converges. A rigid
    # held command winds the tracker's observer up even so, slowly (measured: 8.3 N mean over 1.5-2.5 s, 12.5 N
    # over 5-6 s, still rising); one that gives way to the force at hold_yield_stiffness settles at a light touch.
    def contact(*overrides: str) -> tuple[float, float, float]:
        r = _run("task.duration=6", "faults=[{type: joint_frozen, start: 0.685, duration: 0.037}]", *overrides)
        assert r.summary["fault_cycles"] > 0
        t, f = r.log["t"], np.linalg.norm(r.log["f_true"], axis=1)
        return float(f[(t > 0.75) & (t < 2.0)].max()), float(f[(t > 1.5) & (t < 2.5)].mean()), float(f[t > 5].mean())
    peak, early, late = contact()
    assert peak < 10.0 and late < 1.0 and late <= early + 0.5, (peak, early, late)
    _, rigid_early, rigid_late = contact("controller.safety.hold_yield_stiffness=.inf")
    assert rigid_late > rigid_early + 3.0, (rigid_early, rigid_late)
    assert contact("controller.safety.hold_feedforward=0.99")[0] > 50.0


def test_a_reading_that_stays_offset_is_not_believed():
    # Joint 2 reads 2.32 rad off for 0.3 s, continuously from the jump on: a fault latches, and the offset
    # reading must not become the arm's q (gravity compensated at a pose 2.3 rad away moved the arm 2.1 mm at
    # 0.052 m/s; after an overpowering lift, campaign episode 611 of seed 0, to 0.32 m/s). The prediction, q
    # integrated from the trusted q̇, stands in until a reading agrees with it within joint_resync_error.
    r = _run("task.duration=2.5",
             "faults=[{type: joint_offset, start: 1.0, duration: 0.3, channel: 2, magnitude: -2.32}]")
    s, t, p = r.summary, r.log["t"], r.log["p"]
    assert s["first_fault_s"] is not None and s["fault_cycles"] > 0
    moved = np.linalg.norm(p[t > 1.0] - p[np.argmax(t >= 1.0)], axis=1).max()
    assert moved < 1e-3 and np.linalg.norm(r.log["v"][t > 1.0], axis=1).max() < 0.02, moved


def test_a_blind_hold_still_damps_a_lift():
    # The joint readings freeze while a 76 N lift carries the arm up at 0.2 m/s, and a fault latches: the passive
    # hold cannot see the arm. Damping on q̇ dead-reckoned from the model (applied torque and trusted wrench)
    # still stops it; with no damping while blind it reached 0.50 m/s (campaign episode 500 of seed 0: 0.53).
    r = _run("task.duration=2.6", "human=[{type: ramp, start: 1.7, duration: 0.8, force: [0, 0, 76], rise: 0.2}]",
             "faults=[{type: joint_frozen, start: 2.04, duration: 0.06}]")
    s, t = r.summary, r.log["t"]
    assert s["first_fault_s"] is not None and s["first_fault_s"] - 2.04 <= 0.025
    assert np.linalg.norm(r.log["v"][(t > 1.95) & (t < 2.04)], axis=1).min() > 0.18  # lifted when it froze
    assert s["max_tcp_speed_mps"] <= 1.1 * LIMIT


def _moved_by_push_in_hold(fault: str, *overrides: str) -> tuple[float, dict]:
    """A fault latched at 1 s (100 ms long), then a 49 N push at 1.5 s for 0.5 s: how far the TCP moves."""
    r = _run("task.duration=2.5", f"faults=[{{type: {fault}, start: 1.0, duration: 0.1, channel: 1, magnitude: 0.3}}]",
             "human=[{type: step, start: 1.5, duration: 0.5, force: [30, 30, 25]}]", *overrides)
    t, p = r.log["t"], r.log["p"]
    moved = float(np.linalg.norm(p[t >= 1.5] - p[np.argmax(t >= 1.5)], axis=1).max())
    return moved, r.summary


@pytest.mark.parametrize("fault", ["wrench_nan", "joint_frozen", "joint_offset"])
def test_the_fault_hold_resists_a_push_while_the_joints_are_trusted(fault):
    # A wrench fault: the joint tracker holds the arm. A joint fault: passive while q is bad, then, the readings
    # accepted again, the hold restarts from the measured state and tracks it. The passive hold (active_hold
    # off) only damps: the push moves the arm ten times as far (measured: 10 mm against 100 mm).
    moved, s = _moved_by_push_in_hold(fault)
    assert s["first_fault_s"] is not None and s["fault_cycles"] > 0
    assert moved < 0.015, moved
    assert s["max_tcp_speed_mps"] <= 1.1 * LIMIT
    passive, _ = _moved_by_push_in_hold(fault, "controller.safety.active_hold=false")
    assert passive > 5 * moved, (passive, moved)


def test_campaign_rows_and_invariants(tmp_path):
    spec = parse_spec({**load_spec("safety").source, "seed": 3, "duration": 2.0})
    summary = run_campaign(spec, tmp_path, 4, workers=1, worst=0)
    assert summary["episodes"] == 4 and summary["errors"] == 0
    for name in INVARIANTS:
        assert summary[name]["failed"] == 0, (name, summary[name])
    rows = (tmp_path / "episodes.csv").read_text().splitlines()
    assert len(rows) == 5 and "max_tcp_speed_mps" in rows[0]


# ---- property tests: whatever arrives, the torque is finite and limited, the command within its limits ----

_ROBOT = mpic.load_robot("ur5")
_ROBOT.set_tool_offset([0.0, 0.0, 0.15])
Q0 = np.array([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
BAD = [math.nan, math.inf, -math.inf, 1e300, -1e12, 450.0, 2 * math.pi, 10.0]


@st.composite
def hostile_streams(draw):
    n = draw(st.integers(20, 120))
    events = draw(st.lists(st.tuples(st.integers(0, n - 1), st.sampled_from(["q", "qd", "w", "freeze"]),
                                     st.integers(0, 5), st.sampled_from(BAD), st.integers(1, 40)), max_size=6))
    push = draw(st.lists(st.floats(-150, 150), min_size=3, max_size=3))
    return n, events, np.array(push)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hostile_streams(), st.sampled_from(["mpic", "impedance", "clamped_impedance"]))
def test_property_hostile_inputs(stream, law):
    n, events, push = stream
    p = mpic.ControllerParameters()
    p.cartesian_law = mpic.CartesianLaw.__members__[law]
    p0 = _ROBOT.forward_kinematics(Q0)[0]
    p.mpic.constraints.position_upper = [p0[0] + 0.005, math.inf, math.inf]
    c = mpic.Controller(_ROBOT, p)
    c.reset(0.0, Q0)
    ref, out = c.make_reference(), c.make_output()
    q, qd = Q0.copy(), np.zeros(6)
    faulted = False
    for k in range(1, n):
        w = np.concatenate([push, np.zeros(3)]) * (k > 10)
        qk, qdk = q + 1e-4 * k, qd + 0.05
        for (start, what, ch, value, length) in events:
            if start <= k < start + length:
                if what == "q":
                    qk = qk.copy()
                    qk[ch] = value if not math.isfinite(value) or abs(value) > 100 else qk[ch] + value
                elif what == "qd":
                    qdk = qdk.copy()
                    qdk[ch] = value
                elif what == "w":
                    w = w.copy()
                    w[ch] = value
                else:
                    qk, qdk = Q0 + 1e-4 * start, qd + 0.05
        status = c.update(k * c.period, qk, qdk, w, ref, out)
        assert np.all(np.isfinite(out.tau)) and np.all(np.abs(out.tau) <= c.torque_limit + 1e-12)
        assert np.all(np.isfinite(out.cartesian.p)) and np.all(np.isfinite(out.joint.q))
        if law != "impedance":
            assert np.linalg.norm(out.cartesian.v) <= p.mpic.constraints.speed_limit + 1e-9
        if law == "mpic":
            assert c.constraints.position_excess(out.cartesian.p) <= 1e-9
        if faulted:
            assert status == mpic.ControllerStatus.fault  # latched
        faulted = status == mpic.ControllerStatus.fault


def test_a_bound_on_the_rigid_surface_is_held_without_pressing():
    # The tool rests on the table and the bound is the table's surface: with every step's residual weighed
    # alike the plan backed away from the bound into the table, pressed to 480 N and ran away.
    r = _run("task.duration=1.5", "bounds.position_upper=[.inf, .inf, 0.0]")
    s = r.summary
    assert s["torque_saturated_cycles"] == 0 and s["fault_cycles"] == 0
    assert r.log["f_ext"][:, 2].max() < 30.0
    assert s["max_tcp_speed_mps"] < 0.05
