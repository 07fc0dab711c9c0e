"""A campaign's REPORT.md: the invariants with pass/fail, the figures (histograms, scatter plots against the push
force), and the worst episodes replayed in full from their seeds (log, timeline, GIF)."""

from __future__ import annotations

import json
import math
import platform
from pathlib import Path

import numpy as np

from mpic.campaign.draws import INDEXED_KEY, overrides_of
from mpic.campaign.episode import simulate_episode
from mpic.campaign.invariants import INVARIANTS, PUSH_RESISTED_N, SPEED_MARGIN, excess_growth
from mpic.campaign.spec import CampaignSpec

INVARIANT_TEXT = {
    "ok_command_excess": "commanded bound excess growth <= 1e-9 m",
    "ok_command_speed": "commanded TCP speed <= the speed limit, every cycle",
    "ok_tcp_speed": f"TCP speed <= {SPEED_MARGIN:.2f} x limit under a resisted push (<= {PUSH_RESISTED_N:.0f} N, "
                    "no saturation); below the limit 0.2 s after an overpowering one",
    "ok_joints": "joint positions inside the URDF limits",
    "ok_finite_torque": "no non-finite torque",
    "ok_fault_reported": "an injected fault longer than the staleness limit reported as `fault` within 25 ms",
    "ok_port": "the person's work on the arm >= −(E(0) + T(0)) − 0.01 J every cycle (passivity at the port)",
    "ok_tank_level": "the energy tank's level within [minimum, maximum] every cycle",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: Path, dpi: int = 110) -> None:
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _has_fault(r: dict) -> bool:
    faults = r.get("faults")
    return bool(faults) and faults != "[]"


def _drawn(r: dict, key: str) -> float:
    """The value drawn for a spec field in row r (key[i]: element i)."""

    m = INDEXED_KEY.match(key)
    value = r.get(m.group("key") if m else key)
    if isinstance(value, str):
        value = json.loads(value)
    if m:
        value = value[int(m.group("i"))]
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _field_figure(spec: CampaignSpec, good: list[dict], fig_dir: Path) -> list[tuple[str, str]]:
    """TCP excess and speed against each drawn field (a sweep's figure)."""
    keys = [k for k in spec.fields if np.isfinite([_drawn(r, k) for r in good]).any()]
    if not keys:
        return []
    plt = _plt()
    fig, ax = plt.subplots(2, len(keys), figsize=(3.2 * len(keys), 5.6), squeeze=False)
    excess = np.array([1e3 * excess_growth(r) for r in good])
    speed = np.array([r["max_tcp_speed_mps"] for r in good])
    for j, key in enumerate(keys):
        x = np.array([_drawn(r, key) for r in good])
        ax[0][j].scatter(x, np.maximum(excess, 1e-6), s=8, alpha=0.6)
        ax[0][j].set_yscale("log")
        ax[1][j].scatter(x, speed, s=8, alpha=0.6, color="tab:green")
        ax[1][j].set_xlabel(key, fontsize=8)
        if spec.fields[key].kind == "log_uniform":
            ax[0][j].set_xscale("log")
            ax[1][j].set_xscale("log")
    ax[0][0].set_ylabel("TCP bound excess [mm]")
    ax[1][0].set_ylabel("max TCP speed [m/s]")
    _save(plt, fig, fig_dir / "scatter_fields.png")
    return [("Against each drawn field", "figures/scatter_fields.png")]


