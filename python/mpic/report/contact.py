"""The report's "The force in the prediction" section: the tool driven into a person's hand (a spring-mounted plate)
and into a rigid plate, with the force held constant over the MPIC's horizon (controller.contact.enabled=false), with
the contact model (the estimated spring and damper in the prediction) and no force limit, and with the model and the
force limit: the plant's contact force, how well the plan predicted it, and the stiffness estimate."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mpic.report.jobs import pooled
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario

# (label, scenario, overrides, the contact's true stiffness [N/m])
CONTACTS = (
    ("hand 1 kN/m, 0.1 m/s", "contact_hand", ["plant.obstacle.stiffness=1000", "task.path.v_max=0.1"], 1000.0),
    ("hand 5 kN/m, 0.2 m/s", "contact_hand", [], 5000.0),
    ("hand 10 kN/m, 0.25 m/s", "contact_hand", ["plant.obstacle.stiffness=10000", "task.path.v_max=0.25"], 10000.0),
    ("rigid plate, 0.1 m/s", "contact_wall", [], float("inf")),
)
# The force prediction's modes with the energy tank off (it also stops a reference pressing on into the contact once
# the spring it stretches holds what the tank can pay), and last the default: the model, the limit and the tank.
NO_TANK = ["controller.tank.enabled=false"]
MODES = {"constant": ["controller.contact.enabled=false", *NO_TANK],
         "model": ["controller.mpic.constraints.force_limit=[.inf, .inf, .inf]", *NO_TANK],
         "model + limit": NO_TANK,
         "model + limit + tank": []}
# Hands of other stiffnesses met at other speeds (each run short, --quick's): the force held constant over the horizon
# against the default (the model, the limit, the tank).
SWEEP_STIFFNESS = (2000.0, 5000.0, 10000.0, 20000.0)  # [N/m]
SWEEP_SPEED = (0.1, 0.25)  # [m/s]
SWEEP_MODES = {"held": ["controller.contact.enabled=false"], "default": []}
SETTLE_S = 0.02  # the impact's first milliseconds are physics
SETTLED_S = 0.5  # the settled force: its mean over the run's last half second


def contact_metrics(log: dict, true_stiffness: float) -> dict:
    """The contact along x: peak force, peak after the first 20 ms, the excess over the limit after them, the
    stiffness handed to the MPIC 100 ms after the contact began and at the end, the plan's force error at step Np."""
    t, f = log["t"], -log["f_true"][:, 0]
    inside = np.nonzero(f > 1.0)[0]
    if len(inside) == 0:
        return {"contact": False}
    t0 = t[inside[0]]
    late = t >= t0 + SETTLE_S
    limit = float(log["force_limit"][0])
    n = int(log["horizon"])
    pred, meas = -log["predicted_force"][:-n, 0], -log["f_ext"][n:, 0]
    during = (t[:-n] >= t0) & (meas > 1.0)
    k_at = log["contact_stiffness"][np.searchsorted(t, t0 + 0.1), 0]
    settled = float(f[t >= t[-1] - SETTLED_S].mean())
    return {"contact": True, "peak_n": float(f.max()), "peak_after_20ms_n": float(f[late].max()),
            "settled_n": settled, "overshoot_after_20ms_n": float(f[late].max()) - settled,
            "over_limit_after_20ms_n": float(f[late].max() - limit) if np.isfinite(limit) else None,
            "cycles_over_limit_10pct": float(np.mean(f[late] > 1.1 * limit)) if np.isfinite(limit) else None,
            "stiffness_at_100ms": float(k_at), "stiffness_end": float(log["contact_stiffness"][-1, 0]),
            "true_stiffness": true_stiffness,
            "prediction_rms_n": float(np.sqrt(np.mean((pred[during] - meas[during]) ** 2))) if during.any() else None,
            "limit_n": limit}


def _one(job):
    label, name, overrides, mode, quick, true_k, out = job
    scenario = load_scenario(name, quick=quick, overrides=overrides + MODES[mode])
    result = run(scenario, "mpic")
    folder = label.replace(" ", "_").replace("/", "").replace(",", "")
    result.save(Path(out) / "contact" / folder / mode.replace(" ", ""))
    return label, mode, contact_metrics(result.log, true_k)


def run_contact(out: Path, quick: bool, workers: int | None = None, progress=None) -> dict:
    """Every contact of CONTACTS in every mode of MODES: {label: {mode: metrics}}."""
    jobs = [(label, name, ov, mode, quick, k, str(out)) for label, name, ov, k in CONTACTS for mode in MODES]
    results: dict = {}
    for label, mode, metrics in pooled(_one, jobs, "force in the prediction", lambda r: f"{r[0]} {r[1]}", workers,
                                       progress):
        results.setdefault(label, {})[mode] = metrics
    return results


def _sweep_one(job):
    k, v, mode, out = job
    scenario = load_scenario("contact_hand", quick=True, overrides=[f"plant.obstacle.stiffness={k:g}",
                                                                    f"task.path.v_max={v:g}", *SWEEP_MODES[mode]])
    result = run(scenario, "mpic")
    result.save(Path(out) / "contact_sweep" / f"hand_{k:g}_{v:g}" / mode)
    metrics = contact_metrics(result.log, k)
    metrics["acceleration_limit"] = float(scenario.controller_parameters().mpic.constraints.acceleration_limit)
    return k, v, mode, metrics


