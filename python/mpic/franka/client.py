"""mpic on a Franka through libfranka (pylibfranka), at the robot's 1 kHz: each cycle ``readOnce`` → one
``Controller.update`` → ``writeOnce``. What the robot does itself is left to it: it adds the gravity (the controller's
robot_adds_gravity), keeps its own reflexes, joint limits and user stop. What libfranka asks of a torque command is
kept here, in the controller: the torque-rate limit (1000 N m/s, torque_rate_limit), the torque limits, finite
values. The external wrench comes from the controller's momentum observer on the link-side joint torques (tau_J),
or from the robot's own estimate (O_F_ext_hat_K, wrench.source reported; libfranka's sign is the robot's force on
the environment, the controller's the environment's on the robot, so it is negated).

    with SimServer(scenario) as server:            # mpic franka SCENARIO --sim
        result = run_franka(scenario, server.hostname, server=server)
    result = run_franka(scenario, "172.16.0.2")   # mpic franka SCENARIO --ip 172.16.0.2 --yes
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from mpic._core import CartesianLaw, ControllerOutput, MpicError
from mpic.api import Controller
from mpic.sim.decode import decode
from mpic.sim.human import force_profile
from mpic.sim.loop import Trace
from mpic.sim.metrics import summarise
from mpic.sim.scenario import Scenario, load_scenario
from mpic.sim.setup import TOOL_DOWN, Reference, build_controller_model, build_reference, inverse_kinematics

START_TOLERANCE = 0.02  # a real arm must be this near the start pose before torque control starts [rad]
MOVE_SPEED = 0.3  # the joint motion to the start pose, peak speed of its slowest-to-finish joint [rad/s]


def franka_scenarios() -> dict[str, Path]:
    """The built-in FR3 scenarios (``mpic franka --list``)."""
    folder = Path(str(resources.files("mpic") / "franka" / "scenarios"))
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def load_franka_scenario(name_or_path: str, overrides: list[str] | None = None, quick: bool = False) -> Scenario:
    """An FR3 scenario by name (franka_scenarios) or a YAML path; the arm must be the FR3."""
    path = franka_scenarios().get(name_or_path, name_or_path)
    if not Path(path).is_file():
        raise MpicError(f"scenario = {name_or_path!r}: not a file; built-in: {', '.join(franka_scenarios())}")
    scenario = load_scenario(str(path), None, overrides, quick)
    if scenario.robot.urdf != "fr3":
        raise MpicError(f"robot.urdf = {scenario.robot.urdf!r}: mpic franka drives the FR3 (robot.urdf: fr3)")
    params = scenario.controller_parameters()
    if abs(params.period - 0.001) > 1e-12:
        raise MpicError(f"controller.period = {params.period:g}: must be 0.001 (the Franka's 1 kHz) [s]")
    if not params.robot_adds_gravity:
        raise MpicError("controller.robot_adds_gravity = false: must be true (a Franka adds the gravity itself)")
    if not params.torque_rate_limit <= 1000.0:
        raise MpicError(f"controller.torque_rate_limit = {params.torque_rate_limit:g}: must be <= 1000 "
                        f"(libfranka's limit) [N m/s]")
    if len(scenario.laws) != 1 or scenario.laws[0] != "mpic":
        raise MpicError(f"laws = {scenario.laws}: must be [mpic] (one law per run on a robot)")
    if scenario.faults or scenario.walls or scenario.people:
        raise MpicError("faults / walls / people: not run on a Franka (the robot is real, or franky-sim's)")
    return scenario


@dataclass
class Setup:
    """What a Franka run is set up from: the controller's parameters and model, the reference, the start pose."""

    scenario: Scenario
    params: object
    model: object  # the controller's RobotModel (each Controller takes a copy)
    ref: Reference
    q_start: np.ndarray
    human: np.ndarray  # (n, 3) the person's force per cycle [N] (--sim: applied from the server)

    @classmethod
    def of(cls, scenario: Scenario) -> Setup:
        params = scenario.controller_parameters()
        params.cartesian_law = CartesianLaw.mpic
        model = build_controller_model(scenario, params)
        ref = build_reference(scenario, params.period, params.mpic.Np)
        q_start = inverse_kinematics(model, scenario.robot.q_seed, ref.start, TOOL_DOWN, params.period)
        return cls(scenario, params, model, ref, q_start, force_profile(scenario.human, ref.t))

    def controller(self) -> Controller:
        return Controller(self.model, self.params)

    def table(self) -> dict:
        """The table under the task: its top the task plane, wide enough for the path and a push."""
        o = np.asarray(self.scenario.task.origin, dtype=float)
        return {"height": float(o[2]), "centre": [float(o[0]) + 0.05, float(o[1])], "half_size": [0.25, 0.35]}