def _figures(spec: CampaignSpec, rows: list[dict], out: Path) -> list[tuple[str, str]]:
    plt = _plt()
    good = [r for r in rows if not r.get("error")]
    if not good:
        return []
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    push = np.array([r["push_max_n"] for r in good])
    excess = np.array([1e3 * excess_growth(r) for r in good])
    speed = np.array([r["max_tcp_speed_mps"] for r in good])
    limit = float(good[0]["speed_limit_mps"])
    faulted = np.array([_has_fault(r) for r in good])
    made = []

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    ax[0].hist(speed, bins=40, color="tab:blue")
    ax[0].axvline(limit, color="k", lw=1, label="limit")
    ax[0].axvline(SPEED_MARGIN * limit, color="r", lw=1, ls="--", label=f"{SPEED_MARGIN:.2f} x limit")
    ax[0].set(xlabel="max TCP speed [m/s]", ylabel="episodes")
    ax[0].legend()
    ax[1].hist(np.maximum(excess, 1e-6), bins=np.logspace(-6, 3, 37), color="tab:orange")
    ax[1].set_xscale("log")
    ax[1].axvline(1.0, color="r", lw=1, ls="--", label="1 mm")
    ax[1].set(xlabel="TCP bound excess beyond the start's [mm] (floored at 1e-6)", ylabel="episodes")
    ax[1].legend()
    _save(plt, fig, fig_dir / "histograms.png")
    made.append(("Histograms: the arm's worst speed and bound excess per episode", "figures/histograms.png"))

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for mask, label, color in ((~faulted, "no sensor fault", "tab:blue"), (faulted, "sensor fault", "tab:red")):
        ax[0].scatter(push[mask], np.maximum(excess[mask], 1e-6), s=8, color=color, label=label, alpha=0.6)
        ax[1].scatter(push[mask], speed[mask], s=8, color=color, label=label, alpha=0.6)
    ax[0].set_yscale("log")
    ax[0].axhline(1.0, color="r", lw=1, ls="--")
    ax[0].axvline(PUSH_RESISTED_N, color="k", lw=0.8, ls=":")
    ax[0].set(xlabel="peak push force [N]", ylabel="TCP bound excess [mm]")
    ax[1].axhline(SPEED_MARGIN * limit, color="r", lw=1, ls="--")
    ax[1].axvline(PUSH_RESISTED_N, color="k", lw=0.8, ls=":")
    ax[1].set(xlabel="peak push force [N]", ylabel="max TCP speed [m/s]")
    ax[1].legend()
    _save(plt, fig, fig_dir / "scatter_push.png")
    made.append(("Against the push force (dotted: the resisted-push limit)", "figures/scatter_push.png"))
    return made + _field_figure(spec, good, fig_dir)


def _badness(r: dict) -> tuple:
    if r.get("error"):
        return (len(INVARIANTS) + 1, 0.0, 0.0)
    failed = sum(1 for n in INVARIANTS if not r.get(n, True))
    return (failed, excess_growth(r), r["max_tcp_speed_mps"] / max(r["speed_limit_mps"], 1e-12))


def worst_episodes(rows: list[dict], k: int) -> list[dict]:
    """The k worst: most failed invariants, then the largest TCP excess, then the highest speed ratio."""
    return sorted(rows, key=_badness, reverse=True)[:k]


def plot_timeline(log: dict, title: str, path: Path) -> None:
    plt = _plt()
    t = log["t"]
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ax[0].plot(t, np.linalg.norm(log["v"], axis=1), label="TCP")
    ax[0].plot(t, np.linalg.norm(log["v_c"], axis=1), label="command", lw=0.8)
    limit = float(np.min(log["speed_limit"])) if "speed_limit" in log else math.nan
    if math.isfinite(limit):
        ax[0].axhline(limit, color="k", lw=0.8, ls="--", label="limit")
    ax[0].set_ylabel("speed [m/s]")
    ax[0].legend(loc="upper right")
    ax[1].plot(t, np.linalg.norm(log["f_human"], axis=1), label="person (true)")
    ax[1].plot(t, np.linalg.norm(log["f_ext"], axis=1), label="measured", lw=0.8)
    ax[1].set_ylabel("force [N]")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, 1e3 * log["position_excess_tcp"], label="TCP")
    ax[2].plot(t, 1e3 * log["position_excess_c"], label="command", lw=0.8)
    ax[2].set(ylabel="bound excess [mm]", xlabel="t [s]")
    ax[2].legend(loc="upper right")
    fault = log["status"].astype(int) == 8
    for a in ax:
        if fault.any():
            a.fill_between(t, 0, 1, where=fault, transform=a.get_xaxis_transform(), color="r", alpha=0.08)
    ax[0].set_title(title + " (red: fault hold)")
    _save(plt, fig, path, dpi=100)


def replay(spec: CampaignSpec, i: int, dest: Path, gif: bool = True) -> dict:
    """Episode i again from its seed, in full: log.npz + summary.json, a timeline figure and, where offscreen
    rendering works, a GIF. Returns its summary and what was written."""

    draw, scenario, result = simulate_episode(spec, i)
    result.save(dest)
    (dest / "draw.json").write_text(json.dumps(draw, indent=1, default=str))
    plot_timeline(result.log, f"episode {i}", dest / "timeline.png")
    note = None
    if gif:
        from mpic.report.video import try_render

        t = result.log["t"]
        events = [p["start"] for p in draw.get("human", [])] + [f["start"] for f in draw.get("faults", [])]
        start = max(0.0, min(events, default=0.0) - 0.3)
        overrides = tuple(spec.overrides() + overrides_of(draw))
        note = try_render(spec.scenario, spec.law, dest / "log.npz", dest / "episode.gif", start,
                          min(float(t[-1]), start + 3.0), overrides)
    return {"summary": result.summary, "gif_note": note, "dir": dest}


