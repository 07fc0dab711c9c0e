"""Random MPIC problems whose limits may contradict each other, and an independent reference for them: quadprog
(Goldfarb and Idnani's dual method, its own Fortran implementation) on the condensed QP the MPIC exposes, the hard one
where it is feasible and the soft one where not. Used by tests/python/test_qp_contract.py and
benchmarks/bench_qp.py --infeasible."""

from __future__ import annotations

import mpic
import numpy as np
import quadprog

DISCRETIZATIONS = [mpic.Discretization.zoh, mpic.Discretization.forward_euler,
                   mpic.Discretization.semi_implicit_euler]


def instance(rng: np.random.Generator, Np: tuple[int, int] = (3, 25), period: tuple[float, float] = (0.001, 0.010)):
    """(params, period, p0, v0, f_ext, reference, limits): Np and the period drawn from the ranges; box bounds of
    1–30 mm and 0.3–30 mm/s; half of them with a half-space across the box (it may exclude all of it), half with the
    default speed and acceleration limits; a start up to 3× outside the box and up to 10× beyond the velocity
    bounds; a quarter with this cycle's position bounds crossed on one axis (lower above upper)."""
    p = mpic.MpicParameters()
    p.Np = int(rng.integers(Np[0], Np[1] + 1))
    p.impedance.M = rng.uniform(1.0, 10.0, 3)
    p.impedance.K = rng.uniform(10.0, 1000.0, 3)
    p.impedance.D = rng.uniform(5.0, 150.0, 3)
    Ts = float(rng.uniform(*period))
    p.impedance.discretization = DISCRETIZATIONS[int(rng.integers(3))]
    if rng.random() < 0.5:
        p.R = np.diag(rng.uniform(0.2, 5.0, 3))
    else:
        a = rng.normal(size=(3, 3))
        p.R = a @ a.T + 0.5 * np.eye(3)
    p.residual_decay = float(rng.uniform(0.8, 1.0))
    w = 10 ** rng.uniform(-3, -1.5)
    p.constraints.position_upper = rng.uniform(0.5, 1.0, 3) * w
    p.constraints.position_lower = -rng.uniform(0.5, 1.0, 3) * w
    vw = 10 ** rng.uniform(-3.5, -1.5)
    p.constraints.velocity_upper = rng.uniform(0.5, 1.0, 3) * vw
    p.constraints.velocity_lower = -rng.uniform(0.5, 1.0, 3) * vw
    if rng.random() < 0.5:
        n = rng.normal(size=3)
        p.constraints.halfspaces = [mpic.HalfSpace(n, float(rng.uniform(-2, 0.5) * w * np.linalg.norm(n)))]
    if rng.random() < 0.5:
        p.constraints.speed_limit = np.inf
        p.constraints.acceleration_limit = np.inf
    limits = mpic.ConstraintValues()
    if rng.random() < 0.25:  # this cycle's bounds crossed on one axis
        limits.assign(p.constraints)
        axis = int(rng.integers(3))
        lo = np.array(limits.position_lower)
        lo[axis, 0] = float(np.asarray(p.constraints.position_upper)[axis] + rng.uniform(0.1, 1.0) * w)
        limits.position_lower = lo
    p0 = rng.uniform(-1, 1, 3) * w * rng.choice([0.5, 1.5, 3.0])
    v0 = rng.uniform(-1, 1, 3) * vw * rng.choice([0.5, 2.0, 10.0])
    return p, Ts, p0, v0, rng.uniform(-80, 80, 3), rng.uniform(-3, 3, 3) * w, limits


def solve_qp(H, g, A, lo, hi, var_lo=None, var_hi=None):
    """quadprog on min ½ xᵀ H x + gᵀ x s.t. lo <= A x <= hi (and var_lo <= x <= var_hi); None if infeasible."""
    H, g, A, lo, hi = (np.asarray(v, dtype=float) for v in (H, g, A, lo, hi))
    if var_lo is not None:
        n = H.shape[0]
        A = np.vstack([np.eye(n), A])
        lo, hi = np.concatenate([var_lo, lo]), np.concatenate([var_hi, hi])
    up, low = np.isfinite(hi) & (np.abs(hi) < 1e19), np.isfinite(lo) & (np.abs(lo) < 1e19)
    C = np.vstack([-A[up], A[low]]).T
    b = np.concatenate([-hi[up], lo[low]])
    try:
        return quadprog.solve_qp(np.ascontiguousarray(H), -g, np.ascontiguousarray(C), b)[0]
    except ValueError:  # "constraints are inconsistent, no solution"
        return None


