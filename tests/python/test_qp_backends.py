"""Every QP backend agrees with an independent OSQP solve of the same condensed problem."""

import mpic
import numpy as np
import osqp
import pytest
import scipy.sparse as sp

BACKENDS = [mpic.QpBackend.qpoases, mpic.QpBackend.eiquadprog, mpic.QpBackend.dual]


def osqp_solve(H, g, A, lo, hi, required=True):
    solver = osqp.OSQP()
    solver.setup(P=sp.csc_matrix(np.triu(H)), q=g, A=sp.csc_matrix(A), l=lo, u=hi, eps_abs=1e-12,
                 eps_rel=1e-12, max_iter=200000, polish=True, verbose=False, scaling=10)
    res = solver.solve()
    if not required and res.info.status != "solved":
        return None
    assert res.info.status == "solved", res.info.status
    return res.x


def instance(rng, tight, diagonal_R=False):
    p = mpic.MpicParameters()
    p.Np = int(rng.integers(2, 16))
    p.impedance.M = rng.uniform(1.0, 10.0, 3)
    p.impedance.K = rng.uniform(10.0, 1000.0, 3)
    p.impedance.D = rng.uniform(5.0, 150.0, 3)
    period = float(rng.choice([0.002, 0.005, 0.01]))
    p.impedance.discretization = [mpic.Discretization.zoh, mpic.Discretization.forward_euler,
                                  mpic.Discretization.semi_implicit_euler][int(rng.integers(3))]
    if diagonal_R:  # the Hessian separates by axis: each axis' own QP first (solver.split_axes)
        p.R = np.diag(rng.uniform(0.2, 5.0, 3))
    else:  # a full residual weight, decaying over the horizon: the Hessian couples the axes
        a = rng.normal(size=(3, 3))
        p.R = a @ a.T + 0.5 * np.eye(3)
    p.residual_decay = float(rng.uniform(0.8, 1.0))
    w = 0.001 if tight else 0.01
    p.constraints.position_upper = rng.uniform(0.5, 1.0, 3) * w
    p.constraints.position_lower = -rng.uniform(0.5, 1.0, 3) * w
    p.constraints.velocity_upper = rng.uniform(0.5, 1.0, 3) * w * 2
    p.constraints.velocity_lower = -rng.uniform(0.5, 1.0, 3) * w * 2
    p.constraints.halfspaces = [mpic.HalfSpace(rng.normal(size=3), w * 0.8)]
    return p, period


@pytest.mark.parametrize("diagonal_R", [False, True], ids=["full_R", "diagonal_R"])
@pytest.mark.parametrize("tight", [False, True], ids=["some_active", "many_active"])
def test_backends_match_osqp(rng, tight, diagonal_R):
    checked = 0
    max_active = 0
    split = {True: 0, False: 0}  # solves decided by the axes' own QPs, and by the coupled one
    for _ in range(25):
        p, period = instance(rng, tight, diagonal_R)
        p0 = rng.uniform(-0.3, 0.3, 3) * np.asarray(p.constraints.position_upper)
        v0 = rng.uniform(-0.3, 0.3, 3) * np.asarray(p.constraints.velocity_upper)
        f = rng.uniform(-80, 80, 3)
        ref = rng.uniform(-0.05, 0.05, 3)
        reference_plan = None
        for backend in BACKENDS:
            p.solver.backend = backend
            ctrl = mpic.Mpic(p, period)
            ctrl.reset(p0, v0)
            out = ctrl.step(f, ref)
            if out.status == mpic.Status.solved_unconstrained:
                break  # nothing binds: the IC solution, checked elsewhere
            assert out.status == mpic.Status.solved, (backend, out.status)
            if reference_plan is None:
                x = osqp_solve(np.asarray(ctrl.hessian), np.asarray(ctrl.gradient),
                               np.asarray(ctrl.constraint_matrix), np.asarray(ctrl.constraint_lower),
                               np.asarray(ctrl.constraint_upper))
                reference_plan = np.cumsum(x.reshape(-1, 3), axis=0)  # absolute inputs u_k (u_-1 = 0)
            plan = np.asarray(out.planned_a).T
            np.testing.assert_allclose(plan, reference_plan, atol=1e-6 * (1 + np.abs(reference_plan).max()),
                                       rtol=0, err_msg=str(backend))
            max_active = max(max_active, out.info.active_constraints)
            split[out.info.split_axes] += 1
            checked += 1
    assert checked >= 30
    if diagonal_R:  # both paths: the half-space couples the axes and binds on some instances
        assert split[True] > 0 and split[False] > 0, split
    else:
        assert split[True] == 0
    if tight:
        assert max_active >= 5


