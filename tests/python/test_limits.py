"""Limits that move, end to end on the MuJoCo plant and through the API: a wall with a preview, ISO/TS 15066
power and force limiting and speed and separation monitoring, impedance changes while the arm runs."""

import math

import mpic
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario, scenario_from_dict


@pytest.fixture(scope="module")
def runs():
    cache = {}

    def get(name, law="mpic", *overrides):
        key = (name, law, overrides)
        if key not in cache:
            cache[key] = run(load_scenario(name, quick=True, overrides=list(overrides)), law)
        return cache[key]

    return get


def test_a_wall_that_closes_in_under_a_push_holds_on_the_command_and_the_arm(runs):
    r = runs("moving_wall")
    s, log = r.summary, r.log
    assert s["max_commanded_bound_excess_m"] <= 1e-9
    assert s["max_tcp_bound_excess_m"] < 1e-3
    assert s["qp_not_solved"] == 0
    # The push holds the command on the wall (less the tracking margin), and the command follows it in (the wall
    # moved 40 mm); the margin no more than its cap.
    t, wall, p_c, margin = log["t"], log["wall_level"][:, 0], log["p_c"][:, 0], log["margin_position"][:, 0]
    held = (t > 6.0) & (t < 7.5)
    assert np.all(wall[held] - margin[held] - p_c[held] < 1e-4)
    assert margin.max() <= 0.002
    assert wall[held].max() < log["origin"][0] - 0.029
    # The clamped IC keeps its command inside too, but the arm it drives overshoots the wall by far more.
    clamped = runs("moving_wall", "clamped_impedance").summary
    assert clamped["max_tcp_bound_excess_m"] > 10 * s["max_tcp_bound_excess_m"]


def test_a_wall_without_a_preview_is_reported_and_followed_within_the_limits():
    scenario = load_scenario("moving_wall", quick=True)
    scenario.walls[0].preview = False
    r = run(scenario, "mpic")
    log = r.log
    assert r.summary["qp_not_solved"] == 0
    # The wall starts in at 0.1 m/s from rest at once: a command told only its level now falls behind while it
    # accelerates, by the least the acceleration limit along x allows (a_x = offset · 10 m/s²: v² / (2 a_x)) and a
    # period's travel; the status says so (recovering).
    recovering = log["status"].astype(int) == int(mpic.ControllerStatus.recovering.value)
    assert recovering.any()
    a_x = mpic.NormPolytope(14).offset * 10.0
    least = 0.1**2 / (2 * a_x) + 0.1 * 0.002
    assert least / 2 < r.summary["max_commanded_bound_excess_m"] <= 1.05 * least
    assert np.linalg.norm(log["a_c"], axis=1).max() <= 10.0 * (1 + 1e-9)


def test_pfl_holds_the_speed_toward_the_region_on_the_command_and_the_arm(runs):
    p = runs("pfl_fast").summary["pfl"]
    assert p["max_command_over_limit"] <= 1.0 + 1e-9
    assert p["max_tcp_over_limit"] <= 1.1
    assert p["max_command_over_limit"] > 0.95, "the limit must bind in this run"
    # The limit is the Annex's formula at the model's m_R (chest: 280 N, 25 N/mm, 40 kg).
    log = runs("pfl_fast").log
    m = log["effective_mass"]
    mu = 1.0 / (1.0 / 40.0 + 1.0 / m)
    np.testing.assert_allclose(log["pfl_speed_limit"], 280.0 / np.sqrt(mu * 25e3), rtol=1e-12)


def test_pfl_on_the_hri_run_keeps_its_limit(runs):
    p = runs("rectangle_hri", "mpic", "controller.pfl.enabled=true", "controller.pfl.region=chest",
             "controller.pfl.direction=[1, 0, 0]").summary["pfl"]
    assert p["max_command_over_limit"] <= 1.0 + 1e-9
    assert p["max_tcp_over_limit"] <= 1.1


def test_ssm_stops_the_arm_while_a_person_stands_close_and_lets_it_go_on(runs):
    r = runs("ssm_walk")
    log, s = r.log, r.summary["ssm"]
    t = log["t"]
    assert s["min_speed_limit_mps"] <= 1e-4
    assert s["min_command_clearance_m"] >= 0.0
    standing = (t > 2.5) & (t < 4.5)
    assert np.linalg.norm(log["v"][standing], axis=1).max() < 5e-3
    assert np.linalg.norm(log["v_c"][(t > 4.8) & (t < 6.5)], axis=1).max() > 0.1, "it goes on once they leave"
    # The limit is 5.5.4's at the measured separation (v_h = 1.6 m/s, T_r 0.3 s, a = 2 m/s², C 0.2 m, Z 0.02 m).
    ssm = mpic.SsmParameters()
    ssm.reaction_time, ssm.intrusion, ssm.uncertainty = 0.3, 0.2, 0.02
    k = np.searchsorted(t, 1.2)
    assert log["ssm_speed_limit"][k] == pytest.approx(ssm.speed_limit(log["separation"][k], 1.6, 2.0), rel=1e-12)


