"""The simulated FR3 that `mpic franka --sim` drives: franky-sim's MuJoCo FR3 behind the libfranka network protocol,
run in a process of its own (a pylibfranka client and a server in one process deadlock), with what a test of an
interaction controller needs around it:

- a table under the task plane, as far below it as the fingertips reach below the TCP (so that the hand touches it
  with the TCP on the plane);
- the scenario's person, applied at the TCP from the server side (xfrc_applied on the hand), on the server's clock
  from the cycle torque control starts;
- link-side joint torques in tau_J, as the FR3's joint torque sensors give them (franky-sim reports the torque it
  applied; here the joints' friction, damping and the rotors' inertia are taken off it, which a sensor behind the
  gear does not see);
- the ground truth of every tick: the TCP, the person's and the table's force, the torque applied, and whether a
  fresh command had arrived for it (the client's late cycles), written to an .npz when the server stops.

Run as ``python -m mpic.franka.sim_server SPEC.json``; it prints ``ready HOSTNAME REACH`` once clients may connect and
stops on SIGTERM or SIGINT, once no command came for ``idle_stop_s`` after torque control began, or once the process
that started it is gone."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from mpic.sim.plant import link_side_torque

TCP_IN_HAND = np.array([0.0, 0.0, 0.1034])  # the FR3's default TCP (libfranka's F_T_EE), hand frame [m]


class GroundTruth:
    """One row per simulator tick while torque control runs."""

    def __init__(self, capacity: int, dof: int = 7):
        self.t = np.zeros(capacity)
        self.tcp = np.zeros((capacity, 3))
        self.f_human = np.zeros((capacity, 3))
        self.f_table = np.zeros((capacity, 3))
        self.tau_applied = np.zeros((capacity, dof))
        self.tau_link = np.zeros((capacity, dof))
        self.q = np.zeros((capacity, dof))
        self.fresh = np.zeros(capacity, dtype=bool)
        self.wall = np.zeros(capacity)
        self.n = 0

    def save(self, path: Path, started_wall: float) -> None:
        n = self.n
        np.savez(path, t=self.t[:n], tcp=self.tcp[:n], f_human=self.f_human[:n], f_table=self.f_table[:n],
                 tau_applied=self.tau_applied[:n], tau_link=self.tau_link[:n], q=self.q[:n], fresh=self.fresh[:n],
                 wall=self.wall[:n] - started_wall)


def add_table(sim, height: float, centre: tuple[float, float], half: tuple[float, float]) -> None:
    """A rigid table whose top is at `height` [m] (the task plane), centred at `centre` (x, y) [m]."""
    ET.SubElement(sim.worldbody, "geom", name="table", type="box",
                  pos=f"{centre[0]} {centre[1]} {height - 0.025}", size=f"{half[0]} {half[1]} 0.025",
                  rgba="0.55 0.45 0.35 1", friction="0.3 0.005 0.0001", solref="0.002 1")


def hand_reach(q: list[float], width: float = 0.04) -> float:
    """How far below the TCP the hand's collision geometry reaches with the arm at q, the fingers `width` apart [m]:
    the table is put that far below the task plane, so that the fingertips, not the TCP, touch it there."""
    import franky_sim

    assets = Path(franky_sim.__file__).resolve().parent / "assets"
    root = ET.parse(assets / "fr3.xml").getroot()
    root.find("compiler").set("meshdir", str(assets / "meshes"))
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    data = mujoco.MjData(model)
    joint = lambda name: model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]  # noqa: E731
    for i, value in enumerate(q):
        data.qpos[joint(f"fr3_joint{i + 1}")] = value
    for name in ("finger_joint1", "finger_joint2"):
        data.qpos[joint(name)] = width / 2.0
    mujoco.mj_forward(model, data)
    body = lambda name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)  # noqa: E731
    hand = body("hand")
    tcp = data.xpos[hand] + data.xmat[hand].reshape(3, 3) @ TCP_IN_HAND
    parts = {hand, body("left_finger"), body("right_finger")}
    corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3)
    lowest = np.inf
    for g in range(model.ngeom):
        if model.geom_bodyid[g] not in parts or (model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0):
            continue
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:  # its vertices (in the geom's frame once compiled)
            mesh = model.geom_dataid[g]
            local = model.mesh_vert[model.mesh_vertadr[mesh]:model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]]
        else:  # a primitive: its bounding box (exact for the fingertip pads' boxes)
            local = model.geom_aabb[g, :3] + corners * model.geom_aabb[g, 3:]
        points = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
        lowest = min(lowest, float(points[:, 2].min()))
    return float(tcp[2] - lowest)


def serve(spec: dict) -> int:
    import franky_sim
    from franky_sim.mujoco_simulator import MujocoSimulator

    sim = MujocoSimulator(enable_visualization=False)
    sim.init()
    table = spec.get("table")
    reach = 0.0
    if table is not None:
        reach = hand_reach(spec["initial_q"])
        add_table(sim, table["height"] - reach, tuple(table["centre"]), tuple(table["half_size"]))
    robot = sim.add_robot(initial_q=tuple(spec["initial_q"]))
    human = np.asarray(spec.get("human", np.zeros((0, 3))), dtype=float).reshape(-1, 3)
    capacity = int(spec.get("max_ticks", 600_000))
    truth = GroundTruth(capacity)
    state = {"start": None, "tick": 0, "fresh": False, "last_fresh_wall": None, "stop": False}

    original_torque_control = robot.torque_control

    def torque_control(torques, has_new_command=True):
        # Also the robot's own joint-position hold calls this (idle); only a tick in torque-control mode counts.
        if torque_mode():
            state["fresh"] = bool(has_new_command)
            state["torque"] = True
            if state["start"] is None:
                state["start"] = state["tick"]
            if has_new_command:
                state["last_fresh_wall"] = time.perf_counter()
        original_torque_control(torques, has_new_command)

    def torque_mode() -> bool:
        # franky-sim keeps the mode private (FrankaRobotServer.__control_mode; the version is pinned); reading it is
        # cheaper per tick than its public robot_state, which computes the whole state.
        rs = robot.server
        return rs is not None and rs._FrankaRobotServer__control_mode.name == "TORQUE"

    robot.torque_control = torque_control
    original_get_state = robot._get_state
    link = {"tau": None}

    def get_state():
        s = original_get_state()
        if link["tau"] is None:
            return s
        return type(s)(q=s.q, dq=s.dq, tau_j=tuple(float(x) for x in link["tau"]))

    robot._get_state = get_state
    hand = tcp_body = None

    def pre_step(_sim):
        nonlocal hand, tcp_body
        data, model = sim.data, sim.model
        if hand is None:
            hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0_hand")
            tcp_body = hand
        data.xfrc_applied[hand] = 0.0
        if state["start"] is None:
            return
        k = state["tick"] - state["start"]
        f = human[k] if k < len(human) else np.zeros(3)
        if np.any(f):
            R = data.xmat[tcp_body].reshape(3, 3)
            point = data.xpos[tcp_body] + R @ TCP_IN_HAND
            data.xfrc_applied[hand, :3] = f
            data.xfrc_applied[hand, 3:] = np.cross(point - data.xipos[hand], f)
        state["f"] = f

    table_id = None

    original_post_step = robot._post_step

    def robot_post_step():
        # Before the robot's own post-step reads its state: tau_J of the step just taken.
        # franky-sim drives the motors through qfrc_applied.
        link["tau"] = link_side_torque(sim.model, sim.data, sim.data.qfrc_applied)[robot._dof_addrs]
        original_post_step()

    robot._post_step = robot_post_step

    def post_step(_sim):
        nonlocal table_id
        data, model = sim.data, sim.model
        applied = np.array(robot._applied_torques)
        state["tick"] += 1
        torque, state["torque"] = state.get("torque", False), False
        if not torque or truth.n >= capacity:
            return  # only the ticks under torque control
        if table_id is None:
            table_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table")
        f_table = np.zeros(3)
        if table_id >= 0:
            wrench = np.zeros(6)
            for i in range(data.ncon):
                c = data.contact[i]
                if table_id in (c.geom1, c.geom2):
                    mujoco.mj_contactForce(model, data, i, wrench)
                    f_world = c.frame.reshape(3, 3).T @ wrench[:3]  # on geom2 from geom1
                    f_table += f_world if c.geom1 == table_id else -f_world
        i = truth.n
        R = data.xmat[tcp_body].reshape(3, 3)
        truth.t[i] = (state["tick"] - state["start"]) * 0.001
        truth.tcp[i] = data.xpos[tcp_body] + R @ TCP_IN_HAND
        truth.f_human[i] = state.get("f", np.zeros(3))
        truth.f_table[i] = f_table
        truth.tau_applied[i] = applied
        truth.tau_link[i] = link["tau"]
        truth.q[i] = [data.qpos[a] for a in robot._qpos_addrs]
        truth.fresh[i] = state["fresh"]
        truth.wall[i] = time.perf_counter()
        truth.n += 1

    sim.register_pre_step_callback(pre_step)
    sim.register_post_step_callback(post_step)

    def stop(_signum, _frame):
        state["stop"] = True

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    idle_stop = float(spec.get("idle_stop_s", 5.0))
    hostname = spec.get("hostname")
    kwargs = {"hostname_candidates": [hostname]} if hostname else {}
    started_wall = time.perf_counter()
    parent = os.getppid()
    with franky_sim.SimulationServer(sim, **kwargs) as server:
        print(f"ready {robot.hostname} {reach:.6f}", flush=True)
        while not state["stop"]:
            server.run_once(True)
            last = state["last_fresh_wall"]
            if last is not None and time.perf_counter() - last > idle_stop:
                break  # the client has gone
            if state["tick"] % 500 == 0 and os.getppid() != parent:
                break  # the process that started it has gone (killed): no orphan server
    sim.cleanup()
    truth.save(Path(spec["truth"]), started_wall)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m mpic.franka.sim_server SPEC.json", file=sys.stderr)
        return 2
    spec = json.loads(Path(argv[0]).read_text())
    return serve(spec)


if __name__ == "__main__":
    sys.exit(main())
