"""The draws of a campaign's episodes: episode i's overrides of the scenario (dotted keys, as `--set`), each field
from its own generator seeded by (seed, i, crc32 of its name), so episode i is reproducible alone and adding a field
changes no other's draws."""

from __future__ import annotations

import json
import re
import zlib
from typing import TYPE_CHECKING, Any

import numpy as np

from mpic.sim.scenario import Scenario
from mpic.sim.trajectory import build_path

if TYPE_CHECKING:
    from mpic.campaign.spec import CampaignSpec

# A field key with an element index, `name[i]`.
INDEXED_KEY = re.compile(r"^(?P<key>[A-Za-z0-9_.]+)\[(?P<i>\d+)\]$")


def yaml_value(value: Any) -> str:
    """A value as an override's right-hand side (JSON, with YAML's infinities)."""
    return json.dumps(value).replace("Infinity", ".inf").replace("NaN", ".nan")


def base_value(scenario: Scenario, key: str) -> Any:
    """The scenario's own value of a dotted field (`controller.*` and `bounds.*` with their defaults)."""
    parts = key.split(".")
    if parts[0] == "controller":
        obj: Any = scenario.controller_parameters()
    elif parts[0] == "bounds":
        obj = scenario.bounds_in_task_frame()
    else:
        obj = scenario
        parts = ["", *parts]
    for p in parts[1:]:
        if isinstance(obj, dict):
            if p not in obj:
                raise KeyError(p)
            obj = obj[p]
        elif hasattr(obj, p) and not p.startswith("_"):
            obj = getattr(obj, p)
        else:
            raise KeyError(p)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, tuple):
        return list(obj)
    return obj


def rng_for(seed: int, episode: int, name: str) -> np.random.Generator:
    return np.random.default_rng([seed, episode, zlib.crc32(name.encode())])


def draw_episode(spec: CampaignSpec, i: int) -> dict:
    """The overrides of episode i (dotted keys, as `--set`), each drawn from its own generator."""
    scenario = spec.base_scenario()
    duration = spec.duration
    draw: dict = {"task.duration": duration}
    if spec.pushes is not None:
        draw["human"] = spec.pushes.draw(rng_for(spec.seed, i, "pushes"), duration)
    if spec.bound is not None:
        start = build_path(scenario.task.path).sample(scenario.period, scenario.task.lead_in,
                                                      scenario.task.tail).p[0]
        draw.update(spec.bound.draw(rng_for(spec.seed, i, "bound"), start))
        if spec.wall is not None:
            draw["walls"] = spec.wall.draw(rng_for(spec.seed, i, "wall"), draw, start, duration)
    for key, dist in spec.fields.items():
        m = INDEXED_KEY.match(key)
        name = m.group("key") if m else key
        rng = rng_for(spec.seed, i, key)
        if m:
            current = list(draw.get(name, base_value(scenario, name)))
            k = int(m.group("i"))
            current[k] = dist.draw(rng, current[k])
            draw[name] = current
        else:
            draw[name] = dist.draw(rng, base_value(scenario, name))
    if spec.faults is not None:
        draw["faults"] = spec.faults.draw(rng_for(spec.seed, i, "faults"), duration)
    if spec.impedance is not None:
        imp = scenario.controller_parameters().mpic.impedance
        draw["impedance_changes"] = spec.impedance.draw(rng_for(spec.seed, i, "impedance"), duration,
                                                        np.asarray(imp.K).tolist(), np.asarray(imp.D).tolist(),
                                                        draw.get("human", []))
    draw["laws"] = [spec.law]
    return draw


def overrides_of(draw: dict) -> list[str]:
    return [f"{k}={yaml_value(v)}" for k, v in draw.items()]