def test_a_softened_impedance_yields_and_the_stiff_one_comes_back_without_a_jump(runs):
    r = runs("variable_impedance")
    log = r.log
    t, y = log["t"], log["p_c"][:, 1] - log["p_d"][:, 1]
    assert np.abs(y[(t > 7.0) & (t < 8.5)]).max() > 0.1, "K = 50 N/m under 10 N: ~0.2 m"
    assert np.abs(y[(t > 12.6)]).max() < 2e-3
    ch = r.summary["impedance_changes"]
    for c in ch["changes"]:
        assert c["max_velocity_step_mps"] <= ch["velocity_step_allowed_mps"] * (1 + 1e-9)
    # The ramps' own jerk, without the tracking margin: with it the command also meets the x bound's tightened level
    # during the stiffening ramp, and that row's activation is a jerk of its own (402 m/s³, within the acceleration
    # limit: the velocity step above).
    ramps = runs("variable_impedance", "mpic", "controller.margin.enabled=false").summary["impedance_changes"]
    for c in ramps["changes"]:
        assert c["max_jerk_mps3"] <= max(1.5 * c["max_jerk_before_mps3"], 150.0)


def test_limits_through_the_python_api():
    p = mpic.MpicParameters()
    p.constraints.position_upper = [0.01, math.inf, math.inf]
    m = mpic.Mpic(p)
    m.reset(np.zeros(3))
    inp, out = m.make_input(), m.make_output()
    inp.limits.assign(p.constraints, p.Np)
    levels = inp.limits.position_upper.copy()
    levels[0, :] = 0.004
    inp.limits.position_upper = levels
    inp.f_ext = np.array([30.0, 0.0, 0.0])
    for _ in range(500):
        m.update(inp, out)
    assert out.command.p[0] == pytest.approx(0.004, abs=1e-9)
    assert m.constraints_at(1).position_upper[0] == 0.004
    levels[0, 3] = math.nan
    inp.limits.position_upper = levels
    assert m.update(inp, out) == mpic.Status.invalid_input
    with pytest.raises(mpic.MpicError, match="impedance.K"):
        bad = mpic.ImpedanceParameters()
        bad.K = [-1.0, 1.0, 1.0]
        m.set_impedance(bad, 0.2)
    assert mpic.iso_body_region_limits(mpic.BodyRegion.hand) == (280.0, 75e3, 0.6)
    assert mpic.pfl_speed_limit(280.0, 75e3, 0.6, 10.0) == pytest.approx(1.359, abs=1e-3)


def test_limits_errors_name_the_field():
    base = load_scenario("moving_wall")
    data = {"name": "x", "bounds": {"position_upper": [0.01, math.inf, math.inf]},
            "walls": [{"bound": "position_lower", "points": [[0, 0.0]]}]}
    with pytest.raises(mpic.MpicError, match=r"walls\[0\].bound"):
        scenario_from_dict(data)
    with pytest.raises(mpic.MpicError, match=r"walls\[0\].bound"):
        scenario_from_dict({"walls": [{"bound": "speed", "points": [[0, 0.0]]}]})
    with pytest.raises(mpic.MpicError, match=r"people\[0\].points"):
        scenario_from_dict({"people": [{"points": [[0, 1.0]]}]})
    with pytest.raises(mpic.MpicError, match="controller.ssm.points"):
        scenario_from_dict({"people": [{"points": [[0, 1.0, 0, 0]]}], "controller": {"ssm": {"points": 2}}})
    with pytest.raises(mpic.MpicError, match=r"impedance_changes\[0\].K"):
        scenario_from_dict({"impedance_changes": [{"time": 1.0, "K": [1, -1, 1]}]})
    with pytest.raises(mpic.MpicError, match="controller.pfl.region"):
        scenario_from_dict({"controller": {"pfl": {"region": "elbow"}}})
    assert base.walls and base.walls[0].preview


def test_mpic_play_feeds_the_limits_that_move():
    from mpic.play import Session

    session = Session(load_scenario("ssm_walk"), "mpic")
    for _ in range(200):
        session.step()
    r = session.result(1.0)
    assert r.log["human_points"].shape == (200, 3)
    assert r.summary["ssm"]["min_separation_m"] == pytest.approx(r.log["separation"].min())
    assert np.isfinite(r.log["ssm_speed_limit"]).all()


# ---- property test: whatever arrives in the limits, the torque is finite and limited and the status says so ----

_BAD = [math.nan, math.inf, -math.inf, 1e300, -1e12, 0.0, -0.5]


