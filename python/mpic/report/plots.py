"""One figure per paper figure, from run logs: path, velocity, joints, ESO, external force; and one per run of
the limits that move: a moving wall, power and force limiting, separation monitoring, impedance changes."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

KINDS = ("path", "velocity", "joints", "eso", "force", "wall", "pfl", "ssm", "impedance", "margin", "contact")
STYLE = {"mpic": ("MPIC", "tab:blue", "-"), "impedance": ("IC", "tab:red", "--"),
         "clamped_impedance": ("IC, clamped", "tab:orange", ":")}


def _bound_lines(ax, log, axis: int, kind: str, vertical: bool) -> None:
    lo, hi = (log["position_lower"], log["position_upper"]) if kind == "p" else (log["velocity_lower"],
                                                                                   log["velocity_upper"])
    offset = log["origin"][axis] if kind == "p" else 0.0
    for value in (lo[axis], hi[axis]):
        if np.isfinite(value):
            v = (value - offset) * (1000 if kind == "p" else 1000)
            (ax.axvline if vertical else ax.axhline)(v, color="k", lw=1.2, ls="-.", label="bound")


def plot_path(logs: dict, title: str, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    ref = next(iter(logs.values()))
    o = ref["origin"]
    ax.plot((ref["p_d"][:, 0] - o[0]) * 1e3, (ref["p_d"][:, 1] - o[1]) * 1e3, color="k", lw=1, label="reference p_d")
    for law, log in logs.items():
        name, color, ls = STYLE[law]
        ax.plot((log["p"][:, 0] - o[0]) * 1e3, (log["p"][:, 1] - o[1]) * 1e3, color=color, ls=ls, lw=1.4,
                label=f"{name}: TCP")
    _bound_lines(ax, ref, 0, "p", vertical=True)
    _bound_lines(ax, ref, 1, "p", vertical=False)
    ax.set_xlabel("x, task frame [mm]")
    ax.set_ylabel("y, task frame [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    _finish(fig, ax, title, out)


def plot_velocity(logs: dict, title: str, out: Path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ref = next(iter(logs.values()))
    for i, ax in enumerate(axes):
        ax.plot(ref["t"], ref["v_d"][:, i] * 1e3, color="k", lw=1, label="reference")
        for law, log in logs.items():
            name, color, ls = STYLE[law]
            ax.plot(log["t"], log["v_c"][:, i] * 1e3, color=color, ls=ls, lw=1.3, label=f"{name}: command v_c")
        _bound_lines(ax, ref, i, "v", vertical=False)
        ax.set_ylabel(f"v_{'xy'[i]} [mm/s]")
    axes[-1].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def _joint_axes(logs: dict, law: str):
    """The log of `law` (or the first) and three stacked axes for joints 1-3."""
    log = logs.get(law) or next(iter(logs.values()))
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    return log, fig, axes


def plot_joints(logs: dict, title: str, out: Path, law: str = "mpic") -> None:
    log, fig, axes = _joint_axes(logs, law)
    for j, ax in enumerate(axes):
        ax.plot(log["t"], log["q_c"][:, j], color="k", lw=1, label="target q_c")
        ax.plot(log["t"], log["q"][:, j], color="tab:blue", ls="--", lw=1.2, label="actual q")
        ax.set_ylabel(f"joint {j + 1} [rad]")
        err = np.sqrt(np.mean((log["q"][:, j] - log["q_c"][:, j]) ** 2))
        ax.text(0.01, 0.05, f"RMSE {err:.2e} rad", transform=ax.transAxes, fontsize=8)
    axes[-1].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def plot_eso(logs: dict, title: str, out: Path, law: str = "mpic") -> None:
    log, fig, axes = _joint_axes(logs, law)
    for j, ax in enumerate(axes):
        ax.plot(log["t"], log["tau"][:, j], color="0.6", lw=1, label="applied torque τ")
        ax.plot(log["t"], log["true_disturbance_torque"][:, j], color="k", lw=1, label="true disturbance")
        ax.plot(log["t"], log["eso_disturbance_torque"][:, j], color="tab:green", ls="--", lw=1.2,
                label="ESO estimate M̂ x̂3")
        ax.set_ylabel(f"joint {j + 1} [N m]")
    axes[-1].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def plot_force(logs: dict, title: str, out: Path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for i, ax in enumerate(axes):
        for law, log in logs.items():
            name, color, ls = STYLE[law]
            ax.plot(log["t"], log["f_ext"][:, i], color=color, ls=ls, lw=1.1, label=f"{name}: measured")
        ref = logs.get("mpic") or next(iter(logs.values()))
        ax.plot(ref["t"], ref["f_human"][:, i], color="k", lw=1, label="human (applied)")
        ax.set_ylabel(f"f_{'xy'[i]} [N]")
    axes[-1].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def _finish(fig, ax, title, out: Path, legend_axes=None) -> None:
    for a in legend_axes if legend_axes is not None else [ax]:
        a.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    seen = dict(zip(labels, handles, strict=True))
    ax.legend(seen.values(), seen.keys(), fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=140)
    plt.close(fig)


def plot_wall(logs: dict, title: str, out: Path) -> None:
    """x over time: the moving wall (what each command had to keep), the command and the TCP of every law."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ref = next(iter(logs.values()))
    o = ref["origin"][0]
    axes[0].plot(ref["t"], (ref["wall_level"][:, 0] - o) * 1e3, color="k", lw=1.4, ls="-.", label="wall (moving bound)")
    if "mpic" in logs and logs["mpic"]["margin_position"][:, 0].any():
        log = logs["mpic"]
        axes[0].plot(log["t"], (log["wall_level"][:, 0] - log["margin_position"][:, 0] - o) * 1e3, color="0.4", lw=1.0,
                     ls=":", label="wall tightened by the margin (MPIC)")
    for law, log in logs.items():
        name, color, ls = STYLE[law]
        axes[0].plot(log["t"], (log["p_c"][:, 0] - o) * 1e3, color=color, ls=ls, lw=1.0, label=f"{name}: command")
        axes[0].plot(log["t"], (log["p"][:, 0] - o) * 1e3, color=color, ls=ls, lw=1.8, alpha=0.5, label=f"{name}: TCP")
        axes[1].semilogy(log["t"], np.maximum(log["position_excess_tcp"], 1e-7) * 1e3, color=color, ls=ls,
                         label=f"{name}: TCP beyond the wall")
    axes[0].set_ylabel("x, task frame [mm]")
    axes[1].set_ylabel("excess [mm] (floor 1e-4)")
    axes[1].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def plot_margin(logs: dict, title: str, out: Path) -> None:
    """The MPIC at an axis bound: the bound, the bound tightened by the tracking margin, the command and the TCP along
    the bound's axis (each finite position bound), and the margin over time."""
    log = logs.get("mpic")
    if log is None:
        return
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    o = log["origin"]
    for axis in range(3):
        for level, sign in ((log["position_upper"][axis], 1.0), (log["position_lower"][axis], -1.0)):
            if not np.isfinite(level):
                continue
            m = log["margin_position"][:, axis]
            axes[0].axhline((level - o[axis]) * 1e3, color="k", lw=1.2, ls="-.", label="bound")
            axes[0].plot(log["t"], (level - sign * m - o[axis]) * 1e3, color="0.4", lw=1.0, ls=":",
                         label="bound tightened by the margin")
            axes[0].plot(log["t"], (log["p_c"][:, axis] - o[axis]) * 1e3, color="tab:blue", lw=1.0, label="command")
            axes[0].plot(log["t"], (log["p"][:, axis] - o[axis]) * 1e3, color="tab:blue", lw=1.8, alpha=0.5,
                         label="TCP")
            axes[0].set_ylabel(f"{'xyz'[axis]}, task frame [mm]")
            axes[1].plot(log["t"], m * 1e3, color="tab:green", lw=1.2, label=f"margin on {'xyz'[axis]}")
            axes[0].set_ylim((level - o[axis]) * 1e3 - 4.0, (level - o[axis]) * 1e3 + 1.0)  # near the bound
    axes[1].set_ylabel("margin [mm]")
    axes[1].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def plot_pfl(logs: dict, title: str, out: Path) -> None:
    """Speed toward the body region: the PFL limit v_max(region, q) against the command and the TCP, and m_R."""
    log = logs.get("mpic", next(iter(logs.values())))
    u = np.asarray(log["pfl_direction"], dtype=float)
    along = (lambda v: v @ (u / np.linalg.norm(u))) if np.linalg.norm(u) > 0 else (lambda v: np.linalg.norm(v, axis=1))
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    axes[0].plot(log["t"], log["pfl_speed_limit"], color="k", lw=1.4, ls="-.", label="PFL limit v_max(region, q)")
    axes[0].plot(log["t"], along(log["v_c"]), color="tab:blue", lw=1.0, label="command, along the approach")
    axes[0].plot(log["t"], along(log["v"]), color="tab:green", lw=1.0, alpha=0.8, label="TCP, along the approach")
    axes[0].plot(log["t"], np.linalg.norm(log["v_d"], axis=1), color="0.6", lw=0.8, label="reference speed")
    axes[0].set_ylabel("speed [m/s]")
    axes[1].plot(log["t"], log["effective_mass"], color="tab:purple", label="m_R along the approach")
    axes[1].set_ylabel("effective mass [kg]")
    axes[1].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def plot_ssm(logs: dict, title: str, out: Path) -> None:
    """Separation, the SSM speed limit and the command's speed while a person walks by."""
    log = logs.get("mpic", next(iter(logs.values())))
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    axes[0].plot(log["t"], log["separation"], color="tab:red", label="separation TCP–person")
    axes[0].set_ylabel("separation [m]")
    axes[1].plot(log["t"], np.minimum(log["ssm_speed_limit"], 2.0), color="k", ls="-.", lw=1.4,
                 label="SSM speed limit (capped at 2)")
    axes[1].plot(log["t"], log["applied_speed_limit"], color="0.5", lw=1.0, label="applied speed limit")
    axes[1].plot(log["t"], np.linalg.norm(log["v_c"], axis=1), color="tab:blue", lw=1.0, label="command speed")
    axes[1].plot(log["t"], np.linalg.norm(log["v"], axis=1), color="tab:green", lw=1.0, alpha=0.7, label="TCP speed")
    axes[1].set_ylim(0, max(0.3, 1.2 * float(np.linalg.norm(log["v_d"], axis=1).max())))
    axes[1].set_ylabel("speed [m/s]")
    axes[1].set_xlabel("time [s]")
    _finish(fig, axes[1], title, out, legend_axes=axes)


