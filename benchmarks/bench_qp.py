"""The MPIC's solve against general QP solvers on the same captured problems, horizon by horizon.

    make bench-qp     (or: python benchmarks/bench_qp.py [--scale 1.0])

One stream of problems (period 2 ms; a reference circling ±3 cm / ±2 cm pulled past box bounds |p_x|, |p_y| <= 0.01
m and a speed cap |v_x| <= 0.005 m/s, |v_y| <= 0.05 m/s, the default speed (0.25 m/s) and acceleration (10 m/s²)
limits as inscribed polytopes; a 30 N push switching sign every ~6 s plus 10 N on y) drives an Mpic per backend.
Times are each solver's own: SolverInfo.solve_time_us for the MPIC (the whole update: linear terms, solve, plan, no
Python), the solvers' internal times for OSQP (warm, eps 1e-6), DAQP (cold: its setup and its solve, what a cold
call costs, 19 + 3 µs at Np = 10, the issue's 21; its solve alone next to it, as if a loop kept the setup of the
same H and A) and ProxQP dense (warm), on the condensed QPs the qpOASES MPIC solved (status solved), captured from
it. Printed: median / p99 / p99.9 / max in µs, and the medians of qpOASES and of the peers as ratios to the median
of the dual MPIC (the project's own backend, the baseline of every ratio), all measured in the same run. "dual
coupled" is the same backend with solver.split_axes off (one QP over the three axes); "active set only" sets
solver.interior_point_horizon to 0, "interior point first" sets it to 1 and solver.interior_point_after to 0 (the
interior point on every axis, every cycle: the default before the dual first and the hold; by default the interior
point is used from Np = 50 on, after the dual's first changes below Np = 150); their ratios are medians to the
default dual's. With --budget-us the dual and qpOASES MPICs also run with that time budget, less
--budget-margin-us kept back for the machine's interruptions ("over": cycles with status over_budget; "late":
cycles whose update took longer than the budget). Cycles: the default dual, the dual
with the budget and the interior point first run the issue's 4000 at every horizon; the others (slow at long
horizons), and the qpOASES run the peers' problems are captured from, the first CYCLES[Np]; every ratio is to the
default dual's median over the same first cycles. "dual, least of N": per cycle the least of N runs of the default
dual on the same stream (the same work each time; the machine's interruptions mostly removed). Then the recorded HRI
run (rectangle_hri): every MPIC backend's update time on the cycles it solved a QP in, and the peers on QPs captured
from the controller's MPIC in that run. Last, the whole Controller.update (sensor path, MPIC, joint map, ADRC) on
the same run, per backend, with plain impedance control's (the same path without the MPIC) as the baseline.
"""

from __future__ import annotations

import argparse
import platform

import mpic
import numpy as np
from bench_mpic import stream_bounds, stream_input  # the stream, defined once (run from benchmarks/)

FULL_CYCLES = 4000  # the stream: the default dual, with the budget and with the interior point first
CYCLES = {10: 4000, 25: 2000, 50: 1000, 100: 300, 200: 120}  # the others (slow at long horizons); --scale multiplies
SLOW_CYCLES = {10: 4000, 25: 1000, 50: 200, 100: 40, 200: 15}  # the eiquadprog MPIC (dense, cubic)
PEER_PROBLEMS = {10: 300, 25: 150, 50: 60, 100: 20, 200: 8}  # captured problems given to the peers


NORM_LIMITS = True  # the default speed and acceleration limits; --no-norm-limits: the stream as first measured
SPEED_LIMIT = None  # --speed-limit: a speed limit of the stream's own [m/s] (below 0.05 it binds: coupled cycles)


BUDGET_MARGIN_US = 25.0  # solver.time_budget_margin_us of the budgeted runs (--budget-margin-us)


