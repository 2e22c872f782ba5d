"""Layer 2 of the navigation stack: a roadmap planner on the generalised Voronoi diagram of a static map's free space.

Construction (once per map and robot radius, or taken from a :class:`~solonav.planning.roadmap.RoadmapCache`):
the free space's clearance geometry (:mod:`solonav.planning.free_space`), then the Voronoi roadmap on it
(:mod:`solonav.planning.roadmap`).

A query connects the start and the goal to their nearest visible roadmap nodes (segments whose clearance is at
least the robot radius), runs Dijkstra on the roadmap, smooths the polyline (:mod:`solonav.planning.smoothing`:
shortcuts that keep the clearance of the stretch they replace, capped at ``preferred_clearance``, so the path stays
on a corridor's centre line and straightens in open space) and resamples it every ``waypoint_spacing`` metres.
When the roadmap cannot join the two (an end sees no roadmap node, or a passage too narrow for the roadmap's
resolution), the planner falls back to a shortest path over the 8-connected grid of cells that leave the robot
room, so every goal in the start's free region is reached; goals in other regions raise :class:`PlanningError`.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from solonav.planning.free_space import FreeSpace, PlanningError, segment_samples
from solonav.planning.maps import DEFAULT_OCCUPIED_THRESHOLD, OccupancyMap
from solonav.planning.roadmap import Roadmap, RoadmapCache, VoronoiRoadmap
from solonav.planning.smoothing import PathSmoother, resample
from solonav.utils.validation import ConfigError, check_finite, check_positive

_DISTANCE_CACHE = 4096  # path lengths kept by VoronoiPlanner.distance


@dataclass(frozen=True, eq=False)
class Path:
    """A planned path: ``waypoints`` (N, 2) in world coordinates from the start to the goal (both included), at
    most about ``waypoint_spacing`` apart; ``length`` its length in metres; ``vertices`` the corners of the smoothed
    polyline (the waypoints lie on it); ``min_clearance`` the least clearance along it; ``source`` ``"roadmap"`` or
    ``"grid"`` (the fallback)."""

    waypoints: np.ndarray
    length: float
    vertices: np.ndarray
    min_clearance: float
    source: str = "roadmap"

    def __len__(self) -> int:
        return len(self.waypoints)


class VoronoiPlanner:
    """Global planner on the generalised Voronoi diagram of ``occupancy_map``'s free space for a disc robot.

    ``robot_radius`` (m): every point of a path keeps at least this clearance. ``waypoint_spacing`` (m): the
    longest gap between waypoints. ``preferred_clearance`` (m, at least the radius): smoothing may straighten the
    path wherever it keeps this much clearance; below it, shortcuts must keep the clearance of the roadmap stretch
    they replace (so paths stay centred in corridors and doors). ``unknown_is_obstacle``: whether unknown cells are
    obstacles (default yes); ``occupied_threshold``: the occupancy percent from which a cell is an obstacle.
    The roadmap is built here, or taken from ``cache`` (a :class:`RoadmapCache` shared by planners on the same
    maps) when one is given.
    """

    def __init__(self, occupancy_map: OccupancyMap, robot_radius: float, *, waypoint_spacing: float = 0.5,
                 preferred_clearance: float = 1.0, unknown_is_obstacle: bool = True,
                 occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD, cache: RoadmapCache | None = None) -> None:
        if not isinstance(occupancy_map, OccupancyMap):
            raise ConfigError(f"VoronoiPlanner needs an OccupancyMap, got {type(occupancy_map).__name__}")
        if cache is not None and not isinstance(cache, RoadmapCache):
            raise ConfigError(f"VoronoiPlanner cache must be a RoadmapCache or None, got {type(cache).__name__}")
        self.map = occupancy_map
        self.robot_radius = check_positive("robot_radius", robot_radius)
        self.waypoint_spacing = check_positive("waypoint_spacing", waypoint_spacing)
        self.preferred_clearance = max(check_positive("preferred_clearance", preferred_clearance), self.robot_radius)
        if not isinstance(unknown_is_obstacle, bool | np.bool_):
            raise ConfigError(f"unknown_is_obstacle must be a bool, got {unknown_is_obstacle!r}")
        self.unknown_is_obstacle = bool(unknown_is_obstacle)
        self.occupied_threshold = occupied_threshold
        self.resolution = occupancy_map.resolution
        self._step = self.resolution / 2  # sampling step of segment checks
        key = (occupancy_map.fingerprint(), self.robot_radius, self.unknown_is_obstacle, occupied_threshold)
        self._space, self._roadmap = self._build() if cache is None else cache.get(key, self._build)
        # Smoothing may give up one cell of clearance below the replaced stretch's.
        self._smoother = PathSmoother(self._space, self.preferred_clearance, self._step, self.resolution)
        self._lengths: OrderedDict = OrderedDict()

    def _build(self) -> tuple[FreeSpace, VoronoiRoadmap]:
        obstacle = self.map.obstacle_mask(self.unknown_is_obstacle, self.occupied_threshold)
        space = FreeSpace.build(obstacle, self.resolution, self.robot_radius)
        return space, VoronoiRoadmap.build(space)

    @property
    def roadmap(self) -> Roadmap:
        """The roadmap, in world coordinates."""
        g = self._roadmap
        nodes = self.map.local_to_world(g.nodes) if len(g.nodes) else np.zeros((0, 2))
        return Roadmap(nodes, g.node_clearance, g.edges, g.lengths, g.graph, g.n_components, g.component,
                       self._space.build_seconds + g.build_seconds, len(self._space.sites))

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Clearance (m) of world points (..., 2) from the map's obstacles (and its border); 0 on an obstacle."""
        points = np.asarray(points, dtype=float)
        return self._space.clearance(self.map.world_to_local(points).reshape(-1, 2)).reshape(points.shape[:-1])

    # --- queries ---------------------------------------------------------------------------------------------
    def _endpoint(self, name: str, point: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Validate a world point; return it in world and local coordinates."""
        p = _check_point(name, point)
        local = self.map.world_to_local(p)
        where = f"{name} ({p[0]:.3f}, {p[1]:.3f})"
        if not self.map.contains(p):
            lo = self.map.bounds
            raise PlanningError(f"{where} is off the map (x in [{lo[0]:.2f}, {lo[1]:.2f}], "
                                f"y in [{lo[2]:.2f}, {lo[3]:.2f}])")
        c = float(self._space.clearance(local)[0])
        if c < self.robot_radius:
            what = "in an obstacle" if c == 0 else "too close to an obstacle"
            raise PlanningError(f"{where} is {what}: clearance {c:.3f} m < robot_radius {self.robot_radius} m")
        return p, local

    def _roadmap_polyline(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """Local points ``a`` to ``b`` through the roadmap; ``None`` if it cannot join them."""
        g, space = self._roadmap, self._space
        return g.polyline(g.candidates(space, a, self._step), g.candidates(space, b, self._step), a, b)

    def plan(self, start: Sequence[float], goal: Sequence[float]) -> Path:
        """The path from ``start`` to ``goal`` (world (x, y)); :class:`PlanningError` if there is none."""
        start_w, a = self._endpoint("start", start)
        goal_w, b = self._endpoint("goal", goal)
        cell_a = self._space.region_cell(f"start ({start_w[0]:.3f}, {start_w[1]:.3f})", a)
        cell_b = self._space.region_cell(f"goal ({goal_w[0]:.3f}, {goal_w[1]:.3f})", b)
        if self._space.labels[cell_a] != self._space.labels[cell_b]:
            raise PlanningError(f"goal ({goal_w[0]:.3f}, {goal_w[1]:.3f}) is unreachable from start "
                                f"({start_w[0]:.3f}, {start_w[1]:.3f}): no passage keeps robot_radius "
                                f"{self.robot_radius} m between them")
        # Plans are symmetric: the path from b to a is the one from a to b reversed (planned from the lesser end).
        flip = tuple(b) < tuple(a)
        if flip:
            a, b, cell_a, cell_b = b, a, cell_b, cell_a
        source = "roadmap"
        if np.linalg.norm(b - a) < 1e-9:
            poly = np.vstack([a, b])
        else:
            poly = self._roadmap_polyline(a, b)
            if poly is None:
                poly, source = self._space.grid_polyline(a, b, cell_a, cell_b), "grid"
        vertices = self._smoother.smooth(poly)
        if flip:
            vertices = vertices[::-1]
        waypoints = resample(vertices, self.waypoint_spacing)
        length = float(np.linalg.norm(np.diff(vertices, axis=0), axis=1).sum())
        samples = segment_samples(vertices[:-1], vertices[1:], self._step)[0]
        min_clear = float(self._space.clearance(samples).min())
        to_world = self.map.local_to_world
        waypoints, vertices = to_world(waypoints), to_world(vertices)
        waypoints[0] = vertices[0] = start_w
        waypoints[-1] = vertices[-1] = goal_w
        return Path(waypoints, length, vertices, min_clear, source)

    def distance(self, a: Sequence[float], b: Sequence[float]) -> float:
        """Length (m) of the planned path from ``a`` to ``b`` (cached); :class:`PlanningError` if there is none."""
        ends = (tuple(_check_point("a", a).round(9).tolist()), tuple(_check_point("b", b).round(9).tolist()))
        key = tuple(sorted(ends))
        hit = self._lengths.get(key)
        if hit is None:
            hit = self.plan(a, b).length
            self._lengths[key] = hit
            while len(self._lengths) > _DISTANCE_CACHE:
                self._lengths.popitem(last=False)
        return hit

    def distance_matrix(self, points: Sequence[Sequence[float]], symmetric: bool = True) -> np.ndarray:
        """Path lengths between every pair of world points (K, 2); with ``symmetric`` one plan per pair."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ConfigError(f"points must be (K, 2), got shape {pts.shape}")
        k = len(pts)
        out = np.zeros((k, k))
        for i in range(k):
            for j in range(k):
                if i == j or (symmetric and j < i):
                    continue
                out[i, j] = self.distance(pts[i], pts[j])
                if symmetric:
                    out[j, i] = out[i, j]
        return out

    def order_goals(self, start: Sequence[float], goals: Sequence[Sequence[float]], return_to_start: bool = False,
                    **options) -> tuple[list[int], float]:
        """The visiting order of ``goals`` that minimises the planned travel (see :func:`order_goals`)."""
        from solonav.planning.goal_order import order_goals

        return order_goals(start, goals, self.distance, return_to_start=return_to_start, **options)


def _check_point(name: str, value: object) -> np.ndarray:
    try:
        p = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be an (x, y) pair of numbers, got {value!r}") from None
    if p.shape != (2,):
        raise ConfigError(f"{name} must be an (x, y) pair, got {value!r}")
    for i, v in enumerate(p.tolist()):
        check_finite(f"{name}[{i}]", v)
    return p


__all__ = ["Path", "VoronoiPlanner"]
