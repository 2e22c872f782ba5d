"""Static obstacles (chairs, tables, walls): discs and polygons, seen by the LiDAR, avoided by humans.

All obstacles of a scene are packed into one :class:`ObstacleSet` so that collision checks and ray casting
run over every obstacle at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solonav.sim.geometry import point_segment_distance, points_in_polygon, segment_segment_distance
from solonav.utils.validation import ConfigError, check_finite, check_positive


@dataclass(frozen=True)
class CircleObstacle:
    """A static disc (a round table, a pillar, a bin)."""

    center: tuple[float, float]
    radius: float
    label: str = "circle"

    def __post_init__(self) -> None:
        check_finite("obstacle.center[0]", self.center[0])
        check_finite("obstacle.center[1]", self.center[1])
        check_positive("obstacle.radius", self.radius)

    def polygon(self, sides: int = 16) -> np.ndarray:
        """A circumscribed regular polygon (counter-clockwise), for planners that only know polygons."""
        angles = np.arange(sides) * 2 * np.pi / sides
        r = self.radius / np.cos(np.pi / sides)
        return np.stack([self.center[0] + r * np.cos(angles), self.center[1] + r * np.sin(angles)], axis=1)


@dataclass(frozen=True)
class PolygonObstacle:
    """A static simple polygon (a table, a wall segment, a counter); vertices in any orientation."""

    vertices: tuple[tuple[float, float], ...]
    label: str = "polygon"

    def __post_init__(self) -> None:
        verts = np.asarray(self.vertices, dtype=float)
        if verts.ndim != 2 or verts.shape[1] != 2 or len(verts) < 3:
            raise ConfigError(f"obstacle.vertices must be at least 3 (x, y) pairs, got {self.vertices!r}")
        if not np.all(np.isfinite(verts)):
            raise ConfigError(f"obstacle.vertices must be finite, got {self.vertices!r}")
        object.__setattr__(self, "vertices", tuple(map(tuple, verts.tolist())))

    def polygon(self) -> np.ndarray:
        """Vertices in counter-clockwise order (as RVO2 requires)."""
        verts = np.asarray(self.vertices, dtype=float)
        x, y = verts[:, 0], verts[:, 1]
        signed_area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
        return verts if signed_area > 0 else verts[::-1].copy()

    @staticmethod
    def rectangle(center: tuple[float, float], width: float, height: float, angle: float = 0.0,
                  label: str = "rectangle") -> PolygonObstacle:
        """An axis-aligned (or rotated by ``angle``) rectangle: a table, a wall."""
        hw, hh = width / 2, height / 2
        corners = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
        c, s = np.cos(angle), np.sin(angle)
        rotated = corners @ np.array([[c, s], [-s, c]]) + np.asarray(center)
        return PolygonObstacle(tuple(map(tuple, rotated.tolist())), label=label)


Obstacle = CircleObstacle | PolygonObstacle


@dataclass
class ObstacleSet:
    """Every static obstacle of a scene, packed into arrays for vectorised queries."""

    obstacles: tuple[Obstacle, ...] = ()
    circle_centers: np.ndarray = field(init=False)
    circle_radii: np.ndarray = field(init=False)
    edges_a: np.ndarray = field(init=False)
    edges_b: np.ndarray = field(init=False)
    polygons: list[np.ndarray] = field(init=False)

    def __post_init__(self) -> None:
        self.obstacles = tuple(self.obstacles)
        circles = [o for o in self.obstacles if isinstance(o, CircleObstacle)]
        self.polygons = [o.polygon() for o in self.obstacles if isinstance(o, PolygonObstacle)]
        self.circle_centers = np.array([c.center for c in circles], dtype=float).reshape(-1, 2)
        self.circle_radii = np.array([c.radius for c in circles], dtype=float)
        if self.polygons:
            self.edges_a = np.concatenate(self.polygons)
            self.edges_b = np.concatenate([np.roll(p, -1, axis=0) for p in self.polygons])
        else:
            self.edges_a = np.zeros((0, 2))
            self.edges_b = np.zeros((0, 2))

    def __len__(self) -> int:
        return len(self.obstacles)

    def distance_to_points(self, points: np.ndarray) -> np.ndarray:
        """Distance from each point (P, 2) to the nearest obstacle surface; 0 inside a polygon, inf if none."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        best = np.full(len(points), np.inf)
        if len(self.circle_radii):
            d = np.linalg.norm(points[:, None, :] - self.circle_centers[None], axis=-1) - self.circle_radii
            best = np.minimum(best, np.maximum(d.min(axis=1), 0.0))
        if len(self.edges_a):
            d = point_segment_distance(points[:, None, :], self.edges_a[None], self.edges_b[None]).min(axis=1)
            inside = np.zeros(len(points), dtype=bool)
            for poly in self.polygons:
                inside |= points_in_polygon(points, poly)
            best = np.minimum(best, np.where(inside, 0.0, d))
        return best

    def nearest_points(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For each point (P, 2): the nearest obstacle surface point (P, 2) and its distance (P,)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        best_d = np.full(len(points), np.inf)
        best_p = np.full((len(points), 2), np.nan)
        if len(self.circle_radii):
            diff = points[:, None, :] - self.circle_centers[None]
            norm = np.linalg.norm(diff, axis=-1)
            d = np.maximum(norm - self.circle_radii, 0.0)
            k = d.argmin(axis=1)
            rows = np.arange(len(points))
            unit = diff[rows, k] / np.maximum(norm[rows, k], 1e-12)[:, None]
            best_d = d[rows, k]
            best_p = self.circle_centers[k] + unit * self.circle_radii[k][:, None]
        if len(self.edges_a):
            a, b = self.edges_a[None], self.edges_b[None]
            ab = b - a
            u = np.clip(np.sum((points[:, None, :] - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-12), 0, 1)
            closest = a + u[..., None] * ab
            d = np.linalg.norm(closest - points[:, None, :], axis=-1)
            k = d.argmin(axis=1)
            rows = np.arange(len(points))
            better = d[rows, k] < best_d
            best_d = np.where(better, d[rows, k], best_d)
            best_p = np.where(better[:, None], closest[rows, k], best_p)
        return best_p, best_d

    def swept_disc_clearance(self, start: np.ndarray, end: np.ndarray, radius: float) -> float:
        """Smallest gap between a disc of ``radius`` moving straight from ``start`` to ``end`` and any obstacle.

        Negative means the disc touched an obstacle during the motion (the continuous check CrowdNav does for
        people, applied to static obstacles).
        """
        start = np.asarray(start, dtype=float)
        end = np.asarray(end, dtype=float)
        best = np.inf
        if len(self.circle_radii):
            d = point_segment_distance(self.circle_centers, start, end) - self.circle_radii - radius
            best = min(best, float(d.min()))
        if len(self.edges_a):
            d = segment_segment_distance(start, end, self.edges_a, self.edges_b)
            gap = float(d.min())
            for poly in self.polygons:
                if points_in_polygon(start[None], poly)[0]:
                    gap = 0.0
                    break
            best = min(best, gap - radius)
        return best
