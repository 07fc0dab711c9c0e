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
