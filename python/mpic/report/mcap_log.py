"""A run's log as an MCAP file with ROS 2 message types, so it opens in Foxglove or PlotJuggler beside a real robot's
bag: joint states, the wrench the controller used and the true one, the reference, the command and the TCP, and the
controller's status, every cycle, stamped with the run's time.

    write_mcap(log, path, joint_names)     # log: the dict of log.npz (mpic.sim.runner), path: a .mcap file
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap_ros2.writer import Writer

SEPARATOR = "=" * 80
# The ROS 2 message definitions used (as ros2msg text: the type, then each type it uses).
TIME = "int32 sec\nuint32 nanosec"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id"
VECTOR3 = "float64 x\nfloat64 y\nfloat64 z"
DEFINITIONS = {
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort",
        {"std_msgs/Header": HEADER, "builtin_interfaces/Time": TIME}),
    "geometry_msgs/msg/WrenchStamped": (
        "std_msgs/Header header\ngeometry_msgs/Wrench wrench",
        {"std_msgs/Header": HEADER, "builtin_interfaces/Time": TIME,
         "geometry_msgs/Wrench": "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque",
         "geometry_msgs/Vector3": VECTOR3}),
    "geometry_msgs/msg/PointStamped": (
        "std_msgs/Header header\ngeometry_msgs/Point point",
        {"std_msgs/Header": HEADER, "builtin_interfaces/Time": TIME, "geometry_msgs/Point": VECTOR3}),
    "diagnostic_msgs/msg/DiagnosticStatus": (
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\n"
        "string hardware_id\ndiagnostic_msgs/KeyValue[] values",
        {"diagnostic_msgs/KeyValue": "string key\nstring value"}),
}
# topic: (message type, what it carries)
TOPICS = {
    "/joint_states": ("sensor_msgs/msg/JointState", "q, q̇ of the arm and the torque applied (τ)"),
    "/wrench/measured": ("geometry_msgs/msg/WrenchStamped", "the wrench the controller used (f_ext, m_ext: base "
                         "axes, at the TCP)"),
    "/wrench/true": ("geometry_msgs/msg/WrenchStamped", "the true force on the tool (simulation only)"),
    "/point/reference": ("geometry_msgs/msg/PointStamped", "p_d"),
    "/point/command": ("geometry_msgs/msg/PointStamped", "p_c"),
    "/point/tcp": ("geometry_msgs/msg/PointStamped", "the arm's TCP"),
    "/controller/status": ("diagnostic_msgs/msg/DiagnosticStatus", "ControllerStatus, the MPIC's status, the fault "
                           "reason, the solve and update times"),
}


def msgdef(datatype: str) -> str:
    root, uses = DEFINITIONS[datatype]
    return root + "".join(f"\n{SEPARATOR}\nMSG: {name}\n{text}" for name, text in uses.items())


def _header(stamp_ns: int, frame: str) -> dict:
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame}


def _vector(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def write_mcap(log: dict, path: Path, joint_names: list[str] | None = None, frame: str = "base") -> Path:
    """Writes `log` (the columns of log.npz) to `path` as MCAP with ROS 2 messages (TOPICS), one of each per cycle."""
    from mpic._core import ControllerStatus, FaultReason, Status

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.asarray(log["t"], dtype=float)
    n_joints = np.asarray(log["q"]).shape[1]
    names = list(joint_names) if joint_names is not None else [f"joint_{i + 1}" for i in range(n_joints)]
    controller_status = {int(m.value): name for name, m in ControllerStatus.__members__.items()}
    mpic_status = {int(m.value): name for name, m in Status.__members__.items()}
    fault = {int(m.value): name for name, m in FaultReason.__members__.items()}
    with open(path, "wb") as stream:
        writer = Writer(stream)
        schemas = {datatype: writer.register_msgdef(datatype, msgdef(datatype)) for datatype in DEFINITIONS}
        has_truth = "f_true" in log
        for k, tk in enumerate(t):
            stamp = int(round(tk * 1e9))
            header = _header(stamp, frame)

            def put(topic, message, stamp=stamp):
                writer.write_message(topic, schemas[TOPICS[topic][0]], message, log_time=stamp, publish_time=stamp)

            put("/joint_states", {"header": header, "name": names, "position": log["q"][k].tolist(),
                                  "velocity": log["qd"][k].tolist(), "effort": log["tau"][k].tolist()})
            put("/wrench/measured", {"header": header, "wrench": {"force": _vector(log["f_ext"][k]),
                                                                  "torque": _vector(log["m_ext"][k])}})
            if has_truth:
                put("/wrench/true", {"header": header, "wrench": {"force": _vector(log["f_true"][k]),
                                                                  "torque": _vector((0.0, 0.0, 0.0))}})
            put("/point/reference", {"header": header, "point": _vector(log["p_d"][k])})
            put("/point/command", {"header": header, "point": _vector(log["p_c"][k])})
            put("/point/tcp", {"header": header, "point": _vector(log["p"][k])})
            status = int(log["status"][k])
            level = 2 if controller_status.get(status) == "fault" else 0 if controller_status.get(status) == "ok" else 1
            put("/controller/status", {
                "level": level, "name": "mpic", "message": controller_status.get(status, str(status)),
                "hardware_id": "", "values": [
                    {"key": "mpic_status", "value": mpic_status.get(int(log["mpic_status"][k]), "?")},
                    {"key": "fault_reason", "value": fault.get(int(log["fault_reason"][k]), "?")},
                    {"key": "solve_time_us", "value": f"{float(log['solve_time_us'][k]):.2f}"},
                    {"key": "update_time_us", "value": f"{float(log['update_time_us'][k]):.2f}"}]})
        writer.finish()
    return path