class SimServer:
    """The project's franky-sim server (mpic.franka.sim_server) in a process of its own, for one run."""

    def __init__(self, setup: Setup, folder: Path | None = None, ready_timeout: float = 120.0,
                 initial_q: np.ndarray | None = None):
        self.setup = setup
        self.initial_q = setup.q_start if initial_q is None else np.asarray(initial_q, dtype=float)  # where it starts
        self.folder = Path(folder) if folder is not None else Path(tempfile.mkdtemp(prefix="mpic-franka-"))
        self.folder.mkdir(parents=True, exist_ok=True)
        self.truth_path = self.folder / "server_truth.npz"
        self.ready_timeout = ready_timeout
        self.process: subprocess.Popen | None = None
        self.hostname = ""

    def __enter__(self) -> SimServer:
        spec = {"initial_q": self.initial_q.tolist(), "table": self.setup.table(),
                "human": self.setup.human.tolist(), "truth": str(self.truth_path), "idle_stop_s": 3.0,
                "max_ticks": len(self.setup.ref.t) + 10_000}
        spec_path = self.folder / "server_spec.json"
        spec_path.write_text(json.dumps(spec))
        self.truth_path.unlink(missing_ok=True)
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        # Its output goes to a file (a pipe nobody reads once it runs would fill and stall it).
        log_path = self.folder / "server.log"
        with open(log_path, "w") as log:
            self.process = subprocess.Popen([sys.executable, "-m", "mpic.franka.sim_server", str(spec_path)],
                                            stdout=log, stderr=subprocess.STDOUT, text=True, env=env)
        deadline = time.monotonic() + self.ready_timeout
        while time.monotonic() < deadline and self.process.poll() is None:
            ready = [line for line in log_path.read_text().splitlines() if line.startswith("ready ")]
            if ready:
                self.hostname = ready[0].split()[1]
                return self
            time.sleep(0.05)
        self.stop()
        lines = [line.strip() for line in log_path.read_text().splitlines() if line.strip()]
        tail = " | ".join(lines[-3:]) or "no output"
        raise MpicError(f"--sim: the franky-sim server did not start ({tail}; {log_path})")

    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def stop(self, timeout: float = 20.0) -> None:
        """SIGTERM; the server writes its ground truth as it stops."""
        if self.process is None:
            return
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.process = None

    def truth(self) -> dict[str, np.ndarray] | None:
        """The server's ground truth (None if it died without writing it: killed)."""
        if not self.truth_path.is_file():
            return None
        with np.load(self.truth_path) as data:
            return {k: data[k] for k in data.files}

    def __exit__(self, *exc) -> None:
        self.stop()


@dataclass
class Cycles:
    """What the client saw and did, one row per control cycle."""

    n: int
    dof: int
    rows: np.ndarray = None
    t: np.ndarray = None
    q: np.ndarray = None
    qd: np.ndarray = None
    tau_J: np.ndarray = None
    tau_sent: np.ndarray = None
    work_us: np.ndarray = None  # from readOnce's return to writeOnce's call [µs]
    gap_ms: np.ndarray = None  # robot time since the previous state [ms] (1: none missed)
    count: int = 0
    stale: int = 0  # states that did not advance the robot's time (fed to the controller as rejected joints)
    error: str = ""

    def __post_init__(self):
        width = sum(w for _, w, _, _ in ControllerOutput.log_layout(self.dof))
        self.rows = np.zeros((self.n, width))
        self.t = np.zeros(self.n)
        for name in ("q", "qd", "tau_J", "tau_sent"):
            setattr(self, name, np.zeros((self.n, self.dof)))
        self.work_us = np.zeros(self.n)
        self.gap_ms = np.zeros(self.n)

    def trimmed(self) -> Cycles:
        out = Cycles.__new__(Cycles)
        out.__dict__.update(self.__dict__)
        for name in ("rows", "t", "q", "qd", "tau_J", "tau_sent", "work_us", "gap_ms"):
            setattr(out, name, getattr(self, name)[:self.count])
        out.n = self.count
        return out