def run_contact_sweep(out: Path, workers: int | None = None, progress=None) -> dict:
    """Every hand of SWEEP_STIFFNESS x SWEEP_SPEED in each mode of SWEEP_MODES: {(stiffness, speed): {mode: metrics}}
    (logs under out/contact_sweep)."""
    jobs = [(k, v, mode, str(out)) for k in SWEEP_STIFFNESS for v in SWEEP_SPEED for mode in SWEEP_MODES]
    results: dict = {}
    for k, v, mode, metrics in pooled(_sweep_one, jobs, "contacts swept", lambda r: f"{r[0]:g} N/m {r[1]:g} m/s",
                                      workers, progress):
        results.setdefault((k, v), {})[mode] = metrics
    return results


def contact_sweep_section(results: dict) -> list[str]:
    """The sweep's table: per hand, the peak after the first 20 ms and the share of the cycles over F + 10 %, with the
    force held and with the default."""
    lines = ["", "Hands of other stiffnesses and speeds (`contact_hand --quick` with `plant.obstacle.stiffness` and "
             "`task.path.v_max`; logs under contact_sweep/): *held*, the force held constant over the horizon "
             "(`controller.contact.enabled=false`); *default*, the model, the 40 N limit and the tank. Both with the "
             "tank. *Stopping force*: v²/(2a) · k, a spring's force after braking from the contact's speed v at the "
             "acceleration limit a once in contact: a rough gauge of how hard the contact is to meet within the limit.",
             "", "| hand | stopping force [N] | peak after 20 ms, held → default [N] | cycles > F + 10 %, held → "
             "default |", "|---|---|---|---|"]
    for (k, v), modes in sorted(results.items()):
        held, default = modes.get("held", {}), modes.get("default", {})
        if not (held.get("contact") and default.get("contact")):
            lines.append(f"| {k / 1000:g} kN/m, {v:g} m/s | | no contact | |")
            continue
        accel = default["acceleration_limit"]
        stop = _n(v * v / (2.0 * accel) * k) if np.isfinite(accel) else "-"
        lines.append(f"| {k / 1000:g} kN/m, {v:g} m/s | {stop} | {_n(held['peak_after_20ms_n'])} → "
                     f"{_n(default['peak_after_20ms_n'])} | {100 * held['cycles_over_limit_10pct']:.1f} % → "
                     f"{100 * default['cycles_over_limit_10pct']:.1f} % |")
    return lines


def _n(x, digits: int = 1) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def contact_section(results: dict) -> list[str]:
    lines = ["", "## The force in the prediction", "",
             "The tool driven along +x into a person's hand (a 0.6 kg plate behind a spring) and into a rigid plate "
             "(scenarios `contact_hand`, `contact_wall`; docs/contact-model.md). *constant*: the force held over the "
             "MPIC's horizon (`controller.contact.enabled=false`), the paper's prediction; *model*: the contact's "
             "spring and damper, estimated online, in the prediction, no force limit; *model + limit*: with the "
             "force limit on the predicted force (`mpic.constraints.force_limit`, 40 N on the hand, 80 N on the "
             "plate); these three with the energy tank off. *model + limit + tank*: the default, the tank on "
             "(docs/passivity.md): it also stops the reference pressing on into the contact once the spring "
             "it stretches holds what the tank can pay. Forces on the plant [N]; *after 20 ms*: from 20 ms after "
             "the contact began; *settled*: the mean over the last 0.5 s; *overshoot*: the peak after 20 ms above "
             "it; *K at 100 ms*: the stiffness "
             "the MPIC predicted with 100 ms after it [N/m]; *cycles > F + 10 %*: the share of the "
             "cycles after 20 ms with the force more than 10 % over the limit; *prediction*: RMS of the force the "
             "plan predicted at step Np against the force measured Np steps later, in contact [N].", "",
             "| contact | mode | peak | peak after 20 ms | settled | overshoot | over the limit after 20 ms | "
             "cycles > F + 10 % | K at 100 ms (true) | K at the end | prediction |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, modes in results.items():
        for mode, m in modes.items():
            if not m.get("contact"):
                lines.append(f"| {label} | {mode} | no contact | | | | | | | | |")
                continue
            true_k = "rigid" if not np.isfinite(m["true_stiffness"]) else f"{m['true_stiffness']:.0f}"
            limited = mode.startswith("model + limit")
            over = _n(m["over_limit_after_20ms_n"]) if limited else "-"
            share = f"{100 * m['cycles_over_limit_10pct']:.1f} %" if limited else "-"
            lines.append(f"| {label} | {mode} | {_n(m['peak_n'])} | {_n(m['peak_after_20ms_n'])} | "
                         f"{_n(m['settled_n'])} | {_n(m['overshoot_after_20ms_n'])} | {over} | {share} | "
                         f"{m['stiffness_at_100ms']:.0f} ({true_k}) | {m['stiffness_end']:.0f} | "
                         f"{_n(m['prediction_rms_n'], 2)} |")
    return lines
