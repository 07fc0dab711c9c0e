"""`mpic play`: the scenario's arm in MuJoCo's viewer, the controller in closed loop paced to the wall clock, and
the mouse as the human (Ctrl + right-drag on the tool pulls it: MuJoCo's own perturbation).

The user's force reaches the controller only through the plant's F/T sensor, as the scripted human's does: the
viewer writes it into the tool body's applied force, the physics carries it to the sensor. On exit the session
is written as log.npz + summary.json, the format of `mpic run`.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np

from mpic._core import CartesianLaw, ControllerOutput, MpicError
from mpic.api import Controller
from mpic.sim.runner import (
    TOOL_DOWN,
    MovingLimits,
    RunResult,
    Trace,
    build_controller_model,
    build_plant,
    build_reference,
    decode,
    inverse_kinematics,
    summarise,
    tare,
)
from mpic.sim.scenario import LAWS, Scenario

# GLFW key codes (the viewer's own shortcuts use letters, digits and F-keys; these it leaves alone).
KEYS = {
    260: ("Insert", "next law"),
    268: ("Home", "reset to the start pose"),
    32: ("Space", "pause"),
    269: ("End", "bounds on / off"),
    261: ("Delete", "show / hide the workspace (reach sphere)"),
    266: ("PageUp", "stiffness K x 1.25"),
    267: ("PageDown", "stiffness K / 1.25"),
}
K_STEP = 1.25
FORCE_ARROW_M_PER_N = 0.008  # the measured force is drawn 8 mm per N (a 30 N push: 24 cm)
FORCE_ARROW_WIDTH_M = 0.012
CAMERA_AZIMUTH, CAMERA_ELEVATION = 150.0, -20.0  # [deg]


@dataclass
class ScriptedPush:
    """A force on the tool body as the viewer's translational perturbation applies it (at the body's centre of
    mass, base frame), from `start` for `duration` [s]: the test hook for the mouse."""

    start: float
    duration: float
    force: np.ndarray

    @classmethod
    def parse(cls, text: str) -> ScriptedPush:
        try:
            values = [float(x) for x in text.split(",")]
        except ValueError:
            values = []
        if len(values) != 5 or not all(math.isfinite(v) for v in values) or values[0] < 0 or values[1] <= 0:
            raise MpicError(f"--push {text!r}: must be START,DURATION,FX,FY,FZ (seconds >= 0, > 0; newtons)")
        return cls(values[0], values[1], np.array(values[2:]))


def check_display() -> None:
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise MpicError("mpic play: no display (DISPLAY is not set); run it under a virtual one with "
                        "`xvfb-run -a mpic play ...`, or use `mpic run` for a scripted run")


class Session:
    """The arm, the controller and the loop; the viewer is optional (None: headless, for tests of the loop)."""

    def __init__(self, scenario: Scenario, law: str, hold: bool = False):
        if law not in LAWS:
            raise MpicError(f"--law {law!r}: must be one of {', '.join(LAWS)}")
        self.scenario, self.law, self.hold = scenario, law, hold
        self.base_params = scenario.controller_parameters()
        self.robot = build_controller_model(scenario, self.base_params)
        self.period = self.base_params.period
        self.ref = build_reference(scenario, self.period, self.base_params.mpic.Np)
        self.plant = build_plant(scenario)
        self.substeps = int(round(self.period / scenario.plant.timestep))
        self.bounds_on, self.k_scale, self.paused, self.show_workspace = True, 1.0, False, False
        self.q_start = inverse_kinematics(self.robot, scenario.robot.q_seed, self.ref.start, TOOL_DOWN, self.period)
        self.plant.reset(self.q_start)
        tau = self.plant.hold()
        self.bias = tare(self.plant, self.base_params) if scenario.model_error.tare else None
        self.k = 0
        self.controller = None
        self._build(tau)
        self.out = ControllerOutput()
        self.reference = self.controller.make_reference()
        self.reference.R_d = TOOL_DOWN
        self.moving = MovingLimits(scenario, self.controller)  # the scenario's walls, people, impedance changes
        self.events: list[str] = []
        self.columns: dict[str, list] = {k: [] for k in ("rows", "q", "qd", "qdd", "q_meas", "p", "v", "f_true",
                                                         "human", "p_d", "v_d", "law")}

    # ---- the controller, rebuilt bumplessly (reset from the measured state and the torque applied last) ----

    def _params(self):
        params = self.scenario.controller_parameters()
        if self.bias is not None:
            params.wrench.bias = self.bias
        params.cartesian_law = CartesianLaw.__members__[self.law]
        if not self.bounds_on:
            c = params.mpic.constraints
            c.position_lower = [-math.inf] * 3
            c.position_upper = [math.inf] * 3
            c.halfspaces = []
            params.mpic.constraints = c
        if self.k_scale != 1.0:
            imp = params.mpic.impedance
            imp.K = np.asarray(imp.K) * self.k_scale
            params.mpic.impedance = imp
        return params

    def _build(self, tau_applied: np.ndarray) -> None:
        params = self._params()
        params.validate("controller")
        self.user_constraints = params.mpic.constraints  # as configured (the controller adds the reach sphere)
        self.controller = Controller(self.robot, params)
        self.plant.set_effort_limit(self.controller.torque_limit)
        self.controller.reset(self.k * self.period, self.plant.q.copy(), self.plant.qd.copy(), tau_applied)

    def rebuild(self, what: str) -> None:
        tau = np.asarray(self.plant.data.ctrl, dtype=float).copy()
        self._build(tau)
        self.events.append(f"t={self.k * self.period:.3f} s: {what}")

    def key(self, code: int) -> None:
        if code == 260:
            self.law = LAWS[(LAWS.index(self.law) + 1) % len(LAWS)]
            self.rebuild(f"law {self.law}")
        elif code == 268:
            self.plant.reset(self.q_start)
            tau = self.plant.hold()
            self._build(tau)
            self.events.append(f"t={self.k * self.period:.3f} s: reset to the start pose")
        elif code == 32:
            self.paused = not self.paused
        elif code == 261:
            self.show_workspace = not self.show_workspace
        elif code == 269:
            self.bounds_on = not self.bounds_on
            self.rebuild(f"bounds {'on' if self.bounds_on else 'off'}")
        elif code in (266, 267):
            self.k_scale *= K_STEP if code == 266 else 1.0 / K_STEP
            self.rebuild(f"K x {self.k_scale:.3g}")

    # ---- one control period ----

    def _window(self, k: int):
        ref = self.ref
        n = len(ref.t)
        horizon = self.controller.horizon
        if self.hold:
            p = np.repeat(ref.P[:, :1], horizon, axis=1)
            return p, np.zeros_like(p), np.zeros_like(p)
        i = min(k, n - 1)
        if k >= n:  # past the end of the path: hold its last point
            p = np.repeat(ref.P[:, n - 1:n], horizon, axis=1)
            return p, np.zeros_like(p), np.zeros_like(p)
        return ref.P[:, i:i + horizon], ref.V[:, i:i + horizon], ref.A[:, i:i + horizon]

    def step(self, extra_force: np.ndarray | None = None) -> None:
        """One period: read the plant, update the controller, apply the torque, step the physics. The tool body's
        applied force (the viewer's perturbation, set before the call) is left as it is; `extra_force` is added."""
        plant, data, k = self.plant, self.plant.data, self.k
        q, qd = data.qpos[plant.qpos_index].copy(), data.qvel[plant.qvel_index].copy()
        p_w, v_w, a_w = self._window(k)
        self.reference.p_d[:], self.reference.v_d[:], self.reference.a_d[:] = p_w, v_w, a_w
        wrench = plant.read_wrench()
        self.moving.apply(k, self.controller, self.reference)
        self.controller.update(k * self.period, q, qd, wrench, self.reference, self.out)
        tool = plant.tool_body
        if extra_force is not None and np.any(extra_force):
            data.xfrc_applied[tool, :3] += extra_force
        human = data.xfrc_applied[tool, :3].copy()
        c = self.columns
        c["rows"].append(self.out.log_row().copy())
        c["q"].append(q)
        c["qd"].append(qd)
        c["q_meas"].append(q)
        c["p"].append(data.site_xpos[plant.tcp_site].copy())
        c["v"].append(data.sensordata[6:9].copy())
        c["f_true"].append((plant.contact_force() if data.ncon else np.zeros(3)) + human)
        c["human"].append(human)
        c["p_d"].append(p_w[:, 0].copy())
        c["v_d"].append(v_w[:, 0].copy())
        c["law"].append(LAWS.index(self.law))
        data.ctrl[:] = self.out.tau
        mujoco.mj_step(plant.model, data, self.substeps)
        c["qdd"].append(data.qacc[plant.qvel_index].copy())
        self.k += 1

    # ---- the record ----

    def result(self, wall: float) -> RunResult:
        c = {k: np.asarray(v) for k, v in self.columns.items()}
        n = len(c["q"])
        trace = Trace(c["rows"], c["q"], c["qd"], c["qdd"], c["q_meas"], c["p"], c["v"], c["f_true"], c["human"],
                      wall, *self.moving.record(n))
        played = SimpleNamespace(t=np.arange(n) * self.period, p=c["p_d"], v=c["v_d"])
        log = decode(trace, self.controller, self.scenario, played)
        log["law_index"] = c["law"].astype(float)  # LAWS order: mpic, impedance, clamped_impedance
        summary = summarise(log, self.law, self.scenario, wall, self.controller.parameters)
        summary["played"] = {"real_time_factor": n * self.period / wall if wall > 0 else None,
                             "events": self.events, "laws": list(LAWS)}
        return RunResult(self.scenario, self.law, log, summary)


def _scene(session: Session, scn) -> None:
    """Bounds as translucent red walls, the command as a green ghost sphere, the measured force as an arrow."""
    scn.ngeom = 0

    def add(kind, size, pos, mat, rgba):
        if scn.ngeom >= scn.maxgeom:
            return None
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, kind, np.asarray(size, dtype=float), np.asarray(pos, dtype=float),
                            np.asarray(mat, dtype=float).ravel(), np.asarray(rgba, dtype=np.float32))
        scn.ngeom += 1
        return g

    c = session.user_constraints
    origin = np.asarray(session.scenario.task.origin, dtype=float)
    if session.bounds_on:
        for level_set, _side in ((c.position_lower, "lower"), (c.position_upper, "upper")):
            for axis in range(3):
                level = float(level_set[axis])
                if math.isfinite(level):
                    size = np.array([0.15, 0.15, 0.1])
                    size[axis] = 0.0008
                    centre = origin + [0.0, 0.0, 0.1]
                    centre[axis] = level
                    add(mujoco.mjtGeom.mjGEOM_BOX, size, centre, np.eye(3), [1.0, 0.15, 0.1, 0.3])
    planes = list(c.halfspaces) if session.bounds_on else []
    user = len(planes)
    if session.show_workspace:  # the controller's half-spaces beyond the user's: the reach sphere's polytope
        planes += list(session.controller.constraints.halfspaces)[user:]
    if planes:
        for j, h in enumerate(planes):
            n = np.asarray(h.n, dtype=float)
            n = n / np.linalg.norm(n)
            d = float(h.d) / float(np.linalg.norm(h.n))
            centre = origin + (d - n @ origin) * n
            z = n
            x = np.cross(z, [0.0, 0.0, 1.0] if abs(z[2]) < 0.9 else [1.0, 0.0, 0.0])
            x /= np.linalg.norm(x)
            mat = np.column_stack([x, np.cross(z, x), z])
            rgba = [1.0, 0.5, 0.1, 0.3] if j < user else [0.2, 0.6, 1.0, 0.08]
            add(mujoco.mjtGeom.mjGEOM_BOX, [0.15, 0.15, 0.0008] if j < user else [0.4, 0.4, 0.0008], centre, mat,
                rgba)
    out = session.out
    add(mujoco.mjtGeom.mjGEOM_SPHERE, [0.012, 0, 0], out.cartesian.p, np.eye(3), [0.1, 0.9, 0.2, 0.45])
    f = np.asarray(out.f_ext, dtype=float)
    if np.linalg.norm(f) > 0.5:
        g = add(mujoco.mjtGeom.mjGEOM_ARROW, [0, 0, 0], [0, 0, 0], np.eye(3), [0.1, 0.4, 1.0, 0.9])
        if g is not None:
            tip = np.asarray(out.tcp_position, dtype=float)
            tail = tip - FORCE_ARROW_M_PER_N * f
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, FORCE_ARROW_WIDTH_M, tail, tip)