def _solved_problem(ctrl: mpic.Mpic, out: mpic.MpicOutput, rerun=None):
    """(feasible, problem, x): the problem `ctrl`'s last update solved as solve_qp's arguments (H, g, A, lo, hi,
    var_lo, var_hi) and quadprog's solution of it. The hard problem where it is feasible; else the soft one `ctrl`
    solved (its matrices and bounds depend on the start and the inputs alone), or, where `ctrl` did not try it, that
    of `rerun()`: an Mpic that ran the same update."""
    hard = tuple(np.asarray(v) for v in (ctrl.hessian, ctrl.gradient, ctrl.constraint_matrix, ctrl.constraint_lower,
                                         ctrl.constraint_upper)) + (None, None)
    x = solve_qp(*hard)
    if x is not None:
        return True, hard, x
    soft = ctrl if out.info.used_soft or rerun is None else rerun()
    problem = tuple(np.asarray(v) for v in (soft.soft_hessian, soft.soft_gradient, soft.soft_constraint_matrix,
                                            soft.soft_constraint_lower, soft.soft_constraint_upper, soft.soft_lower,
                                            soft.soft_upper))
    x = solve_qp(*problem)
    assert x is not None, "the soft problem is always feasible"
    return False, problem, x


def reference_input(ctrl: mpic.Mpic, out: mpic.MpicOutput, rerun=None, a_prev=None):
    """The reference's u_0 = a_prev + Δu_0 for the problem `ctrl`'s last update solved (a_prev: the input the update
    started from, u_-1), and whether the hard problem was feasible (_solved_problem)."""
    feasible, _, x = _solved_problem(ctrl, out, rerun)
    return (np.zeros(3) if a_prev is None else np.asarray(a_prev)) + x[:3], feasible


def first_update(problem, backend: mpic.QpBackend):
    """(ctrl, out): a fresh Mpic of `problem` (an instance()) on `backend`, reset to its start, after one update."""
    p, Ts, p0, v0, f, ref, limits = problem
    p.solver.backend = backend
    ctrl = mpic.Mpic(p, Ts)
    ctrl.reset(p0, v0)
    return ctrl, step(ctrl, f, ref, limits)


def step(ctrl: mpic.Mpic, f, ref, limits) -> mpic.MpicOutput:
    inp, out = ctrl.make_input(), ctrl.make_output()
    inp.f_ext = f
    inp.hold_reference(ref, np.zeros(3), np.zeros(3))
    inp.limits = limits
    ctrl.update(inp, out)
    return out


def agrees(ctrl: mpic.Mpic, out: mpic.MpicOutput, Ts: float, a_prev=None, tol: float = 1e-9, rerun=None):
    """(agrees, feasible, error): whether the update's command is the reference's, within `tol` in p_1 and v_1
    (Ts |u_0 − u_0,ref|, which bounds both), or, where it is not, whether its plan is the better solution of the same
    problem: every row within `tol` and an objective no higher than the reference's (the optimum is unique; quadprog's
    own rounding leaves it up to 1e-7 relative above it on the ill-conditioned soft problems). `feasible`: the hard
    problem's; `error`: Ts |u_0 − u_0,ref|."""
    a_prev = np.zeros(3) if a_prev is None else np.asarray(a_prev)
    feasible, (H, g, A, lo, hi, _, _), ref = _solved_problem(ctrl, out, rerun)
    error = Ts * float(np.abs(np.asarray(out.planned_a)[:, 0] - (a_prev + ref[:3])).max())
    if error <= tol:
        return True, feasible, error
    u = np.asarray(out.planned_a).T
    du = np.diff(np.vstack([a_prev, u]), axis=0).ravel()
    z = du
    if not feasible:
        n = du.size
        Ad = A[:, :n] @ du
        s = np.zeros(H.shape[0] - n)
        for j in range(s.size):  # the least slack that meets its rows: the best for this Δu
            for r in np.nonzero(A[:, n + j])[0]:
                c = A[r, n + j]
                need = (lo[r] - Ad[r]) / c if c > 0 else (Ad[r] - hi[r]) / -c
                s[j] = max(s[j], need if np.isfinite(need) else 0.0)
        z = np.concatenate([du, s])
    v = A @ z
    violation = float(np.max(np.concatenate([np.where(np.isfinite(lo), lo - v, -np.inf),
                                             np.where(np.isfinite(hi), v - hi, -np.inf)])))
    cost = 0.5 * z @ H @ z + g @ z
    ref_cost = 0.5 * ref @ H @ ref + g @ ref
    return bool(violation <= tol and cost <= ref_cost), feasible, error
