"""A short GIF of a run, replayed from its log with MuJoCo's offscreen renderer (EGL).

Run as a separate process (`python -m mpic.report.video SCENARIO LAW LOG.npz OUT.gif`) with
MUJOCO_GL=egl, so that a machine without EGL only loses the video, never the report.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np


def render_gif(scenario_name: str, law: str, log_path: Path, out: Path, start: float, stop: float,
               fps: float = 12.5, size: tuple[int, int] = (360, 480), overrides: tuple[str, ...] = ()) -> Path:
    import mujoco
    from PIL import Image

    from mpic.sim.runner import build_plant
    from mpic.sim.scenario import load_scenario

    scenario = load_scenario(scenario_name, overrides=list(overrides))
    plant = build_plant(scenario)
    log = np.load(log_path)
    t, q = log["t"], log["q"]
    bounds = [(axis, float(b[axis])) for b in (log["position_lower"], log["position_upper"]) for axis in range(3)
              if np.isfinite(b[axis])]
    renderer = mujoco.Renderer(plant.model, *size)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = np.asarray(scenario.task.origin) + [0.0, 0.0, 0.1]
    cam.distance, cam.azimuth, cam.elevation = 0.9, 150.0, -25.0
    frames = []
    for k in np.searchsorted(t, np.arange(start, min(stop, t[-1]), 1.0 / fps)):
        plant.data.qpos[plant.qpos_index] = q[k]
        mujoco.mj_forward(plant.model, plant.data)
        renderer.update_scene(plant.data, cam)
        scene = renderer.scene
        for axis, level in bounds:  # each bound, as a red translucent wall around the task
            if scene.ngeom >= scene.maxgeom:
                break
            size = np.array([0.12, 0.12, 0.08])
            size[axis] = 0.0005
            centre = np.asarray(scenario.task.origin, dtype=float) + [0.0, 0.0, 0.08]
            centre[axis] = level
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_BOX, size, centre, np.eye(3).ravel(),
                                np.array([1.0, 0.1, 0.1, 0.35], dtype=np.float32))
            scene.ngeom += 1
        f = log["f_human"][k]
        if np.linalg.norm(f) > 0.5 and scene.ngeom < scene.maxgeom:  # the hand, as an arrow 1 cm per N
            tip = log["p"][k]
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                                np.array([0.1, 0.4, 1.0, 1.0], dtype=np.float32))
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.006, tip - 0.01 * f, tip)
            scene.ngeom += 1
        frames.append(Image.fromarray(renderer.render()))
    out.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    return out


def try_render(scenario_name: str, law: str, log_path: Path, out: Path, start: float, stop: float,
               overrides: tuple[str, ...] = ()) -> str | None:
    """Renders in a child process with MUJOCO_GL=egl; returns None on success, else why not."""
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    cmd = [sys.executable, "-m", "mpic.report.video", scenario_name, law, str(log_path), str(out), str(start),
           str(stop), *overrides]
    try:
        done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    except subprocess.TimeoutExpired:
        return "rendering timed out"
    if done.returncode != 0 or not out.is_file():
        return (done.stderr.strip().splitlines() or ["offscreen rendering failed"])[-1]
    return None


if __name__ == "__main__":
    name, law, log_file, gif, t0, t1 = sys.argv[1:7]
    render_gif(name, law, Path(log_file), Path(gif), float(t0), float(t1), overrides=tuple(sys.argv[7:]))
