"""The closed loop of a run: each cycle the plant read (faults injected), the limits that move fed, one controller
update, the torque and the person's force applied, the plant stepped a period; what it recorded."""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np

from mpic._core import ControllerOutput
from mpic.api import Controller
from mpic.sim.faults import FaultInjector
from mpic.sim.human import force_profile
from mpic.sim.plant import MujocoPlant
from mpic.sim.scenario import Scenario
from mpic.sim.setup import TOOL_DOWN, Reference, impedance_targets


@dataclass
class Trace:
    """What the closed loop recorded, one row per cycle."""

    rows: np.ndarray  # ControllerOutput.log_row() per cycle
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_meas: np.ndarray
    p: np.ndarray
    v: np.ndarray
    f_true: np.ndarray
    human: np.ndarray
    wall: float
    wall_levels: np.ndarray  # (n, walls) the level each command had to keep (step 1), base frame [m]
    wall_now: np.ndarray  # (n, walls) the level at the start of each cycle, what the TCP is held to [m]
    human_points: np.ndarray  # (n, 3 people) tracked points, base frame [m]


class MovingLimits:
    """A scenario's limits that move, fed to the controller cycle by cycle: the walls' levels (over the horizon
    when they have a preview) into reference.limits, the people's points (and velocities) into
    reference.human_points, the impedance changes at their cycle. Records what it fed."""

    def __init__(self, scenario: Scenario, controller: Controller):
        self.scenario, self.period, self.horizon = scenario, controller.period, controller.horizon
        self.origin = np.asarray(scenario.task.origin, dtype=float)
        c = controller.parameters.mpic.constraints
        # The fields the walls move, as configured (base frame), (3, Np); each cycle overwrites the walls' rows.
        self.fields = {w.bound: np.ascontiguousarray(np.tile(np.asarray(getattr(c, w.bound))[:, None],
                                                             (1, self.horizon))) for w in scenario.walls}
        self.changes: dict[int, list] = {}
        for ch, imp in impedance_targets(scenario, controller.parameters):
            self.changes.setdefault(int(round(ch.time / self.period)), []).append((imp, ch.ramp))
        self.levels, self.now, self.points = [], [], []

    def apply(self, k: int, controller: Controller, reference) -> None:
        s, Ts = self.scenario, self.period
        if s.walls:
            steps = (k + np.arange(1, self.horizon + 1)) * Ts
            level_step1, level_now = [], []
            for w in s.walls:
                lv = w.level(steps) + self.origin[w.axis]
                now = float(w.level(np.array([k * Ts]))[0] + self.origin[w.axis])
                self.fields[w.bound][w.axis, :] = lv if w.preview else now
                level_step1.append(lv[0])
                level_now.append(now)
            for name, value in self.fields.items():
                setattr(reference.limits, name, value)
            self.levels.append(level_step1)
            self.now.append(level_now)
        if s.people:
            t = np.array([k * Ts])
            pts = np.stack([pp.position(t)[0] + self.origin for pp in s.people], axis=1)
            reference.human_points = np.ascontiguousarray(pts)
            if s.people[0].tracked_velocity:
                reference.human_velocities = np.ascontiguousarray(
                    np.stack([pp.velocity(t)[0] for pp in s.people], axis=1))
            self.points.append(pts.T.reshape(-1))
        for imp, ramp in self.changes.get(k, ()):
            controller.set_impedance(imp, ramp)

    def record(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wall levels at step 1, wall levels now, people's points) for the first n cycles."""
        def arr(rows, width):
            return np.asarray(rows[:n], dtype=float).reshape(n, width) if width else np.zeros((n, 0))
        walls, people = len(self.scenario.walls), 3 * len(self.scenario.people)
        return arr(self.levels, walls), arr(self.now, walls), arr(self.points, people)


def simulate(scenario: Scenario, controller: Controller, plant: MujocoPlant, ref: Reference,
             progress=None) -> Trace:
    """The closed loop: read the plant (faults injected), one controller update, apply the torque and the
    human's force, step the plant a period."""
    period, horizon, n = controller.period, controller.horizon, len(ref.t)
    reference, out = controller.make_reference(), ControllerOutput()
    reference.R_d = TOOL_DOWN
    substeps = int(round(period / scenario.plant.timestep))
    human = force_profile(scenario.human, ref.t)
    dof = controller.model.dof
    rows = np.zeros((n, sum(width for _, width, _, _ in ControllerOutput.log_layout(dof))))
    q_meas = np.zeros((n, dof))
    faults = FaultInjector(scenario.faults, ref.t)
    q_log, qd_log, qdd_log = np.zeros((n, dof)), np.zeros((n, dof)), np.zeros((n, dof))
    p_log, v_log = np.zeros((n, 3)), np.zeros((n, 3))
    f_true = np.zeros((n, 3))
    data, model, tcp_site = plant.data, plant.model, plant.tcp_site
    qadr, dadr = plant.qpos_index, plant.qvel_index
    noise = plant.sensor_noise(n)  # drawn up front: the same samples whatever the loop costs
    ref_p, ref_v, ref_a = reference.p_d, reference.v_d, reference.a_d  # views onto the C++ reference
    pushing = np.any(human != 0.0, axis=1)
    moving = MovingLimits(scenario, controller)
    update = controller.update
    # With the momentum observer as the wrench source, the arm's link-side joint torques are measured as a Franka's
    # joint-torque sensors do (the last physics step's); the F/T sensor is then not read by the controller.
    wrench = controller.parameters.wrench
    link_sensed = wrench.source.name == "observer" and wrench.observer_measured_torque
    tau_link = np.asarray(data.ctrl, dtype=float).copy()  # the holding torque, the arm still
    wall = time.perf_counter()
    for k in range(n):
        q, qd = data.qpos[qadr], data.qvel[dadr]
        q_log[k], qd_log[k] = q, qd
        p_log[k] = data.site_xpos[tcp_site]
        v_log[k] = data.sensordata[6:9]
        ref_p[:], ref_v[:], ref_a[:] = ref.P[:, k:k + horizon], ref.V[:, k:k + horizon], ref.A[:, k:k + horizon]
        q_in, qd_in, w_in = faults.apply(k, q, qd, plant.read_wrench(noise[k]))
        q_meas[k] = q_in
        moving.apply(k, controller, reference)
        if link_sensed:
            update(k * period, q_in, qd_in, w_in, tau_link, reference, out)
        else:
            update(k * period, q_in, qd_in, w_in, reference, out)
        rows[k] = out.log_row()
        if data.ncon:
            f_true[k] = plant.contact_force()
        if pushing[k] or (k and pushing[k - 1]):  # (the last one clears the push)
            plant.apply_human(human[k])
        data.ctrl[:] = out.tau
        mujoco.mj_step(model, data, substeps)
        if link_sensed:
            tau_link = plant.link_torque()
        qdd_log[k] = data.qacc[dadr]
        if progress is not None and k % 500 == 0:
            progress(k, n)
    wall = time.perf_counter() - wall
    return Trace(rows, q_log, qd_log, qdd_log, q_meas, p_log, v_log, f_true + human, human, wall,
                 *moving.record(n))
