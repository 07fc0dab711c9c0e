"""`mpic play` under Xvfb: a scripted perturbation on the tool body (as the viewer's mouse force) into the
bound, the record it writes, the sensor path read back, and a screenshot of the virtual screen."""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
import sys
import time

import numpy as np
import pytest

XVFB = shutil.which("xvfb-run")


def read_xwd(path) -> np.ndarray:
    """An XWD screen dump (what Xvfb -fbdir writes) as an RGB array (ZPixmap, 24-bit depth, 32 bits a pixel)."""
    raw = path.read_bytes()
    header = struct.unpack(">25I", raw[:100])
    header_size, _version, fmt, depth, width, height = header[:6]
    byte_order, bits_per_pixel, bytes_per_line, ncolors = header[7], header[11], header[12], header[19]
    assert fmt == 2 and depth == 24 and bits_per_pixel == 32, header
    start = header_size + 12 * ncolors
    pixels = np.frombuffer(raw[start:start + bytes_per_line * height], dtype=np.uint8).reshape(height, -1, 4)
    pixels = pixels[:, :width]
    return pixels[..., [2, 1, 0]] if byte_order == 0 else pixels[..., [1, 2, 3]]


@pytest.mark.skipif(XVFB is None, reason="xvfb-run is not installed (make sysdeps installs it)")
def test_play_under_xvfb_holds_the_bound_and_writes_its_record(tmp_path):
    fb = tmp_path / "fb"
    fb.mkdir()
    out = tmp_path / "session"
    # A 30 N push along +x from 1 s for 2.5 s: the start is 6 cm inside p_x <= 0.01 m, K_x = 500 N/m, so it
    # drives the arm onto the bound and beyond, were the bound not there.
    cmd = [XVFB, "-a", "-s", f"-screen 0 1024x768x24 -fbdir {fb}", sys.executable, "-m", "mpic", "play",
           "rectangle_hri", "--hold", "--duration", "5", "--push", "1.0,2.5,30,0,0", "--out", str(out), "--mcap"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    shot = None
    lines = []
    deadline = time.time() + 240
    for line in p.stdout:
        lines.append(line)
        if line.startswith("t=3.0") and shot is None:  # pushed onto the bound: the screen as it is now
            shot = read_xwd(fb / "Xvfb_screen0")
        if time.time() > deadline:
            break
    p.wait(timeout=60)
    assert p.returncode == 0, "".join(lines) + p.stderr.read()
    assert shot is not None, "".join(lines)
    from test_mcap import read

    recorded = read(out / "log.mcap")  # the session as ROS 2 messages too, every cycle of its log
    assert len(recorded["/joint_states"]) == len(np.load(out / "log.npz")["t"]) > 2000
    from PIL import Image

    Image.fromarray(shot).save(tmp_path / "screen.png")
    # Not a blank frame: the arm, the floor and the overlay make many colours; the bound is a red wall.
    assert len(np.unique(shot.reshape(-1, 3)[::7], axis=0)) > 200
    r, g, b = (shot[..., i].astype(int) for i in range(3))
    assert ((r > 1.6 * g + 10) & (r > 1.6 * b + 10)).sum() > 2000  # the translucent red bound (7800 measured)

    summary = json.loads((out / "summary.json").read_text())
    log = np.load(out / "log.npz")
    assert summary["max_commanded_bound_excess_m"] <= 1e-9
    assert summary["max_tcp_position_excess_m"] < 1e-3
    assert summary["played"]["real_time_factor"] > 0  # recorded; real time is a benchmark's to show
    # The sensor path, read back: the force on the tool body reaches the controller as the same force, in the
    # base frame, signs included (the tare removed the tool's weight; noise and the contact aside).
    t = log["t"]
    during = (t > 1.5) & (t < 3.4)
    assert np.allclose(log["f_human"][during], [30.0, 0.0, 0.0])
    f = log["f_ext"][during]
    contact = log["f_true"][during] - log["f_human"][during]
    assert np.abs(f[:, 0] - 30.0 - contact[:, 0]).max() < 2.0, np.abs(f[:, 0] - 30.0 - contact[:, 0]).max()
    assert np.abs(f.mean(axis=0)[:2] - [30.0, 0.0] - contact.mean(axis=0)[:2]).max() < 0.5
    after = t > 4.0
    assert np.linalg.norm(log["f_ext"][after], axis=1).max() < 5.0  # let go: nothing left over


def test_play_without_a_display_is_one_line(tmp_path):
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([sys.executable, "-m", "mpic", "play", "--out", str(tmp_path)], capture_output=True, text=True,
                       env=env)
    assert p.returncode == 2 and "xvfb-run -a mpic play" in p.stderr and "mpic run" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


def test_play_bad_push_is_one_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "mpic", "play", "--push", "1,2,3", "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--push '1,2,3'" in p.stderr and "Traceback" not in p.stderr


def test_play_keys_switch_bumplessly_without_a_viewer():
    # The session's loop and keys without the viewer: the law switch and the stiffness step rebuild the
    # controller from the measured state and the torque applied last, so the torque does not jump.
    from mpic.play import Session
    from mpic.sim.scenario import load_scenario

    s = Session(load_scenario("rectangle_hri", overrides=["human=[]"]), "mpic", hold=True)
    for _ in range(250):
        s.step()
    tcp = s.plant.tcp_site
    for code, check in ((260, lambda: s.law == "impedance"), (266, lambda: abs(s.k_scale - 1.25) < 1e-12),
                        (269, lambda: not s.bounds_on), (260, lambda: s.law == "clamped_impedance")):
        tau, p0 = s.out.tau.copy(), s.plant.data.site_xpos[tcp].copy()
        s.key(code)
        s.step()
        assert check()
        assert np.abs(s.out.tau - tau).max() < 1.0, (code, s.out.tau - tau)  # measured <= 0.35 N m
        moved = 0.0
        for _ in range(100):  # keys 0.2 s apart: the arm does not jump (measured <= 0.51 mm, 7 mm/s)
            s.step()
            moved = max(moved, float(np.linalg.norm(s.plant.data.site_xpos[tcp] - p0)))
            assert np.linalg.norm(s.plant.data.sensordata[6:9]) < 0.02
        assert moved < 1e-3, (code, moved)
    assert np.isinf(np.asarray(s.user_constraints.position_upper)).all()
    k_before = s.k
    s.key(268)  # reset to the start pose: time goes on
    s.step()
    assert s.k == k_before + 1 and len(s.events) == 5
    s.key(32)
    assert s.paused
    result = s.result(wall=1.0)
    assert set(result.log["law_index"]) == {0.0, 1.0, 2.0} and result.summary["played"]["events"]


def test_play_session_runs_a_seven_joint_arm():
    from mpic.play import Session
    from mpic.sim.scenario import load_scenario

    s = Session(load_scenario("rectangle_hri", overrides=["human=[]", "robot.urdf=panda"]), "mpic", hold=True)
    for _ in range(200):
        s.step()
    s.key(266)  # the stiffness step rebuilds the controller for the 7 joints
    for _ in range(100):
        s.step()
    assert s.out.tau.shape == (7,) and np.isfinite(s.out.tau).all()
    assert s.result(wall=1.0).log["q"].shape[1] == 7


def test_play_frames_the_whole_arm_and_the_task_and_keeps_the_keys_out_of_the_status():
    # The camera's view cone (the vertical field of view, the narrower one) holds every body of the arm, the TCP
    # and the task's origin; the status panel is short and the keys have their own panel.
    import math

    import mujoco
    from mpic.play import CAMERA_AZIMUTH, CAMERA_ELEVATION, KEYS, Session, _overlay, camera_view
    from mpic.sim.scenario import load_scenario

    for name, arm in (("rectangle_hri", "ur5"), ("rectangle_free", "panda")):
        s = Session(load_scenario(name, overrides=["human=[]", f"robot.urdf={arm}"]), "mpic", hold=True)
        s.step()
        lookat, distance = camera_view(s)
        az, el = math.radians(CAMERA_AZIMUTH), math.radians(CAMERA_ELEVATION)
        forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        eye = lookat - distance * forward
        half_fov = math.radians(float(s.plant.model.vis.global_.fovy)) / 2.0
        points = np.vstack([s.plant.data.xpos[1:], s.plant.data.site_xpos[s.plant.tcp_site], s.scenario.task.origin])
        for x in points:
            d = x - eye
            assert math.acos(np.clip(d @ forward / np.linalg.norm(d), -1, 1)) < half_fov, (name, x)
        texts = _overlay(s, 1.0)
        assert [t[1] for t in texts] == [mujoco.mjtGridPos.mjGRID_TOPLEFT, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT]
        assert texts[0][2].count("\n") <= 5 and all(name not in texts[0][2] for name, _ in KEYS.values())
        assert texts[1][2].count("\n") == 1 and all(name in texts[1][2] for name, _ in KEYS.values())