def _libfranka():
    try:
        import pylibfranka
    except ImportError:
        raise MpicError("mpic franka: needs pylibfranka (pip install pylibfranka)") from None
    return pylibfranka


def connect(address: str):
    """A pylibfranka Robot at `address`; MpicError (one line) if it cannot be reached."""
    franka = _libfranka()
    try:
        return franka.Robot(address, franka.RealtimeConfig.kIgnore)
    except Exception as e:  # noqa: BLE001 - pylibfranka raises NetworkException, IncompatibleVersionException, ...
        raise MpicError(f"--ip {address}: cannot connect to the robot ({_one_line(e)})") from None


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


def move_to_start(robot, q_start: np.ndarray, tolerance: float = START_TOLERANCE) -> float:
    """Joint motion from where the arm is to q_start, a quintic in time (zero speed and acceleration at both ends),
    through libfranka's joint-position interface; its duration [s] (0: already there)."""
    franka = _libfranka()
    q0 = np.asarray(robot.read_once().q, dtype=float)
    distance = float(np.abs(q_start - q0).max())
    if distance <= tolerance / 10.0:
        return 0.0
    duration = max(1.0, 1.875 * distance / MOVE_SPEED)  # the quintic's peak speed is 1.875 × the mean
    control = robot.start_joint_position_control(franka.ControllerMode.JointImpedance)
    t = 0.0
    while True:
        _, dt = control.readOnce()
        t += dt.to_sec()
        s = min(1.0, t / duration)
        blend = s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)
        command = franka.JointPositions((q0 + blend * (q_start - q0)).tolist())
        if s >= 1.0:
            command.motion_finished = True
            control.writeOnce(command)
            break
        control.writeOnce(command)
    return duration


def drive(robot, setup: Setup, controller: Controller, should_stop=None) -> Cycles:
    """The torque-control loop for the scenario's length. A robot that stops answering (a network error, the robot's
    own reflex, the server killed) ends it with Cycles.error set and what was recorded kept."""
    franka = _libfranka()
    ref, params = setup.ref, setup.params
    n, horizon, period = len(ref.t), params.mpic.Np, params.period
    dof = controller.model.dof
    cycles = Cycles(n, dof)
    reference, out = controller.make_reference(), ControllerOutput()
    reference.R_d = TOOL_DOWN
    ref_p, ref_v, ref_a = reference.p_d, reference.v_d, reference.a_d
    reported = params.wrench.source.name == "reported"
    wrench = np.zeros(6)
    torques = franka.Torques([0.0] * dof)
    try:
        control = robot.start_torque_control()
        state, _ = control.readOnce()
    except Exception as e:  # noqa: BLE001
        cycles.error = f"torque control did not start ({_one_line(e)})"
        return cycles
    t0 = state.time.to_sec()
    controller.reset(0.0, np.asarray(state.q, dtype=float), np.asarray(state.dq, dtype=float))
    last_t = -1.0
    update = controller.update
    k = 0
    try:
        while True:
            start = time.perf_counter()
            t = state.time.to_sec() - t0
            q, qd = np.asarray(state.q, dtype=float), np.asarray(state.dq, dtype=float)
            tau_J = np.asarray(state.tau_J, dtype=float)
            cycles.gap_ms[k] = (t - last_t) * 1e3 if k else 1.0
            if k and t <= last_t:  # the same state again: the joints are not believed (the guard predicts them)
                cycles.stale += 1
                q_in, qd_in = np.full(dof, math.nan), np.full(dof, math.nan)
            else:
                q_in, qd_in = q, qd
            last_t = t
            j = min(int(round(t / period)), n - 1)  # the reference on the robot's clock: a lost packet skips it
            ref_p[:], ref_v[:], ref_a[:] = ref.P[:, j:j + horizon], ref.V[:, j:j + horizon], ref.A[:, j:j + horizon]
            if reported:
                wrench[:] = -np.asarray(state.O_F_ext_hat_K, dtype=float)  # libfranka: the robot's on the world
            update(t, q_in, qd_in, wrench, tau_J, reference, out)
            tau = out.tau
            torques.tau_J = tau.tolist()
            last = j >= n - 1 or (should_stop is not None and should_stop())
            if last:
                torques.motion_finished = True
            cycles.work_us[k] = (time.perf_counter() - start) * 1e6
            control.writeOnce(torques)
            cycles.rows[k] = out.log_row()
            cycles.t[k], cycles.q[k], cycles.qd[k], cycles.tau_J[k], cycles.tau_sent[k] = t, q, qd, tau_J, tau
            k += 1
            cycles.count = k
            if last or k >= n:
                break
            state, _ = control.readOnce()
    except Exception as e:  # noqa: BLE001 - whatever libfranka raises, the loop ends and the log is kept
        cycles.error = f"the robot stopped answering at t = {cycles.t[max(k - 1, 0)]:.3f} s ({_one_line(e)})"
    except KeyboardInterrupt:  # Ctrl+C: the robot stops itself once the commands stop; the log is kept
        cycles.error = f"interrupted at t = {cycles.t[max(k - 1, 0)]:.3f} s (Ctrl+C)"
    return cycles