def _overlay(session: Session, rtf: float) -> list[tuple]:
    """The viewer's texts: a compact status at the top left, the keys at the bottom left (out of the scene)."""
    out = session.out
    c = session.controller.constraints
    excess = max(float(c.excess(out.tcp_position, np.zeros(3))), 0.0) if session.bounds_on else 0.0
    v = float(np.linalg.norm(session.plant.data.sensordata[6:9]))
    rt = f"{rtf:.2f}" + ("" if rtf >= 0.995 else " (slow)")
    status = {
        "law": f"{session.law}, bounds {'on' if session.bounds_on else 'off'}, K x {session.k_scale:.3g}",
        "status": out.status.name + (" (paused)" if session.paused else ""),
        "force": f"{np.linalg.norm(out.f_ext):.1f} N",
        "TCP": f"{1e3 * excess:.2f} mm past, {v:.3f} / {c.speed_limit:.2f} m/s",
        "solve": f"{out.mpic_info.solve_time_us:.0f} us, real time {rt}",
    }
    # The keys as a two-line strip along the bottom edge, below the table, not a column over the scene.
    short = [f"{name} {what.split(' (')[0]}" for name, what in KEYS.values()]
    half = (len(short) + 1) // 2
    keys = "   ".join(short[:half]) + "\n" + "   ".join(short[half:]) + "   Ctrl+right-drag: push the tool"
    small = mujoco.mjtFontScale.mjFONTSCALE_100
    return [(small, mujoco.mjtGridPos.mjGRID_TOPLEFT, "\n".join(status), "\n".join(status.values())),
            (small, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT, keys, "")]


