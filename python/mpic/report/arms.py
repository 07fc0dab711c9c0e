"""The report's "Other arms" section: the free run and the HRI run on every built-in arm, and the null-space posture
of a 7-joint arm converging with the TCP held."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mpic import JointMap
from mpic.robots import EXAMPLE_ROBOTS, load_robot
from mpic.sim.runner import TOOL_DOWN, RunResult, build_controller_model, build_reference, inverse_kinematics, run
from mpic.sim.scenario import load_scenario

ARM_SCENARIOS = ("rectangle_free", "rectangle_hri")
POSTURE_OFFSET = 0.4  # how far the rest posture lies from the start, along the null space [rad]


def run_arms(out: Path, quick: bool, progress=None, arms: list[str] | None = None) -> dict[str, dict[str, RunResult]]:
    """rectangle_free and rectangle_hri with MPIC on each arm; logs under out/arms/ARM/SCENARIO/mpic."""
    results: dict[str, dict[str, RunResult]] = {}
    for arm in arms or list(EXAMPLE_ROBOTS):
        results[arm] = {}
        for name in ARM_SCENARIOS:
            scenario = load_scenario(name, quick=quick, overrides=[f"robot.urdf={arm}"])

            def tick(k, n, scenario=scenario, arm=arm):
                if progress is not None:
                    progress(f"{scenario.name} ({arm})", "mpic", k, n)

            result = run(scenario, "mpic", progress=tick)
            result.save(out / "arms" / arm / name / "mpic")
            results[arm][name] = result
    return results


def posture_runs(out: Path, quick: bool, arm: str = "panda", progress=None,
                 extra: tuple[str, ...] = ()) -> dict[str, RunResult]:
    """The arm holds its start pose (no contact) with a rest posture POSTURE_OFFSET away along the null space, and
    again with the rest posture at the start: what the posture's convergence does to the TCP is their difference."""
    hold = 3.0 if quick else 6.0
    overrides = [f"robot.urdf={arm}", f"task.lead_in={hold}", f"task.duration={hold}", "plant.surface.enabled=false",
                 "human=[]", *extra]
    base = load_scenario("rectangle_free", overrides=overrides)
    params = base.controller_parameters()
    robot = build_controller_model(base, params)
    ref = build_reference(base, params.period, params.mpic.Np)
    q0 = inverse_kinematics(robot, base.robot.q_seed, ref.start, TOOL_DOWN, params.period)
    jm = JointMap(robot, params.joint_map, params.period)
    jm.reset(q0)
    x0 = np.zeros(robot.dof)
    x0[2] = 1.0  # the elbow's swivel: mostly the third joint
    n = np.asarray(jm.solve(robot.jacobian(q0), np.zeros(6), x0)[0])
    rest = q0 + POSTURE_OFFSET * n / np.linalg.norm(n)
    moved = load_scenario("rectangle_free", overrides=overrides + [
        "controller.joint_map.posture.rest=[" + ", ".join(f"{x:.6f}" for x in rest) + "]"])
    runs = {}
    for label, scenario in (("posture", moved), ("held", base)):
        scenario.name = f"posture_{label}"

        def tick(k, n, label=label):
            if progress is not None:
                progress(f"posture ({arm}, {label})", "mpic", k, n)

        runs[label] = run(scenario, "mpic", progress=tick)
        runs[label].save(out / "arms" / f"{arm}_posture_{label}" / "mpic")
    return runs


def plot_posture(runs: dict[str, RunResult], path: Path, arm: str = "panda") -> dict[str, float]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    moved, held = runs["posture"].log, runs["held"].log
    t = moved["t"]
    shift = np.linalg.norm(moved["p"] - held["p"], axis=1) * 1e3  # the posture's effect on the TCP [mm]
    drift = np.linalg.norm(held["p"] - held["p"][0], axis=1) * 1e3
    fig, ax = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax[0].plot(t, moved["posture_error"], label="‖q_c − q_rest‖")
    ax[0].plot(t, np.linalg.norm(moved["q"] - runs["posture"].log["q"][-1], axis=1), "--", lw=0.8,
               label="‖q − q(end)‖ (plant)")
    ax[0].set(ylabel="[rad]", title=f"{arm}: null-space posture, TCP held")
    ax[0].legend()
    ax[1].plot(t, shift, label="TCP, posture run − held run")
    ax[1].plot(t, drift, lw=0.8, label="TCP drift of the held run itself")
    ax[1].axhline(0.05, color="r", lw=0.8, label="0.05 mm")
    ax[1].set(xlabel="t [s]", ylabel="[mm]")
    ax[1].legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    e = moved["posture_error"]
    return {"start": float(e[0]), "end": float(e[-1]), "tcp_shift_mm": float(shift.max()),
            "held_drift_mm": float(drift.max()), "command_error_m": float(moved["joint_map_error"].max())}