def plot_impedance(logs: dict, title: str, out: Path) -> None:
    """Variable impedance: y of the reference, command and TCP; the command's jerk; the stiffness schedule."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    ref = next(iter(logs.values()))
    o = ref["origin"]
    axes[0].plot(ref["t"], (ref["p_d"][:, 1] - o[1]) * 1e3, color="k", lw=1, label="reference")
    for law, log in logs.items():
        name, color, ls = STYLE[law]
        axes[0].plot(log["t"], (log["p_c"][:, 1] - o[1]) * 1e3, color=color, ls=ls, lw=1.2, label=f"{name}: command")
        jerk = np.linalg.norm(np.diff(log["a_c"], axis=0), axis=1) / (log["t"][1] - log["t"][0])
        axes[1].semilogy(log["t"][1:], np.maximum(jerk, 1e-3), color=color, ls=ls, lw=0.8, label=f"{name}: jerk")
    axes[2].plot(ref["t"], ref["stiffness"][:, 1], color="tab:purple", label="K_y scheduled")
    axes[0].set_ylabel("y, task frame [mm]")
    axes[1].set_ylabel("|Δa_c| / Ts [m/s³]")
    axes[2].set_ylabel("K_y [N/m]")
    axes[2].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def plot_contact(logs: dict, title: str, out: Path) -> None:
    """A contact along x: the plant's contact force, the force the MPIC's plan predicted Np steps earlier for now, the
    force limit; the contact's stiffness the MPIC predicted with, and the least squares' estimate."""
    log = logs.get("mpic")
    if log is None:
        return
    t = log["t"]
    np_steps = int(log["horizon"]) if "horizon" in log else 10
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    axes[0].plot(t, -log["f_true"][:, 0], color="k", lw=1.4, label="contact force on the plant")
    axes[0].plot(t[np_steps:], -log["predicted_force"][:-np_steps, 0], color="tab:blue", lw=1.0, ls="--",
                 label=f"predicted {np_steps} steps before")
    axes[0].plot(t, -log["f_ext"][:, 0], color="0.6", lw=0.8, label="measured (sensor path)")
    limit = log.get("force_limit")
    if limit is not None and np.isfinite(limit[0]):
        axes[0].axhline(limit[0], color="tab:red", ls="-.", lw=1.2, label="force limit")
    axes[0].set_ylabel("force into the contact, −f_x [N]")
    axes[1].plot(t, log["contact_stiffness"][:, 0], color="tab:purple", lw=1.2, label="K_e the MPIC predicted with")
    axes[1].plot(t, log["contact_estimate"][:, 0], color="tab:purple", lw=0.8, alpha=0.5, label="least squares")
    axes[1].set_ylabel("stiffness [N/m]")
    axes[1].set_xlabel("time [s]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


def plot_tank(logs: dict, title: str, out: Path) -> None:
    """The energy tank in one run: the person's work on the arm against the port bound −(E(0) + T(0)), the tank's
    level and the stiffness the impedance changes schedule along x."""
    log = logs.get("mpic")
    if log is None:
        return
    t = log["t"]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    axes[0].plot(t, log["port_work"], color="k", lw=1.2, label="W(t), the person's work on the arm")
    bound = -(float(log["arm_energy_0"]) + float(log["tank_initial"]))
    axes[0].axhline(bound, color="tab:blue", ls="--", lw=1.0, label="−(E(0) + T(0))")
    axes[0].set_ylabel("energy [J]")
    axes[1].plot(t, log["tank_level"], color="tab:green", lw=1.2, label="tank level T")
    axes[1].set_ylabel("tank level [J]")
    axes[1].set_xlabel("time [s]")
    twin = axes[1].twinx()
    twin.plot(t, log["stiffness"][:, 0], color="0.6", lw=0.8, label="K_x scheduled")
    twin.set_ylabel("K_x [N/m]")
    _finish(fig, axes[0], title, out, legend_axes=axes)


PLOTTERS = {"path": plot_path, "velocity": plot_velocity, "joints": plot_joints, "eso": plot_eso, "force": plot_force,
            "wall": plot_wall, "pfl": plot_pfl, "ssm": plot_ssm, "impedance": plot_impedance, "margin": plot_margin,
            "contact": plot_contact, "tank": plot_tank}


def figures_for(scenario, logs: dict, out_dir: Path) -> list[Path]:
    """Writes the scenario's paper figures; returns their paths."""
    paths = []
    for label, kind in scenario.figures.items():
        if kind not in PLOTTERS:
            continue
        path = out_dir / f"fig{label}_{scenario.name}_{kind}.png"
        PLOTTERS[kind](logs, f"Fig. {label} ({scenario.name}): {kind}", path)
        paths.append(path)
    return paths
