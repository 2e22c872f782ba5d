"""The feature stack: layers in a documented, versioned order, and the spec a trained model records.

Default order (FEATURE_VERSION 1), 6 channels:
0 goal_distance, 1 free, 2 unknown, 3 occupied, 4 predicted_path, 5 social_distance.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from solonav.features.grid import GridPose, LocalGrid
from solonav.features.layers import (
    FeatureInput,
    FeatureLayer,
    GoalDistanceLayer,
    ObstacleLayer,
    PredictionLayer,
    SocialDistanceLayer,
)
from solonav.utils.validation import ConfigError

FEATURE_VERSION = 1


@dataclass(frozen=True)
class FeatureSpec:
    """What a model was trained on: the feature version, the layers and channels in order, the grid."""

    version: int
    layers: tuple[tuple[str, tuple[str, ...]], ...]
    rows: int
    cols: int
    resolution: float
    layer_config: tuple[tuple[str, str], ...] = ()

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(c for _, chans in self.layers for c in chans)

    def to_dict(self) -> dict:
        return {"version": self.version, "layers": [[n, list(c)] for n, c in self.layers], "rows": self.rows,
                "cols": self.cols, "resolution": self.resolution,
                "layer_config": {k: json.loads(v) for k, v in self.layer_config}}

    @staticmethod
    def from_dict(data: dict) -> FeatureSpec:
        try:
            layer_config = tuple((k, json.dumps(v, sort_keys=True)) for k, v in data.get("layer_config", {}).items())
            return FeatureSpec(int(data["version"]), tuple((n, tuple(c)) for n, c in data["layers"]),
                               int(data["rows"]), int(data["cols"]), float(data["resolution"]), layer_config)
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"malformed feature spec {data!r}: {exc}") from None

    def check_compatible(self, other: FeatureSpec, what: str = "model") -> None:
        """Refuse a model whose feature layout or grid differs from the configuration's, saying how."""
        problems = []
        if self.version != other.version:
            problems.append(f"feature version {other.version} vs {self.version}")
        if self.channels != other.channels:
            problems.append(f"channels {list(other.channels)} vs {list(self.channels)}")
        if (self.rows, self.cols) != (other.rows, other.cols):
            problems.append(f"grid {other.rows}x{other.cols} vs {self.rows}x{self.cols}")
        if abs(self.resolution - other.resolution) > 1e-9:
            problems.append(f"resolution {other.resolution} m vs {self.resolution} m")
        if problems:
            raise ConfigError(f"the {what} does not match the configuration: " + "; ".join(problems)
                              + f" ({what} vs configuration)")


class FeatureStack:
    """Computes all layers on one grid and stacks them into float32 [C, H, W]."""

    def __init__(self, grid: LocalGrid, layers: list[FeatureLayer] | None = None) -> None:
        self.grid = grid
        self.layers = layers if layers is not None else default_layers()
        names = [layer.name for layer in self.layers]
        if len(set(names)) != len(names):
            raise ConfigError(f"feature layers must have distinct names, got {names}")

    @property
    def spec(self) -> FeatureSpec:
        return FeatureSpec(FEATURE_VERSION, tuple((layer.name, tuple(layer.channels)) for layer in self.layers),
                           self.grid.rows, self.grid.cols, float(self.grid.resolution),
                           tuple((layer.name, json.dumps(layer.config(), sort_keys=True)) for layer in self.layers))

    @property
    def channels(self) -> tuple[str, ...]:
        return self.spec.channels

    def compute(self, inputs: FeatureInput) -> np.ndarray:
        out = np.concatenate([layer.compute(self.grid, inputs) for layer in self.layers], axis=0)
        if not np.all(np.isfinite(out)):  # a layer bug must never reach the reward network
            raise FloatingPointError(f"non-finite feature values in {self.channels}")
        return out


def default_layers() -> list[FeatureLayer]:
    return [GoalDistanceLayer(), ObstacleLayer(), PredictionLayer(), SocialDistanceLayer()]


def inputs_from_observation(observation, waypoints: np.ndarray | None = None, *, yaw: float | None = None,
                            predictions: np.ndarray | None = None, use_tracker: bool = True) -> FeatureInput:
    """Feature inputs from a simulator (or ROS) observation: its scan, people tracks, and the local waypoints.

    ``waypoints`` default to the robot's goal; ``yaw`` (the grid's forward direction) defaults to the robot's
    heading.
    """
    robot = observation.robot
    waypoints = robot.goal[None] if waypoints is None else waypoints
    yaw = robot.heading if yaw is None else yaw
    scan = observation.scan
    if use_tracker:
        people, velocities = observation.people.positions, observation.people.velocities
    else:
        people, velocities = observation.humans.positions, observation.humans.velocities
    return FeatureInput(GridPose(float(robot.position[0]), float(robot.position[1]), float(yaw)),
                        float(robot.heading), waypoints, scan.ranges, scan.angles, scan.range_max, people,
                        velocities, predictions, scan_range_min=scan.range_min)