def camera_view(session: Session) -> tuple[np.ndarray, float]:
    """Where the viewer looks and from how far [m]: the sphere around the arm's bodies, the TCP and the task's origin
    (the bounds' planes are drawn about it, 0.15 m out) seen whole within the vertical field of view."""
    data, model = session.plant.data, session.plant.model
    points = np.vstack([data.xpos, session.plant.data.site_xpos[session.plant.tcp_site],
                        np.asarray(session.scenario.task.origin, dtype=float)])
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = float(np.linalg.norm(points - centre, axis=1).max()) + 0.15
    half_fov = math.radians(float(model.vis.global_.fovy)) / 2.0
    return centre, radius / math.sin(half_fov)


def play(scenario: Scenario, law: str, out: Path, hold: bool = False, duration: float | None = None,
         pushes: list[ScriptedPush] | None = None, status_every: float = 1.0, mcap: bool = False) -> RunResult:
    """The interactive session, until the window closes (or `duration` simulated seconds); writes the record."""
    import mujoco.viewer

    check_display()
    session = Session(scenario, law, hold)
    pushes = pushes or []
    viewer = mujoco.viewer.launch_passive(session.plant.model, session.plant.data, key_callback=session.key,
                                          show_left_ui=False, show_right_ui=False)
    viewer.cam.lookat[:], viewer.cam.distance = camera_view(session)
    viewer.cam.azimuth, viewer.cam.elevation = CAMERA_AZIMUTH, CAMERA_ELEVATION
    period = session.period
    print(f"playing {scenario.name} with {law}: Ctrl + right-drag on the tool pushes it; close the window to stop",
          flush=True)
    start = time.perf_counter()
    paused_wall = 0.0
    window = [(start, 0)]
    rtf = 1.0
    next_status = status_every
    max_lag = 0.0  # how far the loop fell behind the wall clock [s]
    sync_every = max(1, int(round(1.0 / (60.0 * period))))
    viewer_force = np.zeros(3)
    # The overlay from its own thread: set_texts waits for the frame being drawn (70 ms with software GL), which
    # the control loop must not.
    shown = {"rtf": 1.0, "stop": False}

    def overlay() -> None:
        while not shown["stop"] and viewer.is_running():
            viewer.set_texts(_overlay(session, shown["rtf"]))
            time.sleep(0.2)

    texts = threading.Thread(target=overlay, daemon=True)
    texts.start()
    try:
        while viewer.is_running() and (duration is None or session.k * period < duration - 1e-9):
            if session.paused:
                t0 = time.perf_counter()
                viewer.sync()
                time.sleep(0.02)
                paused_wall += time.perf_counter() - t0
                continue
            t = session.k * period
            extra = sum((p.force for p in pushes if p.start <= t < p.start + p.duration), np.zeros(3))
            if session.k % sync_every == 0:
                # The viewer's perturbation into the applied forces (it zeroes them first), about 60 times a
                # second: each sync waits for the frame being drawn, so not every period.
                viewer.sync()
                viewer_force = session.plant.data.xfrc_applied[session.plant.tool_body, :3].copy()
            session.plant.data.xfrc_applied[session.plant.tool_body, :3] = viewer_force
            session.step(extra)
            # Paced to the wall clock: ahead of it, wait; behind it, run on and show the real-time factor.
            now = time.perf_counter()
            ahead = session.k * period - (now - start - paused_wall)
            if ahead > 0.002:
                time.sleep(ahead)
            elif -ahead > max_lag:
                max_lag = -ahead
            if session.k % 25 == 0:
                now = time.perf_counter()
                window.append((now - paused_wall, session.k))
                if len(window) > 20:
                    window.pop(0)
                (w0, k0), (w1, k1) = window[0], window[-1]
                shown["rtf"] = rtf = (k1 - k0) * period / (w1 - w0) if w1 > w0 else 1.0
                with viewer.lock():
                    _scene(session, viewer.user_scn)
            if session.k * period >= next_status - 1e-9:
                next_status += status_every
                o = session.out
                print(f"t={session.k * period:.1f} s rtf={rtf:.2f} law={session.law} status={o.status.name} "
                      f"f=[{o.f_ext[0]:.1f}, {o.f_ext[1]:.1f}, {o.f_ext[2]:.1f}] N", flush=True)
    finally:
        wall = time.perf_counter() - start - paused_wall  # the session's, not the overlay thread's last frame
        shown["stop"] = True
        texts.join(timeout=1.0)
        result = session.result(wall)
        result.summary["played"]["max_lag_s"] = max_lag
        result.save(out)
        if mcap:
            from mpic.report.mcap_log import write_mcap

            write_mcap(result.log, out / "log.mcap", list(session.robot.joint_names))
        viewer.close()
    print(f"written to {out} (real-time factor {result.summary['played']['real_time_factor']:.2f})", flush=True)
    return result