@pytest.mark.parametrize("tight", [False, True], ids=["some_active", "many_active"])
def test_interior_point_matches_osqp(rng, tight):
    """The split axes' structured interior point (solver.interior_point_horizon = 1) against OSQP on random
    diagonal-R instances: the command's input u0 to 1e-6 relative (the issue's criterion: interior iterates end
    within sqrt(gap) of a degenerate face, so the far plan is compared looser), every bound held to 1e-9."""
    checked = interior = by_dual = 0
    for _ in range(40):
        p, period = instance(rng, tight, diagonal_R=True)
        p.solver.backend = mpic.QpBackend.dual
        p.solver.interior_point_horizon = 1
        p0 = rng.uniform(-0.3, 0.3, 3) * np.asarray(p.constraints.position_upper)
        v0 = rng.uniform(-0.3, 0.3, 3) * np.asarray(p.constraints.velocity_upper)
        f, ref = rng.uniform(-80, 80, 3), rng.uniform(-0.05, 0.05, 3)
        ctrl = mpic.Mpic(p, period)
        ctrl.reset(p0, v0)
        out = ctrl.step(f, ref)
        if out.status == mpic.Status.solved_unconstrained:
            continue
        assert out.status == mpic.Status.solved, out.status
        x = osqp_solve(np.asarray(ctrl.hessian), np.asarray(ctrl.gradient), np.asarray(ctrl.constraint_matrix),
                       np.asarray(ctrl.constraint_lower), np.asarray(ctrl.constraint_upper), required=False)
        if x is None:  # OSQP did not converge: the dual active set (KKT-exact, checked against OSQP above) instead
            p.solver.interior_point_horizon = 0
            exact = mpic.Mpic(p, period)
            exact.reset(p0, v0)
            reference_plan = np.asarray(exact.step(f, ref).planned_a).T
            by_dual += 1
        else:
            reference_plan = np.cumsum(x.reshape(-1, 3), axis=0)
        plan = np.asarray(out.planned_a).T
        np.testing.assert_allclose(plan[0], reference_plan[0], atol=1e-6 * (1 + np.abs(reference_plan[0]).max()),
                                   rtol=0)
        np.testing.assert_allclose(plan, reference_plan, atol=1e-4 * (1 + np.abs(reference_plan).max()), rtol=0)
        assert out.info.plan_excess <= 1e-9
        interior += out.info.interior_point_axes > 0
        checked += 1
    assert checked >= 20
    assert by_dual <= 3, by_dual  # OSQP is the reference on nearly every instance
    assert interior >= 10  # the rest: the half-space broken by the axes' plan, the coupled QP decided


@pytest.mark.parametrize("backend", [mpic.QpBackend.dual, mpic.QpBackend.qpoases])
def test_an_update_over_its_budget_says_so(rng, backend):
    """SolverInfo.over_time: an update longer than solver.time_budget_us says so (0.01 µs: every update is longer,
    and its command still meets every bound); without a budget, never."""
    for budget in (0.01, np.inf):
        p, period = instance(rng, tight=True, diagonal_R=True)
        p.solver.backend = backend
        p.solver.time_budget_us = budget
        ctrl = mpic.Mpic(p, period)
        ctrl.reset(np.zeros(3))
        for _ in range(20):
            out = ctrl.step(rng.uniform(-80, 80, 3), rng.uniform(-0.05, 0.05, 3))
            assert out.info.over_time == (out.info.solve_time_us > budget)
            assert out.info.over_time == np.isfinite(budget)
            assert out.info.command_excess <= 1e-9
