"""The feature stack: layers in a documented, versioned order, and the spec a trained model records.

Default order (FEATURE_VERSION 1), 6 channels:
0 goal_distance, 1 free, 2 unknown, 3 occupied, 4 predicted_path, 5 social_distance.

A model's :class:`FeatureSpec` records each layer's registered name, channels and parameters;
``FeatureStack.from_spec(spec)`` rebuilds that very stack (grid and layers, found by name in ``LAYERS``), as Nav2
lists its costmap layers by name. A spec that records no parameters for a layer (no ``layer_config`` entry) means
that layer's defaults.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from solonav.features.grid import GridPose, LocalGrid
from solonav.features.layers import LAYERS, FeatureInput, FeatureLayer
from solonav.utils.validation import ConfigError

FEATURE_VERSION = 1
DEFAULT_LAYERS = ("goal_distance", "obstacles", "predicted_trajectories", "social_distance")
"""The layers ``FeatureStack(grid)`` builds for new training, in FEATURE_VERSION 1's order."""


def _canonical(name: str, params: Mapping[str, Any]) -> str:
    if not isinstance(params, Mapping):
        raise ConfigError(f"layer {name!r}: parameters must be a mapping of name to value, got {params!r}")
    try:
        return json.dumps(dict(params), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"layer {name!r}: parameters must be finite JSON values, got {params!r} ({exc})") from None


@dataclass(frozen=True)
class LayerSpec:
    """One layer of a spec: its registered name, its channels, and its parameters as canonical JSON (None: the
    model recorded none, which means the layer's defaults)."""

    name: str
    channels: tuple[str, ...]
    params_json: str | None = None

    @staticmethod
    def of(layer: FeatureLayer) -> LayerSpec:
        return LayerSpec(layer.name, tuple(layer.channels), _canonical(layer.name, layer.config()))

    @property
    def params(self) -> dict[str, Any] | None:
        return None if self.params_json is None else json.loads(self.params_json)

    def effective_params(self) -> dict[str, Any]:
        """The recorded parameters over the registered layer's defaults (what ``build`` gives the layer)."""
        recorded = self.params or {}
        return {**LAYERS[self.name].from_config(None).config(), **recorded} if self.name in LAYERS else recorded

    def build(self) -> FeatureLayer:
        """The layer by its registered name, with the recorded parameters."""
        return LAYERS[self.name].from_config(self.params)


@dataclass(frozen=True)
class FeatureSpec:
    """What a model was trained on: the feature version, the layers (names, channels, parameters) in order, the
    grid (``behind``: its rows behind the robot; recorded only when not 0, so the paper's grid reads as before)."""

    version: int
    layers: tuple[LayerSpec, ...]
    rows: int
    cols: int
    resolution: float
    behind: int = 0

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(c for layer in self.layers for c in layer.channels)

    @property
    def grid(self) -> LocalGrid:
        return LocalGrid(self.rows, self.cols, self.resolution, self.behind)

    def to_dict(self) -> dict:
        data = {"version": self.version, "layers": [[la.name, list(la.channels)] for la in self.layers],
                "rows": self.rows, "cols": self.cols, "resolution": self.resolution,
                "layer_config": {la.name: la.params for la in self.layers if la.params_json is not None}}
        if self.behind:
            data["behind"] = self.behind
        return data

    @staticmethod
    def from_dict(data: dict) -> FeatureSpec:
        """Read a model file's ``feature_spec``; a layer missing from ``layer_config`` takes its defaults."""
        try:
            config = data.get("layer_config", {})
            names = [name for name, _ in data["layers"]]
            if not isinstance(config, Mapping) or set(config) - set(names):
                raise ValueError(f"layer_config must map the spec's layers {names} to their parameters")
            layers = tuple(LayerSpec(str(name), tuple(str(c) for c in chans),
                                     _canonical(name, config[name]) if name in config else None)
                           for name, chans in data["layers"])
            behind = data.get("behind", 0)
            if not isinstance(behind, int) or isinstance(behind, bool):
                raise ValueError(f"behind must be a whole number of rows, got {behind!r}")
            return FeatureSpec(int(data["version"]), layers, int(data["rows"]), int(data["cols"]),
                               float(data["resolution"]), behind)
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"malformed feature spec {data!r}: {exc}") from None

    def check_compatible(self, other: FeatureSpec, what: str = "model", against: str = "configuration") -> None:
        """Refuse a model whose feature layout, layer parameters or grid differ from this (the configuration's)
        spec, naming each difference with both values (the model's first)."""
        problems = []
        if self.version != other.version:
            problems.append(f"feature version {other.version} vs {self.version}")
        if self.channels != other.channels:
            problems.append(f"channels {list(other.channels)} vs {list(self.channels)}")
        names, other_names = [la.name for la in self.layers], [la.name for la in other.layers]
        if names != other_names:
            problems.append(f"layers {other_names} vs {names}")
        else:
            problems += [p for mine, theirs in zip(self.layers, other.layers, strict=True)
                         for p in _param_differences(theirs, mine)]
        if (self.rows, self.cols) != (other.rows, other.cols):
            problems.append(f"grid {other.rows}x{other.cols} vs {self.rows}x{self.cols}")
        if abs(self.resolution - other.resolution) > 1e-9:
            problems.append(f"resolution {other.resolution} m vs {self.resolution} m")
        if self.behind != other.behind:
            problems.append(f"rows behind the robot {other.behind} vs {self.behind}")
        if problems:
            raise ConfigError(f"the {what} does not match the {against}: " + "; ".join(problems)
                              + f" ({what} vs {against})")


