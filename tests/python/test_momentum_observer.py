"""The momentum observer against MuJoCo: on the simulated arm, whose own dynamics engine knows the true force, the
external force estimated from the joints alone (q, q̇ and the torque applied) matches the person's push."""

import mpic
import numpy as np
import pytest
from mpic.sim import runner
from mpic.sim.scenario import load_scenario

ZERO6 = "[0, 0, 0, 0, 0, 0]"


@pytest.fixture(scope="module")
def hri_run():
    # The HRI run's pushes (±20 N along x, 10 N along y) with the arm moving along the rectangle between them; no
    # surface (the force on the tool is the person's alone) and no joint friction or rotor inertia the model lacks,
    # the tool as the model has it: what a link-side joint-torque reading gives a real arm's observer.
    s = load_scenario("rectangle_hri", overrides=[
        "model_error.tool_mass_factor=1.0", "model_error.tool_com_offset=[0, 0, 0]", f"plant.viscous={ZERO6}",
        f"plant.coulomb={ZERO6}", f"plant.armature={ZERO6}", "plant.surface.enabled=false", "task.duration=21"])
    result = runner.run(s, "mpic")
    params = s.controller_parameters()
    robot = runner.build_controller_model(s, params)
    observer = mpic.MomentumObserver(robot, mpic.MomentumObserverParameters(), params.period)
    log = result.log
    q, qd, tau = log["q"], log["qd"], log["tau"]
    observer.reset(q[0], qd[0])
    estimated = np.zeros((len(q), 3))
    for k in range(len(q) - 1):  # tau[k] acted over cycle k; (q, q̇) at k + 1 closes it
        observer.update(q[k + 1], qd[k + 1], tau[k])
        w, singular = observer.wrench(robot.jacobian(q[k + 1]))
        assert not singular
        estimated[k + 1] = w[:3]
    applied = np.vstack([np.zeros((1, 3)), log["f_human"][:-1]])  # the push over the cycle each estimate closes
    return log, estimated, applied


def test_without_contact_the_moving_arm_reads_no_force(hri_run):
    log, estimated, applied = hri_run
    free = (np.linalg.norm(applied, axis=1) == 0.0) & (log["t"] > 0.5)  # after the bias window
    assert free.sum() > 3000 and np.linalg.norm(log["v"][free], axis=1).max() > 0.01  # the arm moves meanwhile
    assert np.linalg.norm(estimated[free], axis=1).max() <= 1.5  # measured 0.22 N


def test_the_pushes_are_read_with_their_size_and_sign(hri_run):
    log, estimated, applied = hri_run
    pushing = np.linalg.norm(applied, axis=1) >= 5.0
    assert pushing.sum() > 1000
    error = np.linalg.norm(estimated[pushing] - applied[pushing], axis=1)
    allowed = np.maximum(2.0, 0.1 * np.linalg.norm(applied[pushing], axis=1))
    assert (error <= allowed).all(), error.max()  # measured 0.18 N at most
    # Sign and frame: the estimate points along the push, in base axes.
    cos = np.einsum("ij,ij->i", estimated[pushing], applied[pushing]) / (
        np.linalg.norm(estimated[pushing], axis=1) * np.linalg.norm(applied[pushing], axis=1))
    assert cos.min() > 0.99


@pytest.fixture(scope="module")
def hri_observer_and_sensor():
    """The paper's rectangle_hri on the UR5 plant as it is (joint friction, rotor inertia, the surface, the tool's
    mass error), once with the wrist sensor and once with the controller's observer on the plant's link-side joint
    torques instead."""
    runs = {}
    for source in ("sensor", "observer"):
        s = load_scenario("rectangle_hri", overrides=[f"controller.wrench.source={source}"], quick=True)
        runs[source] = runner.run(s, "mpic")
    # And without the surface: nothing but the person touches the arm.
    s = load_scenario("rectangle_hri", overrides=["controller.wrench.source=observer", "plant.surface.enabled=false"],
                      quick=True)
    runs["no_contact"] = runner.run(s, "mpic")
    return runs


def test_with_the_plants_friction_and_rotor_inertia_the_moving_arm_reads_no_force(hri_observer_and_sensor):
    log = hri_observer_and_sensor["no_contact"].log
    t = log["t"]
    # Moving along the rectangle with no push (after the bias: 0.23 s at rest after the reset, no force fed).
    free = ((t > 0.5) & (t < 7.5)) | ((t > 11.2) & (t < 12.0))
    assert np.abs(log["v_d"][free]).max() > 5e-3  # the arm moves
    assert np.linalg.norm(log["f_ext"][free], axis=1).max() <= 1.5
    np.testing.assert_array_equal(log["f_ext"][:100], 0.0)  # nothing fed while the bias is taken


def test_the_hri_run_with_the_observer_keeps_the_bound_on_the_command_and_on_the_arm(hri_observer_and_sensor):
    m = hri_observer_and_sensor["observer"].summary
    assert m["max_commanded_bound_excess_m"] <= 1e-9
    assert m["max_tcp_bound_excess_m"] < 1e-3
    assert m["qp_not_solved"] == 0 and m["invalid_input_cycles"] == 0


def test_the_person_moves_the_arm_as_far_with_the_observer_as_with_the_wrist_sensor(hri_observer_and_sensor):
    def displacement(result):
        log = result.log
        away = (log["t"] > 7.5) & (log["t"] < 10.5)  # the −20 N push away from the bound
        return np.abs(log["p"][away, 0] - log["p_d"][away, 0]).max()

    sensor, observer = (displacement(hri_observer_and_sensor[k]) for k in ("sensor", "observer"))
    assert sensor > 0.03  # the push moved the arm (20 N against K = 500 N/m)
    assert abs(observer - sensor) <= 0.2 * sensor