@dataclass
class FrankaResult:
    scenario: Scenario
    log: dict[str, np.ndarray]
    summary: dict
    error: str = ""
    truth: dict | None = field(default=None, repr=False)

    def save(self, out: Path) -> Path:
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / "log.npz", **self.log)
        (out / "summary.json").write_text(json.dumps(self.summary, indent=2))
        return out


def _align(cycles: Cycles, truth: dict) -> np.ndarray:
    """For each cycle, the server tick whose q it read: the lag (0-5 ticks) that matches the joints best."""
    t_idx = np.clip(np.round(cycles.t / 1e-3).astype(int), 0, None)
    best, best_err = 0, math.inf
    for lag in range(6):
        idx = np.clip(t_idx + lag - 1, 0, len(truth["q"]) - 1)
        err = float(np.abs(truth["q"][idx] - cycles.q).max()) if len(idx) else 0.0
        if err < best_err:
            best, best_err = lag, err
    return np.clip(t_idx + best - 1, 0, len(truth["q"]) - 1)


def build_log(setup: Setup, controller: Controller, cycles: Cycles, truth: dict | None,
              wall: float) -> tuple[dict, dict]:
    """log.npz and summary.json as `mpic run` writes them, the TCP and the true force from the server's ground truth
    where there is one (--sim), else the TCP from the controller's model and no true force; plus the Franka figures."""
    scenario, ref, n = setup.scenario, setup.ref, cycles.n
    model = controller.model
    p, v = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        p[k] = model.forward_kinematics(cycles.q[k])[0]
        v[k] = model.jacobian(cycles.q[k])[:3] @ cycles.qd[k]
    f_true, human = np.zeros((n, 3)), np.zeros((n, 3))
    idx = None
    if truth is not None and len(truth["t"]):
        idx = _align(cycles, truth)
        p = truth["tcp"][idx]
        human = truth["f_human"][idx]
        f_true = human + truth["f_table"][idx]
    qdd = np.gradient(cycles.qd, cycles.t, axis=0) if n > 2 else np.zeros_like(cycles.qd)
    trace = Trace(cycles.rows, cycles.q, cycles.qd, qdd, cycles.q, p, v, f_true, human, wall,
                  np.zeros((n, 0)), np.zeros((n, 0)), np.zeros((n, 0)))
    cut = Reference(cycles.t, ref.p[:n], ref.v[:n], ref.a[:n], ref.P, ref.V, ref.A, ref.start)
    log = decode(trace, controller, scenario, cut)
    log["tau_J"] = cycles.tau_J
    log["work_us"] = cycles.work_us
    summary = summarise(log, "mpic", scenario, wall, controller.parameters) if n > 1 else {}
    summary["franka"] = franka_figures(controller, cycles, log, truth, idx)
    return log, summary