def arms_section(results: dict[str, dict[str, RunResult]], posture: dict[str, float] | None) -> list[str]:
    lines = ["", "## Other arms", "",
             "The free run (rectangle_free) and the HRI run (rectangle_hri, a person pushing at p_c,x <= 0.01 m) "
             "with MPIC on every built-in arm (`--set robot.urdf=NAME`; `mpic reproduce --robot NAME` gives the "
             "whole report for one). What differs per arm is in `mpic.robots`: tool frame, IK seed, task origin, "
             "tool mount, the plant's joint friction and rotor inertia (the UR5's set on the UR5 and the UR10, "
             "scaled from the torque limits on the others) and the joint-tracking bandwidths: the scenarios' on the "
             "UR5 and the UR10, ×5/3 on the others, lighter arms whose joints feel the same push as a larger "
             "acceleration (M⁻¹Jᵀf; with the paper's bandwidths the UR3, xArm7, Kinova and Z1 gave 1.0–1.5 mm "
             "at the bound). Targets: commanded excess <= 1e-9 m, TCP excess < 1 mm, free-run tracking error <= "
             "0.14 mm (x) / 0.34 mm (y) against p_d (the paper's).", "",
             "| arm | joints (locked) | task origin [m] | HRI: cmd / TCP excess [mm] | free: error x / y [mm] | "
             "targets |", "|---|---|---|---|---|---|"]
    for arm, runs in results.items():
        robot = load_robot(arm)
        locked = f" ({', '.join(robot.locked_joints)})" if len(robot.locked_joints) else ""
        cont = int(sum(robot.continuous_joints))
        joints = f"{robot.dof}{f', {cont} continuous' if cont else ''}{locked}"
        h, f = runs["rectangle_hri"].summary, runs["rectangle_free"].summary
        e = f["mean_abs_tracking_error_mm"]
        cmd, tcp = h["max_commanded_bound_excess_m"], h["max_tcp_bound_excess_m"]
        met = cmd <= 1e-9 and tcp < 1e-3 and e["x"] <= 0.14 and e["y"] <= 0.34
        origin = runs["rectangle_free"].log["origin"]
        lines.append(f"| {arm} | {joints} | {', '.join(f'{x:g}' for x in origin)} | {cmd * 1e3:.2g} / "
                     f"{tcp * 1e3:.3f} | {e['x']:.3f} / {e['y']:.3f} | {'met' if met else '**not met**'} |")
    if posture:
        lines += ["", f"**Null-space posture** (panda, TCP held, no contact): the rest posture lies "
                  f"{POSTURE_OFFSET} rad from the start along the null space; ‖q_c − q_rest‖ goes from "
                  f"{posture['start']:.3f} to {posture['end']:.4f} rad, while FK(q_c) stays on p_c to "
                  f"{posture['command_error_m']:.1e} m. The TCP of the plant differs from the same run without the "
                  f"posture motion by at most {posture['tcp_shift_mm']:.3f} mm (target 0.05 mm: "
                  f"{'met' if posture['tcp_shift_mm'] <= 0.05 else '**not met**'}; the joints' tracking error under "
                  f"friction while they start to move); the held run itself moves by {posture['held_drift_mm']:.3f} "
                  f"mm (the impedance yielding to sensor noise).", "",
                  "![posture](figures/arms_posture.png)"]
    lines += ["", UR3_NOTE]
    return lines


UR3_NOTE = """**Why the UR3 did 11× worse than the UR5 at the bound** (issue 11 measured 1.96 mm; 2.62 mm on
this plant's full HRI run). Measured with `mpic run rectangle_hri|rectangle_free --set robot.urdf=ur3`, one change at a
time:

| UR3 run | HRI TCP excess [mm] | free error x / y [mm] |
|---|---|---|
| the UR5's friction and rotor inertia, task origin 0.45 m, the paper's ADRC bandwidths (before) | 2.62 | 4.13 / 0.32 |
| ADRC bandwidths ×5/3 (ω0 = 150, ωc = 50 rad/s) | 1.02 | 3.94 / 0.26 |
| friction and rotor inertia scaled to the UR3's torque limits | 0.84 | 3.87 / 0.29 |
| task origin 0.30 m | 3.33 | 0.44 / 0.21 |
| scaled friction, origin 0.30 m | 1.07 | 0.17 / 0.08 |
| scaled friction, origin 0.30 m, bandwidths ×5/3 (the UR3's defaults now) | see the table above | |

Three causes. (1) The free run's far corner (x = 0.55 m) is at the edge of the UR3's reach: the arm is stretched, the
joint map runs damped least squares on 7 473 of 24 601 cycles (manipulability down to 0) and the TCP lags the path
by 4 mm; the UR3's task origin is 0.30 m. (2) The UR5's Coulomb friction (1.5 N m on the shoulder, 0.3 N m on the
wrists) is 2.7 % of a UR3's shoulder torque limit and 2.5 % of its wrists' (the UR5's own: 1.0 % and 1.1 %): stick-slip
under the push. (3) The UR3's joint inertias are 5–7 times smaller (shoulder and elbow; 30 times on wrist 1), so the
same push is a 5–7 times larger joint acceleration for the observer to reject: the bandwidths ×5/3. Found on the way:
example-robot-data's UR3 URDF gives the UR10's torque limits (330, 330, 150, 54, 54, 54 N m); the UR3's are 56, 56, 28,
12, 12, 12 N m, which its runs now use (no run saturates either way)."""
