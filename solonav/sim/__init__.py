"""The crowd simulator: world and agents, human policies, sensors and scenarios (CrowdNav-compatible).

The names below are loaded on first use (PEP 562), so importing a light module of the package (``sim.sensors``,
``sim.social``, ``sim.geometry``) does not load the world, the human policies or ORCA (pyrvo): the feature
layers read the sensors' helpers without the crowd simulator. ``from solonav.sim import World`` works as before.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "solonav.sim.humans": ("HUMAN_POLICIES",),
    "solonav.sim.obstacles": ("CircleObstacle", "ObstacleSet", "PolygonObstacle"),
    "solonav.sim.robot": ("ActionVW", "ActionXY", "RobotConfig"),
    "solonav.sim.scenarios": ("SCENARIOS", "ScenarioError", "Scene", "case_seed", "make_scene"),
    "solonav.sim.sensors": ("LidarConfig", "LidarScan", "PeopleTracks", "TrackerConfig"),
    "solonav.sim.world": ("EpisodeInfo", "Event", "HumanConfig", "Observation", "StepResult", "Trajectory", "World",
                          "WorldConfig"),
}
_MODULE_OF = {name: module for module, names in _LAZY.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    """Import the module that defines ``name`` on first use and keep the name here."""
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