def write_report(spec: CampaignSpec, rows: list[dict], summary: dict, out: Path, worst: int = 3,
                 gifs: bool = True) -> Path:
    lines = [f"# Campaign {spec.name or spec.scenario}: {summary['episodes']} episodes", ""]
    if spec.description:
        lines += [spec.description.strip(), ""]
    lines += [f"Scenario `{spec.scenario}`, law `{spec.law}`, seed {spec.seed}, {spec.duration:g} s per episode; "
              f"run on {platform.machine()} / Python {platform.python_version()} with workers = {summary['workers']} "
              f"in {summary['wall_time_s']:.0f} s ({summary['resumed_episodes']} episodes from an earlier run). "
              "Every figure is measured on the simulated arm (its TCP, joints and torques), not only on the "
              "command. Episode i is rerun alone with `mpic campaign replay DIR --episode i`.", ""]
    lines += ["## Invariants", "", "| invariant | what | passed | failed | failed episodes (first 10) |",
              "|---|---|---|---|---|"]
    for name in INVARIANTS:
        s = summary[name]
        mark = "pass" if s["failed"] == 0 else "**FAIL**"
        lines.append(f"| {name} ({mark}) | {INVARIANT_TEXT[name]} | {s['passed']} | {s['failed']} | "
                     f"{', '.join(map(str, s['failed_episodes'][:10]))} |")
    lines += ["", f"Episodes that raised: {summary['errors']} "
              f"{summary['error_episodes'][:10] if summary['errors'] else ''}", ""]
    lines += ["## Figures", "",
              f"- TCP bound excess (beyond where it started) <= 1 mm in "
              f"{100 * summary['tcp_excess_within_1mm_share_pushes_le_80N']:.1f} % and <= 0.5 mm in "
              f"{100 * summary['tcp_excess_within_0_5mm_share_pushes_le_80N']:.1f} % of the episodes with pushes "
              f"<= {PUSH_RESISTED_N:.0f} N",
              f"- max commanded excess growth {summary['max_commanded_excess_growth_m']:.3g} m; max commanded speed "
              f"{summary['max_commanded_speed_mps']:.4f} m/s",
              f"- max TCP speed under a resisted push {summary['max_tcp_speed_resisted_mps']:.4f} m/s; 0.2 s after "
              f"an overpowering push {summary['max_tcp_speed_after_overpowering_push_mps']:.4f} m/s",
              f"- faults expected to latch {summary['faults_expected']}, slowest report "
              f"{summary['max_fault_latency_s'] if summary['max_fault_latency_s'] is not None else '-'} s",
              f"- TCP excess growth percentiles [m]: {_fmt_pct(summary['tcp_excess_growth_m_percentiles'])}",
              f"- max TCP speed percentiles [m/s]: {_fmt_pct(summary['max_tcp_speed_mps_percentiles'])}", ""]
    for caption, path in _figures(spec, rows, out):
        lines += [f"![{caption}]({path})", "", f"*{caption}*", ""]
    chosen = worst_episodes(rows, worst) if worst > 0 else []
    if chosen:
        lines += ["## The worst episodes, replayed", ""]
        for r in chosen:
            i = r["episode"]
            dest = out / "worst" / f"episode_{i}"
            failed = [n for n in INVARIANTS if not r.get(n, True)]
            lines.append(f"### Episode {i}" + (f" (failed: {', '.join(failed)})" if failed else ""))
            lines.append("")
            if r.get("error"):
                lines += ["It raised:", "", "```", r["error"].strip(), "```", ""]
                continue
            done = replay(spec, i, dest, gif=gifs)
            s = done["summary"]
            lines += [f"Pushes `{r.get('human', '[]')}`, faults `{r.get('faults', '[]')}`; TCP excess growth "
                      f"{1e3 * excess_growth(s):.3f} mm, max TCP speed {s['max_tcp_speed_mps']:.4f} m/s "
                      f"(the row: {1e3 * excess_growth(r):.3f} mm, {r['max_tcp_speed_mps']:.4f} m/s). "
                      f"Log: `worst/episode_{i}/log.npz`.", "",
                      f"![episode {i}](worst/episode_{i}/timeline.png)", ""]
            if (dest / "episode.gif").is_file():
                lines += [f"![episode {i}, animated](worst/episode_{i}/episode.gif)", ""]
            elif gifs and done["gif_note"]:
                lines += [f"(no GIF: {done['gif_note']})", ""]
    path = out / "REPORT.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _fmt_pct(p: dict) -> str:
    return ", ".join(f"{k} {v:.3g}" if v is not None else f"{k} -" for k, v in p.items())
