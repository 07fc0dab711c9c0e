"""Run one scenario with one Cartesian law on the MuJoCo plant: set up (setup.py), the closed loop (loop.py), the log
decoded (decode.py), the figures (metrics.py). The names of those modules that callers use are re-exported here."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mpic._core import CartesianLaw
from mpic.api import Controller
from mpic.sim.decode import CONTROLLER_LOG_FIELDS, LOG_FIELDS, PLANT_LOG_FIELDS, RUN_LOG_FIELDS, decode
from mpic.sim.loop import MovingLimits, Trace, simulate
from mpic.sim.metrics import summarise
from mpic.sim.scenario import Scenario
from mpic.sim.setup import (
    TOOL_DOWN,
    Reference,
    build_controller_model,
    build_plant,
    build_reference,
    impedance_targets,
    inverse_kinematics,
    tare,
)

__all__ = ["CONTROLLER_LOG_FIELDS", "LOG_FIELDS", "PLANT_LOG_FIELDS", "RUN_LOG_FIELDS", "TOOL_DOWN", "Controller",
           "MovingLimits", "Reference", "RunResult", "Trace", "build_controller_model", "build_plant",
           "build_reference", "decode", "impedance_targets", "inverse_kinematics", "run", "simulate", "summarise",
           "tare"]


@dataclass
class RunResult:
    scenario: Scenario
    law: str
    log: dict[str, np.ndarray]
    summary: dict

    def save(self, out: Path) -> Path:
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / "log.npz", **self.log)
        (out / "summary.json").write_text(json.dumps(self.summary, indent=2))
        return out


def run(scenario: Scenario, law: str, progress=None) -> RunResult:
    """Simulates `scenario` with the Cartesian `law` (mpic, impedance, clamped_impedance); ADRC (or the
    scenario's joint tracker) underneath in every case."""
    params = scenario.controller_parameters()
    params.cartesian_law = CartesianLaw.__members__[law]
    robot = build_controller_model(scenario, params)
    ref = build_reference(scenario, params.period, params.mpic.Np)
    plant = build_plant(scenario)
    plant.reset(inverse_kinematics(robot, scenario.robot.q_seed, ref.start, TOOL_DOWN, params.period))
    tau_hold = plant.hold()
    if scenario.model_error.tare:
        params.wrench.bias = tare(plant, params)
    controller = Controller(robot, params)
    plant.set_effort_limit(controller.torque_limit)
    controller.reset(0.0, plant.q.copy(), plant.qd.copy(), tau_hold)  # bumpless from the holding torque
    trace = simulate(scenario, controller, plant, ref, progress)
    log = decode(trace, controller, scenario, ref)
    return RunResult(scenario, law, log, summarise(log, law, scenario, trace.wall, controller.parameters))
