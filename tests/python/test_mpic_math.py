"""Properties of the MPIC that must hold: it is IC when nothing binds, bounds hold on the command."""

import math

import mpic
import numpy as np
import pytest

BACKENDS = [mpic.QpBackend.qpoases, mpic.QpBackend.eiquadprog, mpic.QpBackend.dual]
DISCS = [mpic.Discretization.zoh, mpic.Discretization.forward_euler, mpic.Discretization.semi_implicit_euler]


def random_impedance(rng, p):
    p.impedance.M = rng.uniform(1.0, 10.0, 3)
    p.impedance.K = rng.uniform(10.0, 2000.0, 3)
    p.impedance.D = rng.uniform(5.0, 200.0, 3)
    period = float(rng.choice([0.001, 0.002, 0.01]))
    p.Np = int(rng.integers(1, 25))
    a = rng.normal(size=(3, 3))
    p.R = a @ a.T + 0.1 * np.eye(3)
    return period


def random_input(rng, ctrl):
    inp = ctrl.make_input()
    n = ctrl.horizon
    inp.p_d = rng.uniform(-0.1, 0.1, (3, n))
    inp.v_d = rng.uniform(-0.05, 0.05, (3, n))
    inp.a_d = rng.uniform(-0.5, 0.5, (3, n))
    inp.f_ext = rng.uniform(-30, 30, 3)
    return inp


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("disc", DISCS)
def test_unconstrained_mpic_equals_ic(rng, backend, disc):
    for _ in range(5):
        p = mpic.MpicParameters()
        period = random_impedance(rng, p)
        p.impedance.discretization = disc
        p.solver.backend = backend
        p.solver.skip_when_inactive = False
        p.constraints.velocity_upper = [1e3, 1e3, 1e3]  # present, never active: the QP is solved
        p.constraints.speed_limit = math.inf  # random references: no norm limit may bind either
        p.constraints.acceleration_limit = math.inf
        ctrl = mpic.Mpic(p, period)
        ic = mpic.ImpedanceController(p.impedance, period)
        p0, v0 = rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.05, 0.05, 3)
        ctrl.reset(p0, v0)
        ic.reset(p0, v0)
        out = ctrl.make_output()
        for _ in range(50):
            inp = random_input(rng, ctrl)
            ctrl.update(inp, out)
            _, c = ic.update(inp.f_ext, inp.p_d[:, 0], inp.v_d[:, 0], inp.a_d[:, 0])
            assert out.status == mpic.Status.solved
            np.testing.assert_allclose(out.command.p, c.p, atol=1e-9, rtol=0)
            np.testing.assert_allclose(out.command.v, c.v, atol=1e-9, rtol=0)
            np.testing.assert_allclose(out.command.a, c.a, atol=1e-9, rtol=0)


