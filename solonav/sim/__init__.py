"""The crowd simulator: world and agents, human policies, sensors and scenarios (CrowdNav-compatible)."""

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.robot import ActionVW, ActionXY, RobotConfig
from solonav.sim.scenarios import SCENARIOS, ScenarioError, Scene, case_seed, make_scene
from solonav.sim.sensors import LidarConfig, LidarScan, PeopleTracks, TrackerConfig
from solonav.sim.world import (
    EpisodeInfo,
    Event,
    HumanConfig,
    Observation,
    StepResult,
    Trajectory,
    World,
    WorldConfig,
)

__all__ = [
    "SCENARIOS",
    "ActionVW",
    "ActionXY",
    "CircleObstacle",
    "EpisodeInfo",
    "Event",
    "HumanConfig",
    "LidarConfig",
    "LidarScan",
    "ObstacleSet",
    "Observation",
    "PeopleTracks",
    "PolygonObstacle",
    "RobotConfig",
    "Scene",
    "ScenarioError",
    "StepResult",
    "TrackerConfig",
    "Trajectory",
    "World",
    "WorldConfig",
    "case_seed",
    "make_scene",
]
