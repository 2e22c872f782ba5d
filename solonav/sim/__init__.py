"""The crowd simulator: world and agents, human policies, sensors and scenarios (CrowdNav-compatible).

The names below are loaded on first use (PEP 562), so importing a light module of the package (``sim.sensors``,
``sim.social``, ``sim.geometry``) does not load the world, the human policies or ORCA (pyrvo): the feature
layers read the sensors' helpers without the crowd simulator. ``from solonav.sim import World`` works as before.
"""

from __future__ import annotations

from solonav.utils.lazy import lazy_exports

_LAZY = {
    "solonav.sim.humans": ("HUMAN_POLICIES",),
    "solonav.sim.obstacles": ("CircleObstacle", "ObstacleSet", "PolygonObstacle"),
    "solonav.sim.robot": ("ActionVW", "ActionXY", "RobotConfig"),
    "solonav.sim.scenarios": ("SCENARIOS", "ScenarioError", "Scene", "case_seed", "make_scene"),
    "solonav.sim.sensors": ("LidarConfig", "LidarScan", "PeopleTracks", "TrackerConfig"),
    "solonav.sim.world": ("EpisodeInfo", "Event", "HumanConfig", "Observation", "StepResult", "Trajectory", "World",
                          "WorldConfig"),
}
__getattr__, __dir__, __all__ = lazy_exports(globals(), {name: module for module, names in _LAZY.items()
                                                         for name in names})