@pytest.mark.parametrize("disc", DISCS)
def test_residual_map_and_hessian(rng, disc):
    # The update computes g = Tᵀ R̄ r0, the IC plan T⁻¹ and the plan's residual T Δu + r0 by recursions over the
    # horizon, not from the matrices: they must agree with the dense T it also builds.
    for _ in range(4):
        p = mpic.MpicParameters()
        period = random_impedance(rng, p)
        p.impedance.discretization = disc
        p.residual_decay = float(rng.uniform(0.7, 1.0))
        p.constraints.position_upper = [0.002, np.inf, np.inf]  # binds now and then: plans that are not IC
        ctrl = mpic.Mpic(p, period)
        a_prev = rng.normal(size=3)
        ctrl.reset(rng.normal(size=3) * 0.001, rng.normal(size=3) * 0.01, a_prev)
        out = ctrl.make_output()
        for _ in range(3):
            ctrl.update(random_input(rng, ctrl), out)
            T, H = np.asarray(ctrl.residual_matrix), np.asarray(ctrl.hessian)
            Rbar = np.kron(np.diag(p.residual_decay ** np.arange(p.Np)), np.asarray(p.R))
            np.testing.assert_allclose(H, T.T @ Rbar @ T, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(np.diag(T), 1.0)  # identity diagonal blocks: H is positive definite
            assert np.allclose(np.triu(T, 1), 0.0)
            r0 = np.asarray(ctrl.residual_offset)
            g = T.T @ Rbar @ r0
            np.testing.assert_allclose(ctrl.gradient, g, rtol=1e-12, atol=1e-12 * np.abs(g).max())
            u = np.column_stack([a_prev, np.asarray(out.planned_a)])
            du = np.diff(u, axis=1).T.reshape(-1)  # Δu_k = u_k − u_{k−1}, step-major like the QP
            r = T @ du + r0
            assert out.info.residual_norm == pytest.approx(np.linalg.norm(r), rel=1e-10, abs=1e-12)
            if out.status == mpic.Status.solved_unconstrained:  # IC: T Δu = −r0 exactly
                assert np.abs(r).max() <= 1e-9 * max(1.0, np.abs(r0).max())
            a_prev = np.array(out.command.a)  # a copy: the output is rewritten in place by the next update


def bounds_of(p):
    c = p.constraints
    return (np.asarray(c.position_lower), np.asarray(c.position_upper),
            np.asarray(c.velocity_lower), np.asarray(c.velocity_upper))


def excess(p, pos, vel):
    pl, pu, vl, vu = bounds_of(p)
    e = max(np.max(pos - pu), np.max(pl - pos), np.max(vel - vu), np.max(vl - vel), 0.0)
    for h in p.constraints.halfspaces:
        e = max(e, (np.dot(h.n, pos) - h.d) / np.linalg.norm(h.n))
    return e


@pytest.mark.parametrize("backend", list(mpic.QpBackend.__members__.values()))
def test_closed_loop_push_into_bounds_respects_every_bound(rng, backend):
    for trial in range(4):
        p = mpic.MpicParameters()
        p.impedance.M = rng.uniform(2.0, 8.0, 3)
        p.impedance.K = rng.uniform(50.0, 800.0, 3)
        p.impedance.D = 2.0 * np.sqrt(p.impedance.M * p.impedance.K) * rng.uniform(0.5, 1.5, 3)
        p.Np = int(rng.integers(3, 20))
        p.impedance.discretization = DISCS[trial % 2]
        p.solver.backend = backend
        lim = rng.uniform(0.002, 0.02, 3)
        p.constraints.position_upper = lim
        p.constraints.position_lower = -lim
        vlim = rng.uniform(0.003, 0.05, 3)
        p.constraints.velocity_upper = vlim
        p.constraints.velocity_lower = -vlim
        p.constraints.halfspaces = [mpic.HalfSpace(rng.normal(size=3), float(rng.uniform(0.002, 0.01)))]
        ctrl = mpic.Mpic(p)
        ctrl.reset(np.zeros(3))
        inp, out = ctrl.make_input(), ctrl.make_output()
        inp.hold_reference(np.zeros(3), np.zeros(3), np.zeros(3))
        force = rng.uniform(-40, 40, 3)
        active = 0
        for k in range(int(3.0 / ctrl.period)):
            inp.f_ext = force if k * ctrl.period < 2.0 else -force
            ctrl.update(inp, out)
            assert out.status in (mpic.Status.solved, mpic.Status.solved_unconstrained), out.status
            assert excess(p, np.asarray(out.command.p), np.asarray(out.command.v)) <= 1e-9
            assert out.info.command_excess <= 1e-9
            active += out.status == mpic.Status.solved
        assert active > 50


def test_push_into_bound_is_held_at_bound_and_ic_crosses():
    p = mpic.MpicParameters()
    p.constraints.position_upper = [0.01, np.inf, np.inf]
    ctrl, ic = mpic.Mpic(p), mpic.ImpedanceController(p.impedance)
    ctrl.reset(np.zeros(3))
    ic.reset(np.zeros(3))
    for _ in range(2000):
        out = ctrl.step([20.0, 0, 0], np.zeros(3))
        _, c = ic.update(np.array([20.0, 0, 0]), np.zeros(3))
    # Pushed for 4 s the command is held on the bound, never beyond it, and at rest.
    assert 0.01 - 1e-6 < out.command.p[0] <= 0.01 + 1e-9
    assert abs(out.command.v[0]) < 1e-6
    assert c.p[0] == pytest.approx(20.0 / 500.0, abs=1e-6)  # IC settles at f/K, 3 cm beyond
    # With every step's residual weighed alike (the paper's cost) the command rests inside instead: at the
    # bound every predicted residual (K p - f)/M is non-zero, and a plan that backs off to accelerate into the
    # push lowers the horizon cost (0.13 mm here); residual_decay < 1 removes that running start.
    p.residual_decay = 1.0
    ctrl = mpic.Mpic(p)
    ctrl.reset(np.zeros(3))
    for _ in range(2000):
        out = ctrl.step([20.0, 0, 0], np.zeros(3))
    assert 0.01 - 5e-4 < out.command.p[0] < 0.01 - 5e-5


@pytest.mark.parametrize("backend", BACKENDS)
def test_soft_constraints_give_least_excess_and_report_it(backend):
    # Command starts 5 mm beyond p_x <= 0 with |v_x| <= 1 mm/s: no plan can be feasible.
    p = mpic.MpicParameters()
    p.solver.backend = backend
    p.constraints.position_upper = [0.0, np.inf, np.inf]
    p.constraints.velocity_lower = [-0.001, -np.inf, -np.inf]
    p.constraints.velocity_upper = [0.001, np.inf, np.inf]
    ctrl = mpic.Mpic(p)
    ctrl.reset([0.005, 0, 0])
    Ts = ctrl.period
    x = 0.005
    for k in range(200):
        out = ctrl.step([30.0, 0, 0], [0.005, 0, 0])
        assert out.status == mpic.Status.solved_soft
        # Least excess the model allows: leave at the velocity limit (ZOH from rest: half a step).
        x = x - (0.5 * Ts * 0.001 if k == 0 else Ts * 0.001)
        assert out.command.p[0] == pytest.approx(x, abs=1e-9)
        assert out.command.v[0] == pytest.approx(-0.001, abs=1e-9)
        assert out.info.command_excess == pytest.approx(x, abs=1e-9)
        assert out.info.used_soft


def test_hard_only_infeasible_falls_back_to_a_defined_command():
    p = mpic.MpicParameters()
    p.solver.soft_constraints = False
    p.constraints.position_upper = [0.0, np.inf, np.inf]
    p.constraints.velocity_lower = [-0.001, -np.inf, -np.inf]
    ctrl = mpic.Mpic(p)
    ctrl.reset([0.005, 0, 0], [0.0005, 0, 0])
    out = ctrl.step([30.0, 0, 0], [0.005, 0, 0])
    assert out.status == mpic.Status.infeasible
    assert np.all(np.isfinite(out.command.p)) and np.all(np.isfinite(out.command.v))
    assert out.command.v[0] == pytest.approx(0.0, abs=1e-12)  # no previous plan: the command stops


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e300])
def test_hostile_inputs(bad):
    p = mpic.MpicParameters()
    p.constraints.position_upper = [0.01, 0.01, 0.01]
    ctrl = mpic.Mpic(p)
    ctrl.reset(np.zeros(3))
    for k in range(100):
        f = np.array([bad if k % 3 == 0 else 20.0, 20.0, 20.0])
        out = ctrl.step(f, np.zeros(3))
        assert np.all(np.isfinite(out.command.p)) and np.all(np.isfinite(out.command.a))
        assert np.all(np.asarray(out.command.p) <= 0.01 + 1e-9)
        if k % 3 == 0:
            assert out.status == mpic.Status.invalid_input


def test_reference_shapes():
    ctrl = mpic.Mpic(mpic.MpicParameters())
    ctrl.reset(np.zeros(3))
    ctrl.step(np.zeros(3), np.zeros((10, 3)))
    with pytest.raises(mpic.MpicError, match=r"p_d = array of shape \(4, 3\).*\(10, 3\)"):
        ctrl.step(np.zeros(3), np.zeros((4, 3)))
