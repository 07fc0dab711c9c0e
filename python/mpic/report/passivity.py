"""The report's "Passivity" section: the scenarios that can put energy into the person — a stiffness pumped in phase
with the displacement, a variable-impedance task, a wall that moves — with the energy tank (controller.tank, the
default) and without it: the person's work on the arm against the port bound −(E(0) + T(0)), measured on the plant,
and the tank's level over time (a figure)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mpic.report.jobs import pooled  # noqa: E402
from mpic.sim.metrics import PORT_TOLERANCE_J  # noqa: E402
from mpic.sim.runner import run  # noqa: E402
from mpic.sim.scenario import load_scenario  # noqa: E402

SCENARIOS = ("pumped_stiffness", "variable_impedance", "moving_wall")
MODES = {"tank": [], "no tank": ["controller.tank.enabled=false"]}
FIGURE_KEYS = ("t", "port_work", "tank_level", "arm_energy_0", "tank_initial")


def _one(job):
    name, mode, quick, out = job
    result = run(load_scenario(name, quick=quick, overrides=MODES[mode]), "mpic")
    result.save(Path(out) / "passivity" / name / mode.replace(" ", "_"))
    return name, mode, result.summary, {k: result.log[k] for k in FIGURE_KEYS}


def run_passivity(out: Path, quick: bool, workers: int | None = None, progress=None) -> dict:
    """Every scenario of SCENARIOS in both MODES (logs under out/passivity/SCENARIO/{tank,no_tank}, the figure
    out/figures/passivity_tank.png): {scenario: {mode: summary}}."""
    jobs = [(name, mode, quick, str(out)) for name in SCENARIOS for mode in MODES]
    results: dict = {}
    logs: dict = {}
    for name, mode, summary, log in pooled(_one, jobs, "passivity", lambda r: f"{r[0]} {r[1]}", workers, progress):
        results.setdefault(name, {})[mode] = summary
        logs.setdefault(name, {})[mode] = log
    plot_passivity(logs, out / "figures" / "passivity_tank.png")
    return results


def plot_passivity(logs: dict, out: Path) -> None:
    """Per scenario: the person's work on the arm with and without the tank against the port bound; the tank's
    level."""
    fig, axes = plt.subplots(2, len(logs), figsize=(4.2 * len(logs), 5.5), sharex="col", squeeze=False)
    for j, (name, modes) in enumerate(logs.items()):
        top, bottom = axes[0, j], axes[1, j]
        for mode, style in (("no tank", dict(color="tab:red", lw=1.0)), ("tank", dict(color="k", lw=1.4))):
            log = modes.get(mode)
            if log is not None:
                top.plot(log["t"], log["port_work"], label=f"W(t), {mode}", **style)
        log = modes["tank"]
        bound = -(float(log["arm_energy_0"]) + float(log["tank_initial"]))
        top.axhline(bound, color="tab:blue", ls="--", lw=1.0, label="−(E(0) + T(0))")
        top.set_title(name, fontsize=9)
        bottom.plot(log["t"], log["tank_level"], color="tab:green", lw=1.2, label="T(t)")
        bottom.set_xlabel("time [s]")
        if j == 0:
            top.set_ylabel("the person's work on the arm [J]")
            bottom.set_ylabel("tank level [J]")
            top.legend(fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def passivity_section(results: dict) -> list[str]:
    lines = ["", "## Passivity", "",
             "The energy tank (`controller.tank`, on by default under the MPIC; docs/passivity.md) keeps a balance of "
             "the energy at the human port: the measured force's work on the TCP less what the impedance stores; a "
             "stiffness ramp and a reference's motion are priced each cycle and slowed to what it can pay. The port "
             "inequality, measured on the plant: W(t) = ∫ F_hᵀ v dt (the scripted person's force, the TCP's "
             f"velocity) >= −(E(0) + T(0)) − {PORT_TOLERANCE_J:g} J in every cycle, E(0) the arm's and the "
             "impedance's energy at the start, T(0) the tank's initial energy (the same bound without the tank). "
             "*Margin*: min W + E(0) + T(0) (the inequality holds where it is >= −0.01 J). *Ramps stretched by*: how "
             "much longer the impedance ramps took than asked; *reference waited*: Σ (1 − its pace) × period; *lag*: "
             "how far the reference the law followed fell behind the one given, at most; *forced*: what drained the "
             "tank below its minimum, which the tank does not govern (a bound that moves into the command, the arm's "
             "tracking of the command).", "",
             "| scenario | tank | min W [J] | bound [J] | margin [J] | holds | T min – max [J] | "
             "ramps stretched by [s] | reference waited [s] | lag [mm] | forced [J] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, modes in results.items():
        for mode, s in modes.items():
            tk = s["tank"]
            holds = "yes" if tk["port_margin_j"] >= -PORT_TOLERANCE_J else f"**no** ({tk['port_margin_j']:+.3f})"
            level = f"{tk['min_level_j']:.3f} – {tk['max_level_j']:.3f}" if tk["enabled"] else "-"
            lines.append(f"| {name} | {mode} | {tk['port_work_min_j']:.3f} | {tk['port_bound_j']:.3f} | "
                         f"{tk['port_margin_j']:+.3f} | {holds} | {level} | {tk['ramp_delay_s']:.2f} | "
                         f"{tk['reference_delay_s']:.2f} | {1e3 * tk['max_reference_lag_m']:.1f} | "
                         f"{tk['forced_j']:.4f} |")
    lines += ["", "![the person's work and the tank's level](figures/passivity_tank.png)"]
    return lines