@st.composite
def _hostile_limits(draw):
    n = draw(st.integers(20, 80))
    events = draw(st.lists(st.tuples(
        st.integers(0, n - 1), st.sampled_from(["upper", "normal", "offset", "speed", "human", "human_v", "shape",
                                                "impedance"]),
        st.integers(0, 2), st.sampled_from(_BAD), st.integers(1, 20)), max_size=5))
    return n, events


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_hostile_limits(), st.booleans())
def test_property_hostile_limits(stream, pfl_every_direction):
    n, events = stream
    robot = mpic.load_robot("ur5")
    robot.set_tool_offset([0.0, 0.0, 0.15])
    q0 = np.array([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
    p0 = robot.forward_kinematics(q0)[0]
    p = mpic.ControllerParameters()
    p.mpic.constraints.position_upper = [p0[0] + 0.01, math.inf, math.inf]
    p.mpic.constraints.halfspaces = [mpic.HalfSpace([0.0, 1.0, 0.0], float(p0[1] + 0.02))]
    p.pfl.enabled = True
    p.pfl.direction = [0.0, 0.0, 0.0] if pfl_every_direction else [1.0, 0.0, 0.0]
    p.ssm.points = 1
    c = mpic.Controller(robot, p)
    c.reset(0.0, q0)
    ref, out = c.make_reference(), c.make_output()
    Np = c.horizon
    good_upper = np.tile(np.array(p.mpic.constraints.position_upper)[:, None], (1, Np))
    for k in range(1, n):
        ref.limits.position_upper = good_upper
        ref.limits.halfspace_normals = np.array([[0.0], [1.0], [0.0]])
        ref.limits.halfspace_offsets = np.full((1, Np), p0[1] + 0.02)
        ref.speed_limit = math.inf
        ref.human_points = np.array([[p0[0] + 1.0], [p0[1]], [p0[2]]])
        ref.human_velocities = np.zeros((3, 1))
        for (start, what, ch, value, length) in events:  # the events of one cycle add up
            if not start <= k < start + length:
                continue
            if what == "upper":
                u = np.array(ref.limits.position_upper)
                u = u if u.shape == good_upper.shape else good_upper.copy()
                u[ch, k % Np] = value
                ref.limits.position_upper = u
            elif what == "normal":
                nrm = np.array(ref.limits.halfspace_normals)
                nrm[ch, 0] = value
                ref.limits.halfspace_normals = nrm
            elif what == "offset":
                ref.limits.halfspace_offsets = np.full((1, Np), value)
            elif what == "speed":
                ref.speed_limit = value
            elif what == "human":
                h = np.array(ref.human_points)
                h[ch, 0] = value
                ref.human_points = h
            elif what == "human_v":
                hv = np.array(ref.human_velocities)
                hv[ch, 0] = value
                ref.human_velocities = hv
            elif what == "shape":
                ref.limits.position_upper = np.zeros((3, 2))  # neither 1 nor Np columns
            elif what == "impedance":  # a stiffness of 100 × value: out of range is an error naming it, at once
                imp = mpic.ImpedanceParameters()
                imp.K = [value * 100, 500, 50]
                if math.isfinite(value) and 0 < value * 100 <= 1e6:
                    c.set_impedance(imp, 0.05)
                else:
                    with pytest.raises(mpic.MpicError, match="impedance.K"):
                        c.set_impedance(imp, 0.05)

        # What was fed, as it stands after the events: NaN, an absurd finite value, an upper level of −inf, a zero or
        # non-finite normal, a wrong shape are rejected; inf where it frees a side, or marks nobody, is not.
        def absurd(x):
            x = np.asarray(x, dtype=float)
            return bool(np.isnan(x).any() or (np.isfinite(x) & (np.abs(x) > 1e6)).any())

        u, nrm = np.asarray(ref.limits.position_upper), np.asarray(ref.limits.halfspace_normals)
        bad_input = (u.shape != good_upper.shape or absurd(u) or bool((u == -math.inf).any())
                     or absurd(nrm) or not np.isfinite(nrm).all() or np.linalg.norm(nrm) == 0
                     or absurd(ref.limits.halfspace_offsets) or bool((np.asarray(ref.limits.halfspace_offsets)
                                                                       == -math.inf).any())
                     or math.isnan(ref.speed_limit) or absurd(ref.human_points)
                     or absurd(ref.human_velocities) or not np.isfinite(ref.human_velocities).all())
        status = c.update(k * c.period, q0, np.zeros(6), np.array([20.0, 0, 0, 0, 0, 0]), ref, out)
        assert np.all(np.isfinite(out.tau)) and np.all(np.abs(out.tau) <= c.torque_limit + 1e-12)
        assert np.all(np.isfinite(out.cartesian.p)) and np.all(np.isfinite(out.cartesian.v))
        assert np.linalg.norm(out.cartesian.v) <= p.mpic.constraints.speed_limit + 1e-9
        if bad_input and status != mpic.ControllerStatus.fault:
            assert status == mpic.ControllerStatus.invalid_input, (status, events)
