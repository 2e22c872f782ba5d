"""The four feature layers of the paper (section III-C), each a small class with a name and channels.

Each layer maps a :class:`FeatureInput` (what the robot senses, in world coordinates) to a float32 array
[C, H, W] on the :class:`~solonav.features.grid.LocalGrid`. Every layer returns finite values in a documented
range for any input (empty scans, no people, people on the robot, NaN or infinite ranges, far goals).

Layers are plug-ins found by name in :data:`LAYERS` (one class plus one registration, at the end of this module):
a layer's ``config()`` is what a model's feature spec records and ``from_config`` rebuilds it from (docs/features.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from solonav.features.grid import GridPose, LocalGrid
from solonav.sim.sensors import valid_returns
from solonav.sim.social import SocialDistanceConfig, social_distance_from_density
from solonav.utils.registry import Registry
from solonav.utils.validation import ConfigError, check_finite, check_positive


@dataclass
class FeatureInput:
    """One instant's inputs to the feature layers (world frame unless said otherwise).

    ``scan_ranges``/``scan_angles``: a LiDAR scan, angles relative to ``robot_heading`` (REP 117: +inf = no return;
    NaN, -inf and readings outside [``scan_range_min``, ``scan_range_max``] are invalid). ``people``/
    ``people_velocities``: tracked people (N, 2). ``waypoints``: the local path (K, 2).
    ``predictions``: each person's predicted future positions (N, T, 2), or None for constant velocity.
    """

    pose: GridPose
    robot_heading: float
    waypoints: np.ndarray
    scan_ranges: np.ndarray = field(default_factory=lambda: np.zeros(0))
    scan_angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    scan_range_max: float = math.inf
    people: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    people_velocities: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    predictions: np.ndarray | None = None
    scan_range_min: float = 0.0

    def cell_centers(self, grid: LocalGrid) -> np.ndarray:
        """World positions of the grid's cell centres at this pose, (H * W, 2), computed once per input."""
        cache = self.__dict__.setdefault("_centers", {})
        if grid not in cache:
            cache[grid] = grid.cell_centers_world(self.pose).reshape(-1, 2)
        return cache[grid]

    def advanced(self, seconds: float) -> FeatureInput:
        """These inputs with every person moved ``seconds`` ahead at their tracked velocity (constant velocity);
        the robot's pose, scan and waypoints stay. Refused when the inputs carry learned predictions, whose time
        steps this input does not know."""
        if self.predictions is not None:
            raise ConfigError("advanced: the inputs carry learned predictions; only constant-velocity inputs can be "
                              "moved ahead in time")
        moved = replace(self, people=self.people + self.people_velocities * float(seconds))
        moved.__dict__["_centers"] = self.__dict__.setdefault("_centers", {})  # same pose: the same cell centres
        return moved

    def __post_init__(self) -> None:
        self.robot_heading = check_finite("robot_heading", self.robot_heading)
        self.scan_range_min = check_positive("scan_range_min", self.scan_range_min, allow_zero=True)
        if not self.scan_range_max > self.scan_range_min:  # NaN too
            raise ConfigError(f"scan_range_max must exceed scan_range_min ({self.scan_range_min}), "
                              f"got {self.scan_range_max!r}")
        self.waypoints = _points("waypoints", self.waypoints)
        self.people = _points("people", self.people)
        self.people_velocities = _points("people_velocities", self.people_velocities)
        if len(self.people_velocities) != len(self.people):
            raise ConfigError(f"people_velocities has {len(self.people_velocities)} rows for {len(self.people)} people")
        self.scan_ranges = np.asarray(self.scan_ranges, dtype=float).reshape(-1)
        self.scan_angles = np.asarray(self.scan_angles, dtype=float).reshape(-1)
        if self.scan_ranges.shape != self.scan_angles.shape:
            raise ConfigError(f"scan has {len(self.scan_ranges)} ranges but {len(self.scan_angles)} angles")
        if not np.all(np.isfinite(self.scan_angles)):
            raise ConfigError("scan angles must be finite")
        if self.predictions is not None:
            pred = np.asarray(self.predictions, dtype=float)
            if pred.ndim != 3 or pred.shape[0] != len(self.people) or pred.shape[2] != 2:
                raise ConfigError(f"predictions must be (N={len(self.people)}, T, 2), got shape {pred.shape}")
            if not np.all(np.isfinite(pred)):
                raise ConfigError("predictions must be finite")
            self.predictions = pred