def _param_differences(theirs: LayerSpec, mine: LayerSpec) -> list[str]:
    a, b = theirs.effective_params(), mine.effective_params()

    def shown(params: dict, key: str) -> str:
        return repr(params[key]) if key in params else "(none)"

    return [f"layer {mine.name!r} parameter {key!r} {shown(a, key)} vs {shown(b, key)}"
            for key in sorted(set(a) | set(b)) if key not in a or key not in b or a[key] != b[key]]


class FeatureStack:
    """Computes all layers on one grid and stacks them into float32 [C, H, W].

    ``FeatureStack(grid)`` builds the default layers (new training); ``FeatureStack.from_spec(spec)`` rebuilds a
    model's own stack from its recorded spec (planning, ranking, further training on a model's features).
    """

    def __init__(self, grid: LocalGrid, layers: list[FeatureLayer] | None = None) -> None:
        self.grid = grid
        self.layers = layers if layers is not None else default_layers()
        names = [layer.name for layer in self.layers]
        if len(set(names)) != len(names):
            raise ConfigError(f"feature layers must have distinct names, got {names}")

    @classmethod
    def from_spec(cls, spec: FeatureSpec) -> FeatureStack:
        """The stack ``spec`` records: its grid, and each layer by registered name with its recorded parameters."""
        stack = cls(spec.grid, [layer.build() for layer in spec.layers])
        # A layer registered under another name than its own, or whose channels differ, is refused here.
        stack.spec.check_compatible(spec, what="feature spec", against="stack its registered layers build")
        return stack

    @property
    def spec(self) -> FeatureSpec:
        return FeatureSpec(FEATURE_VERSION, tuple(LayerSpec.of(layer) for layer in self.layers),
                           self.grid.rows, self.grid.cols, float(self.grid.resolution), self.grid.behind)

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(c for layer in self.layers for c in layer.channels)

    def compute(self, inputs: FeatureInput) -> np.ndarray:
        return self._finite(np.concatenate([layer.compute(self.grid, inputs) for layer in self.layers], axis=0))

    def compute_ahead(self, inputs: FeatureInput, seconds: Sequence[float]) -> np.ndarray:
        """The features [K, C, H, W] of the scene as predicted ``seconds[k]`` ahead (people moved at constant
        velocity, :meth:`FeatureInput.advanced`), what the space-time objective plans on: the same as
        ``compute(inputs.advanced(t))`` for each t, with the layers that do not depend on the people computed once."""
        parts = []
        for layer in self.layers:
            if layer.depends_on_people:
                parts.append(np.stack([layer.compute(self.grid, inputs.advanced(t)) for t in seconds]))
            else:
                parts.append(np.broadcast_to(layer.compute(self.grid, inputs), (len(seconds), len(layer.channels),
                                                                                 *self.grid.shape)))
        return self._finite(np.concatenate(parts, axis=1))

    def _finite(self, features: np.ndarray) -> np.ndarray:
        """``features``, refused if any value is not finite: a layer bug must never reach the reward network."""
        if not np.all(np.isfinite(features)):
            raise FloatingPointError(f"non-finite feature values in {self.channels}")
        return features


def default_layers() -> list[FeatureLayer]:
    """The FEATURE_VERSION 1 layers with their default parameters, built by name from ``LAYERS``."""
    return [LAYERS[name]() for name in DEFAULT_LAYERS]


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
