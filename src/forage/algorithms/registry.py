"""The algorithm contract: which algorithms exist, and what planning hands to the engine.

Algorithms are looked up by name. Each one is a module of ``forage.algorithms`` that provides

* ``plan(scenario) -> Plan``: the search waypoints of every robot (plain Python, before the loop);
* ``MEMORY``, the NumPy record type of its per-robot memory (one no other algorithm uses: the
  compiled loop knows which algorithm runs from it, see ``engine.loop.algorithm_of``), and
  ``memory(scenario, plan)``, those records at the start of a run;
* compiled: ``start(p, robots, waypoints)`` sets the initial modes and goals; ``board_of(world)``
  gathers, once per step, what the robots share (or None); ``decide(...)`` is one robot's decision
  for one step (its arguments: see ``engine/loop.py``); ``finished(robot)``: it will never act
  again;
* ``MODE_NAMES``: the names of its state-machine states, and ``MODE_ACTIVITY`` (their activity).

Its parameters are the scenario section named after it (``Scenario.<name>``). Importing this module
is cheap: it does not import the compiled code.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import ConfigError


@dataclass(frozen=True)
class AlgorithmInfo:
    """A registered algorithm: its name and its module."""

    name: str
    module: str
    summary: str
    uses_bus: bool  # False: it never publishes, and its runs need no message log

    def load(self) -> ModuleType:
        return importlib.import_module(self.module)


_REGISTRY: dict[str, AlgorithmInfo] = {
    "ddsa": AlgorithmInfo(
        "ddsa",
        "forage.algorithms.ddsa",
        "Distributed Deterministic Spiral Search (Fricke et al. 2016): interleaved square spirals, "
        "collect on sight, return to the pick-up point",
        uses_bus=False,
    ),
    "mmdf": AlgorithmInfo(
        "mmdf",
        "forage.algorithms.mmdf",
        "Multimodal Distributed Foraging (Dolan-Stern et al.): searchers cover equal-area partitions, "
        "then collectors claim targets in locked sectors",
        uses_bus=True,
    ),
}


def algorithm_names() -> list[str]:
    return sorted(_REGISTRY)


def get_algorithm(name: str) -> AlgorithmInfo:
    """The registered algorithm ``name``; an unknown name lists the known ones."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(
            f"unknown algorithm {name!r} (known: {', '.join(algorithm_names())})"
        ) from None


@dataclass(frozen=True)
class Plan:
    """What planning produces for every robot (robots numbered 1..N in outputs, 0..N-1 here).

    Attributes:
        waypoints: per robot, its search waypoints in order, (k, 2) float64 metres.
        regions: per robot, its search region as (outer_half_width, inner_half_width) in metres, or
            None for algorithms without regions.
    """

    waypoints: list[np.ndarray]
    regions: list[tuple[float, float]] | None = field(default=None)

    def to_dict(self) -> dict[str, Any]:
        robots = []
        for r, points in enumerate(self.waypoints):
            entry: dict[str, Any] = {"id": r + 1, "waypoints": np.round(points, 6).tolist()}
            if self.regions is not None:
                outer, inner = self.regions[r]
                entry["region"] = {"outer_half_width": outer, "inner_half_width": inner}
            robots.append(entry)
        return {"robots": robots}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Plan:
        robots = data["robots"]
        waypoints = [np.asarray(r["waypoints"], dtype=np.float64).reshape(-1, 2) for r in robots]
        regions = None
        if robots and "region" in robots[0]:
            regions = [
                (r["region"]["outer_half_width"], r["region"]["inner_half_width"]) for r in robots
            ]
        return cls(waypoints, regions)