def franka_figures(controller: Controller, cycles: Cycles, log: dict, truth: dict | None, idx) -> dict:
    """The figures a run on a Franka is judged by: libfranka's limits on what was sent, the estimated force against
    the true one (--sim), the loop's timing."""
    limit = np.asarray(controller.torque_limit)
    sent = cycles.tau_sent
    steps = np.abs(np.diff(sent, axis=0)).max(axis=1) if len(sent) > 1 else np.zeros(1)
    out = {
        "cycles": int(cycles.n),
        "error": cycles.error,
        "max_torque_step_Nm": float(steps.max(initial=0.0)),
        "torque_rate_limit_Nm_per_cycle": float(controller.parameters.torque_rate_limit * controller.period),
        "max_sent_torque_over_limit_Nm": float((np.abs(sent) - limit).max(initial=-math.inf)),
        "client_work_us": {"median": float(np.median(cycles.work_us)) if cycles.n else 0.0,
                           "p99": float(np.percentile(cycles.work_us, 99)) if cycles.n else 0.0,
                           "max": float(cycles.work_us.max(initial=0.0))},
        "states_missed": int(np.maximum(np.round(cycles.gap_ms[1:]) - 1, 0).sum()) if cycles.n > 1 else 0,
        "stale_states": int(cycles.stale),
    }
    if truth is not None and idx is not None and len(truth["t"]):
        applied = truth["tau_applied"][idx]  # what the server applied: the command clipped, plus its gravity
        out["max_joint_torque_over_limit_Nm"] = float((np.abs(applied) - limit).max(initial=-math.inf))
        span = slice(int(idx[0]), int(idx[-1]) + 1)
        fresh = truth["fresh"][span]
        out["late_ticks"] = int((~fresh).sum())
        out["late_fraction"] = float((~fresh).mean()) if len(fresh) else 0.0
        wall = truth["wall"][span]
        out["server_realtime_factor"] = float((len(fresh) - 1) * 1e-3 / (wall[-1] - wall[0])) if len(wall) > 1 \
            else 0.0
        out["force_estimate"] = force_figures(log)
    return out


def force_figures(log: dict, window: int = 50) -> dict:
    """The estimated force against the true one (the person's plus the table's, from the server): its error where the
    true force is static (within 1 N over the `window` cycles before, the observer's 90 % rise being 15 ms) and at
    least 5 N, against max(2 N, 10 %); and its error everywhere else (the table's contact transients included)."""
    f_hat, f_true = log["f_ext"], log["f_true"]
    err = np.linalg.norm(f_hat - f_true, axis=1)
    size = np.linalg.norm(f_true, axis=1)
    n = len(err)
    static = np.zeros(n, dtype=bool)
    for k in range(window, n):
        seg = f_true[k - window:k + 1]
        static[k] = size[k] >= 5.0 and float(np.abs(seg - f_true[k]).max()) <= 1.0
    allowed = np.maximum(2.0, 0.1 * size)
    figures = {"static_cycles": int(static.sum())}
    if static.any():
        figures.update({"static_max_error_N": float(err[static].max()),
                        "static_max_error_over_allowed": float((err[static] / allowed[static]).max()),
                        "static_mean_error_N": float(err[static].mean())})
    if n:
        figures.update({"all_p95_error_N": float(np.percentile(err, 95)), "all_max_error_N": float(err.max())})
    return figures


def run_franka(setup: Setup, address: str, server: SimServer | None = None, move: bool = True) -> FrankaResult:
    """One run: connect, bring the arm to the start pose, the torque-control loop, the log (joined with the server's
    ground truth with `server`). Raises MpicError before anything moves; a robot lost mid-run is FrankaResult.error."""
    robot = connect(address)
    try:
        q_now = np.asarray(robot.read_once().q, dtype=float)
    except Exception as e:  # noqa: BLE001
        raise MpicError(f"--ip {address}: the robot's state could not be read ({_one_line(e)})") from None
    off = float(np.abs(q_now - setup.q_start).max())
    if off > START_TOLERANCE and not move:
        raise MpicError(f"the arm is {off:.3f} rad from the start pose {np.round(setup.q_start, 3).tolist()}: "
                        f"move it there first (or let mpic: --move)")
    if move and off > START_TOLERANCE / 10.0:
        try:
            move_to_start(robot, setup.q_start)
        except Exception as e:  # noqa: BLE001 - a reflex or the network during the motion: nothing else ran
            raise MpicError(f"the motion to the start pose stopped ({_one_line(e)})") from None
    controller = setup.controller()
    wall = time.perf_counter()
    cycles = drive(robot, setup, controller).trimmed()
    wall = time.perf_counter() - wall
    del robot
    truth = None
    if server is not None:
        server.stop()
        truth = server.truth()
    log, summary = build_log(setup, controller, cycles, truth, wall)
    return FrankaResult(setup.scenario, log, summary, cycles.error, truth)