def _points(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.ndim == 1 and arr.shape[0] == 2:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ConfigError(f"{name} must be (N, 2) points, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr!r}")
    return arr


class FeatureLayer:
    """A layer: ``name``, ``channels`` and ``compute(grid, inputs) -> float32 [len(channels), H, W]``.

    ``config()`` returns the layer's parameters as JSON values (what a model records); ``from_config(params)``
    builds the layer back from them. The default ``from_config`` passes the parameters to the constructor as
    keywords, so a layer whose ``__init__`` takes its ``config()`` keys (with defaults) needs nothing more.
    """

    name: str = ""
    channels: tuple[str, ...] = ()
    depends_on_people: bool = True  # False: the people's positions never change it (computed once per time stack)

    def compute(self, grid: LocalGrid, inputs: FeatureInput) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def config(self) -> dict[str, Any]:
        """The layer's parameters, JSON values by name (none for a layer without parameters)."""
        return {}

    @classmethod
    def from_config(cls, params: Mapping[str, Any] | None = None) -> FeatureLayer:
        """The layer with these recorded parameters; a missing one takes its default, an unknown one is refused."""
        return cls(**cls.checked_params(params))

    @classmethod
    def checked_params(cls, params: Mapping[str, Any] | None) -> dict[str, Any]:
        """``params`` over the defaults' ``config()``, refusing keys the layer does not have (naming them)."""
        params = {} if params is None else params
        if not isinstance(params, Mapping):
            raise ConfigError(f"layer {cls.name!r}: parameters must be a mapping of name to value, got {params!r}")
        defaults = cls().config()
        unknown = sorted(set(params) - set(defaults))
        if unknown:
            raise ConfigError(f"layer {cls.name!r}: unknown parameter(s) {', '.join(map(repr, unknown))}; "
                              f"known: {', '.join(sorted(defaults)) or '(none)'}")
        return {**defaults, **params}


class GoalDistanceLayer(FeatureLayer):
    """Distance from each cell centre to the nearest waypoint of the local path, min-max normalised to [0, 1].

    A uniform map (all cells equally far) is all zeros.
    """

    name = "goal_distance"
    channels = ("goal_distance",)
    depends_on_people = False

    def compute(self, grid: LocalGrid, inputs: FeatureInput) -> np.ndarray:
        if len(inputs.waypoints) == 0:
            raise ConfigError("waypoints: the goal-distance layer needs at least one waypoint")
        centers = inputs.cell_centers(grid)[:, None, :]
        d = np.sqrt(((centers - inputs.waypoints[None]) ** 2).sum(-1)).min(axis=1)
        span = d.max() - d.min()
        out = (d - d.min()) / span if span > 1e-12 * max(1.0, d.max()) else np.zeros_like(d)
        return out.reshape(1, *grid.shape).astype(np.float32)


def bresenham_cells(start: tuple[int, int], ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cells of Bresenham lines from ``start`` to each end (B, 2) at once: ``cells`` (B, K, 2) and ``valid`` (B, K).

    Row k of a line is the cell at major-axis step k (k = 0 is ``start``, k = n the end); the minor coordinate
    is rounded to the nearest integer, halves toward the start, which is what the integer algorithm gives
    (it steps the minor axis only when its error term is strictly positive).
    """
    ends = np.asarray(ends, dtype=np.int64).reshape(-1, 2)
    delta = ends - np.asarray(start, dtype=np.int64)
    steps = np.abs(delta).max(axis=1)
    k = np.arange(int(steps.max()) + 1 if len(steps) else 1)
    frac = k[None, :] / np.maximum(steps, 1)[:, None]  # (B, K)
    offset = delta[:, None, :] * frac[..., None]
    cells = np.asarray(start)[None, None, :] + np.sign(offset) * np.ceil(np.abs(offset) - 0.5)
    return cells.astype(np.int64), k[None, :] <= steps[:, None]


class ObstacleLayer(FeatureLayer):
    """LiDAR returns traced with Bresenham's algorithm from the robot's cell: one-hot free / unknown / occupied.

    Cells a beam passes through are free; the cell a beam ends in is occupied (occupied wins over free);
    the rest are unknown. A beam with no return (+inf) frees the cells up to its range_max; a reading that is not a
    return (NaN, -inf, outside [range_min, range_max]: :func:`~solonav.sim.sensors.valid_returns`) is skipped.
    """

    name = "obstacles"
    channels = ("free", "unknown", "occupied")
    depends_on_people = False  # the scan's returns, people included, are what was sensed now

    def compute(self, grid: LocalGrid, inputs: FeatureInput) -> np.ndarray:
        free = np.zeros(grid.n_cells, dtype=bool)
        occupied = np.zeros(grid.n_cells, dtype=bool)
        ranges = inputs.scan_ranges
        returns = valid_returns(ranges, inputs.scan_range_min, inputs.scan_range_max)
        traced = returns | (ranges == np.inf)
        if traced.any():
            ranges, angles, returns = ranges[traced], inputs.scan_angles[traced], returns[traced]
            limit = min(inputs.scan_range_max, grid.extent() + grid.resolution)
            hit = returns & (ranges <= limit)
            length = np.minimum(ranges, limit)
            rel = angles + (inputs.robot_heading - inputs.pose.yaw)
            ends = grid.local_to_cell(np.stack([length * np.cos(rel), length * np.sin(rel)], axis=1))
            # Many beams end in the same cell: trace each distinct (end cell, hit) once.
            span = 4 * (grid.rows + grid.cols) + 8
            keys = ((ends[:, 0] + span) * (2 * span) + ends[:, 1] + span) * 2 + hit
            _, first = np.unique(keys, return_index=True)
            ends, hit = ends[first], hit[first]
            cells, on_line = bresenham_cells(grid.robot_cell, ends)
            last = on_line.sum(axis=1) - 1
            inside = grid.inside(cells) & on_line
            states = grid.state_of(cells)
            is_hit_end = np.zeros_like(on_line)
            is_hit_end[np.arange(len(last)), last] = hit
            free[states[inside & ~is_hit_end]] = True
            occupied[states[inside & is_hit_end]] = True
        free &= ~occupied
        out = np.empty((3, grid.n_cells), dtype=np.float32)
        out[0] = free
        out[1] = ~(free | occupied)
        out[2] = occupied
        return out.reshape(3, *grid.shape)


@dataclass
class PredictionLayerConfig:
    gamma: float = 0.9
    clip: float = 3.0

    def __post_init__(self) -> None:
        if not 0 < check_finite("prediction.gamma", self.gamma) <= 1:
            raise ConfigError(f"prediction.gamma must be in (0, 1], got {self.gamma!r}")
        check_positive("prediction.clip", self.clip)


class PredictionLayer(FeatureLayer):
    """Equations 4-5: phi_ij = -sum_n alpha_nij gamma^t over each person's predicted path, clipped to [-clip, 0].

    Each path starts at the person's current position; t is the order of a cell along it (t = 0 for the cell
    the person stands in, counting cells off the grid too, so t reflects time); a cell counts once per person,
    at its first visit. Without predictions, constant velocity over ``horizon`` seconds at ``dt`` steps.
    """

    name = "predicted_trajectories"
    channels = ("predicted_path",)

    def __init__(self, config: PredictionLayerConfig | None = None, horizon: float = 4.8, dt: float = 0.4) -> None:
        self.settings = config or PredictionLayerConfig()
        self.horizon = check_positive("prediction.horizon", horizon)
        self.dt = check_positive("prediction.dt", dt)

    def config(self) -> dict[str, Any]:
        return {"gamma": self.settings.gamma, "clip": self.settings.clip, "horizon": self.horizon, "dt": self.dt}

    @classmethod
    def from_config(cls, params: Mapping[str, Any] | None = None) -> PredictionLayer:
        p = cls.checked_params(params)
        return cls(PredictionLayerConfig(p["gamma"], p["clip"]), p["horizon"], p["dt"])

    def future(self, inputs: FeatureInput) -> np.ndarray:
        if inputs.predictions is not None:
            return inputs.predictions
        steps = np.arange(1, int(round(self.horizon / self.dt)) + 1) * self.dt
        return inputs.people[:, None, :] + inputs.people_velocities[:, None, :] * steps[None, :, None]

    def compute(self, grid: LocalGrid, inputs: FeatureInput) -> np.ndarray:
        out = np.zeros(grid.n_cells)
        n = len(inputs.people)
        if n:
            path = np.concatenate([inputs.people[:, None], self.future(inputs)], axis=1)  # (N, T+1, 2)
            seg = np.diff(path, axis=1)
            longest = float(np.sqrt((seg**2).sum(-1)).max()) if seg.size else 0.0
            samples = max(2, int(math.ceil(longest / (grid.resolution / 4))) + 1)
            u = np.linspace(0.0, 1.0, samples)[:-1]
            pts = (path[:, :-1, None, :] + seg[:, :, None, :] * u[None, None, :, None]).reshape(n, -1, 2)
            pts = np.concatenate([pts, path[:, -1:]], axis=1)
            cells = grid.world_to_cell(pts, inputs.pose)  # (N, P, 2)
            changed = np.any(cells[:, 1:] != cells[:, :-1], axis=-1)
            order = np.concatenate([np.zeros((n, 1), np.int64), np.cumsum(changed, axis=1)], axis=1)
            inside = grid.inside(cells)
            # Orders grow along each path, so a cell's first visit by a person is its first occurrence.
            keys = (np.arange(n)[:, None] * grid.n_cells + grid.state_of(cells))[inside]
            keys, first = np.unique(keys, return_index=True)
            weights = self.settings.gamma ** order[inside][first].astype(float)
            out = -np.bincount(keys % grid.n_cells, weights=weights, minlength=grid.n_cells)
            out = np.maximum(out, -self.settings.clip) + 0.0  # no negative zeros
        return out.reshape(1, *grid.shape).astype(np.float32)


@dataclass
class SocialLayerConfig:
    alpha: float = 0.25
    beta: float = 0.2
    count_robot: bool = True
    social: SocialDistanceConfig = field(default_factory=SocialDistanceConfig)

    def __post_init__(self) -> None:
        check_positive("social_layer.alpha", self.alpha)
        check_positive("social_layer.beta", self.beta)
        if not isinstance(self.count_robot, bool | np.bool_):
            raise ConfigError(f"social_layer.count_robot must be true or false, got {self.count_robot!r}")


class SocialDistanceLayer(FeatureLayer):
    """Equations 6-7: inside each person's resilient social distance d_s, phi = alpha (d^beta - d_s^beta) / d_s^beta.

    d is the distance from the cell centre to the person; rho = 1 + the other people (and the robot, as the
    authors' code) within 2 m; the strongest (most negative) value where circles overlap. Range [-alpha, 0].
    """

    name = "social_distance"
    channels = ("social_distance",)

    def __init__(self, config: SocialLayerConfig | None = None) -> None:
        self.settings = config or SocialLayerConfig()

    def config(self) -> dict[str, Any]:
        s = self.settings
        return {"alpha": s.alpha, "beta": s.beta, "count_robot": s.count_robot, "density_radius":
                s.social.density_radius, "d_min": s.social.d_min, "d_max": s.social.d_max}

    @classmethod
    def from_config(cls, params: Mapping[str, Any] | None = None) -> SocialDistanceLayer:
        p = cls.checked_params(params)
        social = SocialDistanceConfig(p["density_radius"], p["d_min"], p["d_max"])
        return cls(SocialLayerConfig(p["alpha"], p["beta"], p["count_robot"], social))

    def social_distances(self, inputs: FeatureInput) -> np.ndarray:
        s = self.settings
        people = inputs.people
        diff = people[:, None] - people[None]
        rho = ((diff**2).sum(-1) <= s.social.density_radius**2).sum(axis=1)  # the person + the others nearby
        if s.count_robot:
            rho = rho + (((people - inputs.pose.position) ** 2).sum(-1) <= s.social.density_radius**2)
        return social_distance_from_density(rho.astype(float), s.social)

    def compute(self, grid: LocalGrid, inputs: FeatureInput) -> np.ndarray:
        out = np.zeros(grid.n_cells)
        if len(inputs.people):
            s = self.settings
            d_s = self.social_distances(inputs)  # (N,)
            centers = inputs.cell_centers(grid)[:, None, :]
            # (d / d_s)^beta grows with d / d_s, so the strongest person at a cell is the one with the least ratio.
            ratio = (np.sqrt(((centers - inputs.people[None]) ** 2).sum(-1)) / d_s[None]).min(axis=1)
            out = np.where(ratio <= 1.0, s.alpha * (np.minimum(ratio, 1.0) ** s.beta - 1.0), 0.0)
        return out.reshape(1, *grid.shape).astype(np.float32)


class ArrivalConflictLayer(FeatureLayer):
    """Who will be at a cell when the robot gets there: phi = -clip(1 - gap / reach, 0, 1), range [-1, 0].

    The robot is taken to reach each cell centre in a straight line at ``speed`` (arrival time t = distance /
    speed); each tracked person moves on at their tracked velocity (constant velocity, what the safety check
    assumes); ``gap`` is the smallest distance between the cell centre and any person over the arrival window
    [t - ``window``, t + ``window``] (from 0), less ``radius`` (the robot's and a person's radii together). So -1
    where a person's disc would overlap the robot's on arrival, 0 where everyone stays ``reach`` or more away. Unlike
    the predicted-trajectory layer (equations 4-5), which marks a person's whole path whenever they pass, this says
    *when*: the cell a person crosses now and the one they will cross as the robot arrives differ. Not one of the
    paper's four layers; a model lists it in its spec by name (``solonav train --layers``).
    """

    name = "arrival_conflict"
    channels = ("arrival_conflict",)

    def __init__(self, speed: float = 1.0, window: float = 0.5, radius: float = 0.6, reach: float = 0.5) -> None:
        self.speed = check_positive("arrival_conflict.speed", speed)
        self.window = check_positive("arrival_conflict.window", window, allow_zero=True)
        self.radius = check_positive("arrival_conflict.radius", radius, allow_zero=True)
        self.reach = check_positive("arrival_conflict.reach", reach)

    def config(self) -> dict[str, Any]:
        return {"speed": self.speed, "window": self.window, "radius": self.radius, "reach": self.reach}

    def compute(self, grid: LocalGrid, inputs: FeatureInput) -> np.ndarray:
        out = np.zeros(grid.n_cells)
        if len(inputs.people):
            centers = inputs.cell_centers(grid)  # (C, 2)
            arrival = np.sqrt(((centers - inputs.pose.position) ** 2).sum(-1)) / self.speed
            start = np.maximum(arrival - self.window, 0.0)[:, None, None]
            end = (arrival + self.window)[:, None, None]
            first = inputs.people[None] + inputs.people_velocities[None] * start  # (C, N, 2): the window's ends
            travel = inputs.people_velocities[None] * (end - start)
            offset = centers[:, None, :] - first
            length2 = (travel**2).sum(-1)
            along = np.clip((offset * travel).sum(-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
            distance = np.sqrt(((offset - along[..., None] * travel) ** 2).sum(-1)).min(axis=1)
            out = -np.clip(1.0 - (distance - self.radius) / self.reach, 0.0, 1.0) + 0.0  # no negative zeros
        return out.reshape(1, *grid.shape).astype(np.float32)


LAYERS: Registry[type[FeatureLayer]] = Registry("feature layer")
"""Feature layers by name: the name a model's spec records and ``FeatureStack.from_spec`` looks up. A layer is
registered under its class's ``name``; a new one is one class plus one ``LAYERS.register(MyLayer.name, MyLayer)``."""
LAYERS.register(GoalDistanceLayer.name, GoalDistanceLayer, description="distance to the local path, [0, 1]")
LAYERS.register(ObstacleLayer.name, ObstacleLayer, description="LiDAR free / unknown / occupied, one-hot")
LAYERS.register(PredictionLayer.name, PredictionLayer, description="people's predicted paths, [-clip, 0]")
LAYERS.register(SocialDistanceLayer.name, SocialDistanceLayer, description="resilient social distance, [-alpha, 0]")
LAYERS.register(ArrivalConflictLayer.name, ArrivalConflictLayer,
                description="people where the robot would be on arrival (constant velocity), [-1, 0]")
