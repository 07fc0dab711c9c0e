"""The solvers' contract, checked against an independent solver (quadprog, tests/python/qp_reference.py) on random
problems whose limits may contradict each other: the optimum where the hard problem is feasible, else the
least-excess command (the soft problem's optimum), within 1e-9 m and 1e-9 m/s, with the default settings."""

import mpic
import numpy as np
import pytest
from qp_reference import agrees, first_update, instance, step

BACKENDS = [mpic.QpBackend.dual, mpic.QpBackend.qpoases, mpic.QpBackend.eiquadprog]
TOL = 1e-9  # [m, m/s]


def fresh_rerun(p, Ts, start, f, ref, limits):
    """An Mpic (dual, no bound) that ran the first update, for its soft problem's matrices and bounds (filled before
    the soft solve: the same whatever the backend and however far the solve got)."""
    def rerun():
        import copy
        q = copy.deepcopy(p)
        q.solver.max_iterations, q.solver.work_rate = 10**7, np.inf
        return first_update((q, Ts, *start, f, ref, limits), mpic.QpBackend.dual)[0]
    return rerun


@pytest.mark.parametrize("backend", BACKENDS, ids=str)
def test_every_backend_keeps_the_contract_on_random_instances(backend):
    """Np 3–25, periods 1–10 ms, every discretisation, crossed bounds, half-spaces across the box, starts outside.
    Each update's command is the reference's, or, where the work bound (solver.work_rate, default) ran out, the
    fallback with status max_iterations, and the next update goes on from where that solve stopped: every instance
    reaches the reference within 8 updates, and at most 1 in 8 needs more than one."""
    rng = np.random.default_rng(36)
    infeasible = checked = later = 0
    for _ in range(60):
        p, Ts, p0, v0, f, ref, limits = instance(rng)
        p.solver.backend = backend
        ctrl = mpic.Mpic(p, Ts)
        ctrl.reset(p0, v0)
        a_prev = np.zeros(3)
        for cycle in range(8):
            out = step(ctrl, f, ref, limits)
            if out.status == mpic.Status.solved_unconstrained:
                break
            ok, feasible, error = agrees(ctrl, out, Ts, a_prev, TOL,
                                         fresh_rerun(p, Ts, (p0, v0), f, ref, limits) if cycle == 0 else None)
            a_prev = np.array(out.command.a)
            infeasible += not feasible and cycle == 0
            if ok:
                assert out.status == (mpic.Status.solved if feasible else mpic.Status.solved_soft) or (
                    feasible and out.status == mpic.Status.solved_soft), out.status
                checked += 1
                later += cycle > 0
                break
            assert out.status == mpic.Status.max_iterations, (
                f"{out.status}, command {error:.2e} off the reference, Np {p.Np}, Ts {Ts}")
        else:
            pytest.fail(f"the reference not reached in 8 updates (Np {p.Np}, Ts {Ts})")
    assert infeasible >= 25, infeasible  # the case at issue: most instances are infeasible
    assert checked >= 45, checked
    assert later <= checked // 8, later


def test_a_soft_solve_cut_short_goes_on_where_it_stopped():
    """A soft problem that needs more active-set changes than max_iterations: the update falls back (status
    max_iterations, the acceleration limit kept) and the next one goes on from the working set it left, not from
    the start: the reference is reached after a few updates, never by starting over. The dual active set's soft
    solve (solver.soft_interior_point off: the interior point's iterations are few and cut solves start again)."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        p, Ts, p0, v0, f, ref, limits = instance(rng)
        p.solver.soft_interior_point = False
        if not np.isfinite(p.constraints.acceleration_limit):
            continue
        probe = mpic.Mpic(p, Ts)
        probe.reset(p0, v0)
        if step(probe, f, ref, limits).info.iterations > 300:
            break
    else:
        pytest.fail("no instance needing over 300 changes")
    p.solver.max_iterations = 100
    ctrl = mpic.Mpic(p, Ts)
    ctrl.reset(p0, v0)
    statuses = []
    a_prev = np.zeros(3)
    for _ in range(30):
        before = a_prev
        out = step(ctrl, f, ref, limits)
        a_prev = np.array(out.command.a)
        statuses.append(out.status)
        assert np.linalg.norm(out.command.a) <= p.constraints.acceleration_limit * (1 + 1e-9)
        if out.status != mpic.Status.max_iterations:
            break
    assert statuses[0] == mpic.Status.max_iterations
    assert statuses[-1] == mpic.Status.solved_soft, statuses
    ok, feasible, _ = agrees(ctrl, out, Ts, before, TOL)
    assert ok and not feasible


def test_eiquadprog_soft_command_within_tolerance_at_short_horizons_and_long_periods():
    """Np = 3, Ts = 10 ms, where eiquadprog's own soft solve had left a velocity bound 1.3e-9 m/s behind: the soft
    problem is the dual's for every backend, and its command the reference's."""
    rng = np.random.default_rng(3)
    soft = 0
    for _ in range(40):
        problem = instance(rng, Np=(3, 3), period=(0.01, 0.01))
        ctrl, out = first_update(problem, mpic.QpBackend.eiquadprog)
        Ts = problem[1]
        if out.status == mpic.Status.solved_unconstrained:
            continue
        ok, feasible, error = agrees(ctrl, out, Ts)
        assert ok, (out.status, error)
        soft += not feasible
    assert soft >= 15, soft


def test_there_is_no_proxqp_backend():
    """ProxQP was removed (docs/solvers.md: it could not tell an infeasible problem in bounded time): a
    configuration naming it is refused with the backends there are."""
    assert "proxqp" not in mpic.QpBackend.__members__
    with pytest.raises(mpic.MpicError, match=r"solver\.backend = 'proxqp': must be one of qpoases, eiquadprog, dual "
                       r"\(the ProxQP backend was removed: .*docs/solvers\.md\)"):
        mpic.parameters_from_dict({"solver": {"backend": "proxqp"}})
    with pytest.raises(mpic.MpicError, match=r"solver\.tolerance: unknown field; ProxQP's tolerance, removed"):
        mpic.parameters_from_dict({"solver": {"tolerance": 1e-9}})
