"""The force in the prediction: the contact model and the force limit on the plant (contact_hand), and nothing
changed without a contact."""

from __future__ import annotations

import numpy as np
from mpic.report.contact import contact_metrics, contact_section, contact_sweep_section
from mpic.report.plots import plot_contact
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario


def _run(name: str, overrides: list[str]):
    return run(load_scenario(name, quick=True, overrides=overrides), "mpic")


def test_the_force_limit_on_the_predicted_force_lowers_the_peak(tmp_path):
    # The force prediction alone: the energy tank off in both (it also stops the reference pressing on into the hand).
    constant = _run("contact_hand", ["controller.contact.enabled=false", "controller.tank.enabled=false"])
    model = _run("contact_hand", ["controller.tank.enabled=false"])
    c, m = contact_metrics(constant.log, 5000.0), contact_metrics(model.log, 5000.0)
    assert c["contact"] and m["contact"]
    # Measured on this contact (5 kN/m at 0.2 m/s, limit 40 N): 91 N with the force held, 49 N with the model.
    assert m["peak_n"] <= 0.7 * c["peak_n"]
    assert m["peak_n"] <= 280.0  # ISO/TS 15066's transient limit of the hand (2 × 140 N)
    # The estimate the MPIC predicts with ends within 20 % of the spring's stiffness.
    assert abs(m["stiffness_end"] - 5000.0) <= 0.2 * 5000.0
    # Without a model, the predicted force is the measured one, held.
    np.testing.assert_array_equal(constant.log["predicted_force"], constant.log["f_ext"])
    assert (constant.log["contact_stiffness"] == 0.0).all()
    plot_contact({"mpic": model.log}, "contact", tmp_path / "contact.png")
    assert (tmp_path / "contact.png").stat().st_size > 0
    assert any("contact_hand" in line or "hand" in line for line in contact_section({"hand": {"model": m}}))
    # The sweep's row: the stopping force v²/(2a) · k = 0.2² / 20 · 5000 N, the peaks and shares held → default.
    a = {"acceleration_limit": 10.0}
    sweep = contact_sweep_section({(5000.0, 0.2): {"held": {**c, **a}, "default": {**m, **a}}})
    row = next(line for line in sweep if line.startswith("| 5 kN/m, 0.2 m/s |"))
    assert row.startswith(f"| 5 kN/m, 0.2 m/s | 10.0 | {c['peak_after_20ms_n']:.1f} → {m['peak_after_20ms_n']:.1f} |")


def test_without_a_contact_the_controller_is_unchanged():
    # In free space (pfl_fast: no surface, no person) the estimator never sees a contact: the same torques.
    on = _run("pfl_fast", ["task.duration=1.0"])
    off = _run("pfl_fast", ["task.duration=1.0", "controller.contact.enabled=false"])
    assert (on.log["contact_stiffness"] == 0.0).all()
    np.testing.assert_array_equal(on.log["tau"], off.log["tau"])
