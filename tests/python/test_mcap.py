"""`mpic run --mcap`: the log as MCAP with ROS 2 messages, read back by another library (the mcap reader and rosbags'
own ROS 2 type store), every topic every cycle, equal to log.npz."""

import subprocess
import sys

import numpy as np
from mcap.reader import make_reader
from mpic.report.mcap_log import TOPICS
from rosbags.typesys import Stores, get_typestore


def read(path) -> dict[str, list]:
    store = get_typestore(Stores.ROS2_HUMBLE)
    messages: dict[str, list] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            msg = store.deserialize_cdr(message.data, schema.name)
            messages.setdefault(channel.topic, []).append((message.log_time, msg))
    return messages


def test_run_writes_an_mcap_that_rosbags_reads_back_as_the_log(tmp_path):
    subprocess.run([sys.executable, "-m", "mpic", "run", "rectangle_hri", "--quick", "--law", "mpic", "--mcap",
                    "--set", "task.duration=1.0", "--out", str(tmp_path)], check=True, capture_output=True, text=True)
    run = tmp_path / "rectangle_hri" / "mpic"
    log = dict(np.load(run / "log.npz"))
    messages = read(run / "log.mcap")
    n = len(log["t"])
    assert set(messages) == set(TOPICS)
    assert all(len(m) == n for m in messages.values())
    joints = messages["/joint_states"]
    assert list(joints[0][1].name) == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                       "wrist_2_joint", "wrist_3_joint"]
    np.testing.assert_array_equal(np.array([m.position for _, m in joints]), log["q"])
    np.testing.assert_array_equal(np.array([m.effort for _, m in joints]), log["tau"])
    stamps = np.array([t for t, _ in joints]) * 1e-9
    np.testing.assert_allclose(stamps, log["t"], atol=1e-9)
    header = joints[-1][1].header
    assert header.frame_id == "base" and abs(header.stamp.sec + 1e-9 * header.stamp.nanosec - log["t"][-1]) < 1e-9
    force = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for _, m in messages["/wrench/measured"]])
    np.testing.assert_array_equal(force, log["f_ext"])
    command = np.array([[m.point.x, m.point.y, m.point.z] for _, m in messages["/point/command"]])
    np.testing.assert_array_equal(command, log["p_c"])
    status = messages["/controller/status"][-1][1]
    assert status.name == "mpic" and status.message in ("ok", "invalid_input", "torque_saturated", "recovering")
    assert {v.key for v in status.values} == {"mpic_status", "fault_reason", "solve_time_us", "update_time_us"}