def stream_parameters(Np: int, backend: mpic.QpBackend, budget_us: float = np.inf,
                      split: bool = True, interior_point: int | None = None) -> mpic.MpicParameters:
    p = mpic.MpicParameters()
    p.solver.split_axes = split
    if interior_point is not None:  # solver.interior_point_horizon: 1 = the interior point first, 0 = never
        p.solver.interior_point_horizon = interior_point
        if interior_point == 1:
            p.solver.interior_point_after = 0  # first on every axis, every cycle
    if not NORM_LIMITS:
        p.constraints.speed_limit = p.constraints.acceleration_limit = np.inf
    if SPEED_LIMIT is not None:
        p.constraints.speed_limit = SPEED_LIMIT
    p.Np = Np
    p.solver.backend = backend
    p.solver.work_rate = np.inf  # the solves' whole cost is what is measured (the work bound would cut Np >= 100)
    p.solver.time_budget_us = budget_us
    if np.isfinite(budget_us):
        p.solver.time_budget_margin_us = BUDGET_MARGIN_US
    stream_bounds(p.constraints)
    return p


def run_stream(Np: int, backend: mpic.QpBackend, cycles: int, capture: int = 0, budget_us: float = np.inf,
               split: bool = True, interior_point: int | None = None):
    """(update times [µs], statuses, captured QPs) of one Mpic on the stream."""
    ctrl = mpic.Mpic(stream_parameters(Np, backend, budget_us, split, interior_point), period=0.002)
    ctrl.reset(np.zeros(3))
    inp, out = ctrl.make_input(), ctrl.make_output()
    times, statuses, qps = np.empty(cycles), [], []
    H = A = None
    stride = max(1, cycles // capture) if capture else 0
    for k in range(cycles):
        stream_input(inp, k * ctrl.period)
        ctrl.update(inp, out)
        times[k] = out.info.solve_time_us
        statuses.append(out.status)
        if capture and out.status == mpic.Status.solved and k % stride == 0 and len(qps) < capture:
            if H is None:
                H, A = np.array(ctrl.hessian), np.array(ctrl.constraint_matrix)
            qps.append((np.array(ctrl.gradient), np.array(ctrl.constraint_lower), np.array(ctrl.constraint_upper),
                        np.array(out.planned_a)))
    return times, statuses, (H, A, qps)


def osqp_times(H, A, qps) -> np.ndarray:
    import osqp
    import scipy.sparse as sp

    solver = osqp.OSQP()
    g, lo, hi, _ = qps[0]
    solver.setup(sp.csc_matrix(np.triu(H)), g, sp.csc_matrix(A), np.maximum(lo, -1e20), np.minimum(hi, 1e20),
                 eps_abs=1e-6, eps_rel=1e-6, verbose=False, polishing=True, warm_starting=True, max_iter=4000)
    out, unsolved = [], 0
    for g, lo, hi, _ in qps:
        solver.update(q=g, l=np.maximum(lo, -1e20), u=np.minimum(hi, 1e20))
        res = solver.solve()
        unsolved += res.info.status_val not in (1, 2)  # solved, solved inaccurate
        out.append(res.info.solve_time * 1e6)
    osqp_times.unsolved = unsolved
    return np.array(out)


def daqp_times(H, A, qps) -> np.ndarray:
    """DAQP cold: its own setup (H's factorization, the constraints' transform) and solve, per problem, as a cold
    call does them; the solve alone (a loop that kept the setup of the same H and A) in daqp_times.solve_only."""
    import daqp

    out, solve_only = [], []
    sense = np.zeros(A.shape[0], dtype=np.int32)
    for g, lo, hi, _ in qps:
        _, _, flag, info = daqp.solve(H, g, A, np.minimum(hi, 1e30), np.maximum(lo, -1e30), sense)
        out.append((info["setup_time"] + info["solve_time"]) * 1e6 if flag >= 1 else np.nan)
        solve_only.append(info["solve_time"] * 1e6 if flag >= 1 else np.nan)
    daqp_times.solve_only = np.array(solve_only)
    return np.array(out)


def proxqp_times(H, A, qps) -> np.ndarray:
    import proxsuite

    n, m = H.shape[0], A.shape[0]
    qp = proxsuite.proxqp.dense.QP(n, 0, m)
    g, lo, hi, _ = qps[0]
    qp.settings.eps_abs, qp.settings.verbose, qp.settings.compute_timings = 1e-9, False, True
    qp.init(H, g, None, None, A, np.maximum(lo, -1e20), np.minimum(hi, 1e20))
    out = []
    for i, (g, lo, hi, _) in enumerate(qps):
        qp.update(g=g, l=np.maximum(lo, -1e20), u=np.minimum(hi, 1e20))
        qp.solve()  # cold the first time (proxsuite 0.8 reads out of bounds warm-starting before any solve)
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        if i:
            out.append(qp.results.info.solve_time)  # µs
    return np.array(out)


def solved_median(t: np.ndarray, statuses, cycles: int | None = None) -> float:
    """Median update time over the cycles whose QP was solved (status solved), of the first `cycles` (all)."""
    t, statuses = t[:cycles], statuses[:cycles]
    solved = np.array([s == mpic.Status.solved for s in statuses])
    return float(np.median(t[solved])) if solved.any() else np.nan


def stats(t: np.ndarray) -> str:
    t = t[np.isfinite(t)]
    return f"{np.median(t):.1f} / {np.percentile(t, 99):.1f} / {np.percentile(t, 99.9):.0f} / {t.max():.0f}"


def run_hri(Np: int, backend: str, capture: int = 0, duration: float = 10.0):
    """(MPIC update times [µs] of the cycles it solved a QP in, statuses of all cycles, captured QPs) of the
    recorded HRI run (rectangle_hri: a person pushes the arm along a rectangle past its bounds) under `backend`.
    The QPs are read from the controller's own MPIC (Controller.mpic) right after its update: the problems a real
    closed loop posed, with its sensor path, joint map and ADRC in the loop."""
    from mpic.sim import runner
    from mpic.sim.scenario import load_scenario

    s = load_scenario("rectangle_hri", quick=True, overrides=[f"controller.mpic.Np={Np}", f"task.duration={duration}",
                                                              f"controller.mpic.solver.backend={backend}"])
    qps: list = []
    mats: list = []

    class Capturing(runner.Controller):
        def update(self, t, q, qd, wrench, reference, out):
            status = super().update(t, q, qd, wrench, reference, out)
            if capture and out.mpic_status == mpic.Status.solved and len(qps) < capture:
                m = self.mpic
                if not mats:
                    mats.extend([np.array(m.hessian), np.array(m.constraint_matrix)])
                qps.append((np.array(m.gradient), np.array(m.constraint_lower), np.array(m.constraint_upper), None))
            return status

    original, runner.Controller = runner.Controller, Capturing
    try:
        log = runner.run(s, "mpic").log
    finally:
        runner.Controller = original
    statuses = log["mpic_status"].astype(int)
    solved = statuses == int(mpic.Status.solved.value)
    return log["solve_time_us"][solved], statuses, (*(mats or [None, None]), qps)


def controller_update(Np: int, backend: str, controller: str = "mpic") -> dict:
    """Controller.update times (whole cycle) on the recorded HRI run, short version; `controller` "impedance" is the
    baseline: the same sensor path, joint map and ADRC without the MPIC."""
    from mpic.sim.runner import run
    from mpic.sim.scenario import load_scenario

    s = load_scenario("rectangle_hri", quick=True, overrides=[f"controller.mpic.Np={Np}", "task.duration=10",
                                                              f"controller.mpic.solver.backend={backend}"])
    return run(s, controller).summary["controller_update_time_us"]


def peer_cells(H, A, qps, med: float) -> list[str]:
    """OSQP, DAQP and ProxQP on the captured QPs: median [µs] and its ratio to `med`, with the unsolved count."""
    cells = []
    for fn in (osqp_times, daqp_times, proxqp_times):
        try:
            tp = fn(H, A, qps) if qps else np.array([np.nan])
            note = f", {fn.unsolved} of {len(tp)} unsolved" if getattr(fn, "unsolved", 0) else ""
            if fn is daqp_times:
                so = np.nanmedian(daqp_times.solve_only)
                note += f"; solve alone {so:.1f}: {so / med:.1f}×"
            cells.append(f"{np.nanmedian(tp):.0f} ({np.nanmedian(tp) / med:.1f}×{note})")
        except ImportError as e:
            cells.append(f"n/a ({e.name})")
    return cells


def main() -> None:
    global NORM_LIMITS, SPEED_LIMIT, BUDGET_MARGIN_US
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scale", type=float, default=1.0, help="multiplies the number of cycles")
    ap.add_argument("--horizons", type=int, nargs="*", default=list(CYCLES))
    ap.add_argument("--budget-us", type=float, default=500.0, help="time budget of the budgeted runs")
    ap.add_argument("--budget-margin-us", type=float, default=BUDGET_MARGIN_US,
                    help="solver.time_budget_margin_us of the budgeted runs: this machine's interruptions last about "
                         "10-25 µs (bench_replay.py measures them)")
    ap.add_argument("--no-norm-limits", action="store_true", help="without the speed and acceleration limits")
    ap.add_argument("--speed-limit", type=float, default=None,
                    help="the stream's speed limit [m/s]; below 0.05 the speed polytope binds (rows that couple the "
                         "axes: the coupled QP decides those cycles)")
    ap.add_argument("--hri-horizons", type=int, nargs="*", default=None,
                    help="horizons of the recorded HRI run (default: --horizons; qpOASES: seconds per solve at 200)")
    ap.add_argument("--no-stream", action="store_true", help="skip the stream's table")
    ap.add_argument("--least-of", type=int, default=5,
                    help="runs of the default dual whose per-cycle least is printed beside it (>= 1)")
    ap.add_argument("--no-controller", action="store_true", help="skip the Controller.update runs")
    ap.add_argument("--peers-up-to", type=int, default=100,
                    help="longest horizon at which eiquadprog, ProxQP and the peers run (seconds per solve beyond)")
    args = ap.parse_args()
    if args.least_of < 1:
        ap.error(f"--least-of = {args.least_of}: must be at least 1")
    NORM_LIMITS = not args.no_norm_limits
    BUDGET_MARGIN_US = args.budget_margin_us
    SPEED_LIMIT = args.speed_limit
    print(f"# {platform.machine()} / {platform.python_implementation()} {platform.python_version()}; times in µs "
          f"(median / p99 / p99.9 / max); medians of the others as ratios to the dual MPIC's (solved cycles, the same "
          f"first cycles), same run; dual, dual with budget, interior point first: {int(FULL_CYCLES * args.scale)} "
          f"cycles, the others {', '.join(f'{c} at Np = {n}' for n, c in CYCLES.items())} (× {args.scale:g}); "
          f"speed and acceleration limits {'on' if NORM_LIMITS else 'off'}"
          f"{f', speed limit {SPEED_LIMIT:g} m/s' if SPEED_LIMIT is not None else ''}; budget {args.budget_us:g} µs, "
          f"margin {args.budget_margin_us:g} µs")
    print(f"| Np | QP rows | mpic dual | dual, least of {args.least_of} | dual, budget | dual, active set only "
          "| dual, interior point first | dual coupled | mpic qpoases | qpoases, budget | eiquadprog "
          "| OSQP warm | DAQP cold | ProxQP dense |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for Np in [] if args.no_stream else args.horizons:
        cycles = max(50, int(CYCLES.get(Np, 200) * args.scale))
        full = max(50, int(FULL_CYCLES * args.scale))
        t_qp, st, (H, A, qps) = run_stream(Np, mpic.QpBackend.qpoases, cycles, PEER_PROBLEMS.get(Np, 50))
        t_dual, st_dual, _ = run_stream(Np, mpic.QpBackend.dual, full)
        # Per cycle the least of --least-of runs of the same stream: the same work, the machine's interruptions
        # mostly removed (what the code costs in this loop, caches as they are).
        least = np.min([t_dual] + [run_stream(Np, mpic.QpBackend.dual, full)[0] for _ in range(args.least_of - 1)],
                       axis=0)
        t_coupled, st_coupled, _ = run_stream(Np, mpic.QpBackend.dual, cycles, split=False)

        def ratio(t, statuses, t_dual=t_dual, st_dual=st_dual):  # to the default dual's, the same first cycles
            return solved_median(t, statuses) / solved_median(t_dual, st_dual, len(t))

        coupled = f"{stats(t_coupled)} ({ratio(t_coupled, st_coupled):.1f}×)"
        methods = []  # the split axes by the backend alone, and by the interior point from the first iteration
        for ipm, n in ((0, cycles), (1, full)):
            t_m, st_m, _ = run_stream(Np, mpic.QpBackend.dual, n, interior_point=ipm)
            methods.append(f"{stats(t_m)} ({ratio(t_m, st_m):.1f}×)")
        coupled = f"{' | '.join(methods)} | {coupled}"
        budgeted = []
        for backend, n in ((mpic.QpBackend.dual, full), (mpic.QpBackend.qpoases, cycles)):
            t_b, st_b, _ = run_stream(Np, backend, n, budget_us=args.budget_us)
            late = int(np.sum(t_b > args.budget_us))
            budgeted.append(f"{stats(t_b)}, {sum(s == mpic.Status.over_budget for s in st_b)} over, {late} late")
        slow = max(10, int(SLOW_CYCLES.get(Np, 20) * args.scale))
        if Np > args.peers_up_to:
            print(f"| {Np} | {A.shape[0] if A is not None else 0} | {stats(t_dual)} | {stats(least)} | {budgeted[0]} | "
                  f"{coupled} | "
                  f"{stats(t_qp)} | {budgeted[1]} | - | - | - | - |", flush=True)
            continue
        t_eq, _, _ = run_stream(Np, mpic.QpBackend.eiquadprog, slow)
        peers = peer_cells(H, A, qps, solved_median(t_dual, st_dual, cycles))  # problems of the first `cycles`
        print(f"| {Np} | {A.shape[0] if A is not None else 0} | {stats(t_dual)} | {stats(least)} | {budgeted[0]} | "
              f"{coupled} | "
              f"{stats(t_qp)} ({ratio(t_qp, st):.1f}×) | {budgeted[1]} | {stats(t_eq)} | "
              f"{' | '.join(peers)} |", flush=True)
    print()
    print("The recorded HRI run (rectangle_hri, 10 s, 5000 cycles): the MPIC's update time over the cycles it solved a "
          "QP in (the rest are unconstrained), and the peers on QPs captured from the qpOASES run's controller.")
    print()
    print("| Np | QP rows | QP cycles | mpic dual | mpic qpoases | eiquadprog | OSQP warm | DAQP cold "
          "| ProxQP dense |")
    print("|---|---|---|---|---|---|---|---|---|")
    for Np in args.horizons if args.hri_horizons is None else args.hri_horizons:
        t_qp, st, (H, A, qps) = run_hri(Np, "qpoases", PEER_PROBLEMS.get(Np, 50))
        t_dual, _, _ = run_hri(Np, "dual")
        med = float(np.median(t_dual)) if t_dual.size else np.nan
        cells = [stats(t_dual), f"{stats(t_qp)} ({np.median(t_qp) / med:.1f}×)"]
        if Np > args.peers_up_to or not qps:
            cells += ["-"] * 4
        else:
            t_b, _, _ = run_hri(Np, "eiquadprog")
            cells.append(f"{stats(t_b)} ({np.median(t_b) / med:.1f}×)")
            cells += peer_cells(H, A, qps, med)
        print(f"| {Np} | {A.shape[0] if A is not None else '-'} | {t_dual.size} | {' | '.join(cells)} |", flush=True)
    if args.no_controller:
        return
    print()
    print("| Np | backend | Controller.update on rectangle_hri (10 s): median / p99 / max [µs] | ratios to the "
          "baseline |")
    print("|---|---|---|---|")
    base = controller_update(10, "dual", "impedance")
    print(f"| - | plain impedance control (baseline: no MPIC) | {base['median']:.1f} / {base['p99']:.1f} / "
          f"{base['max']:.0f} | 1 |", flush=True)
    for Np in (10, 50):
        for backend in ("dual", "qpoases"):
            u = controller_update(Np, backend)
            ratios = " / ".join(f"{u[k] / base[k]:.2f}" for k in ("median", "p99", "max"))
            print(f"| {Np} | {backend} | {u['median']:.1f} / {u['p99']:.1f} / {u['max']:.0f} | {ratios} |", flush=True)


if __name__ == "__main__":
    main()
