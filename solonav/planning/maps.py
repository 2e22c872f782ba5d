"""Occupancy maps as ``nav_msgs/OccupancyGrid`` stores them, and simulator scenes rasterised as maps.

An :class:`OccupancyMap` is a grid of ``int8`` cells stored as ``nav_msgs/OccupancyGrid`` stores them:
:data:`FREE` (0), :data:`OCCUPIED` (100), :data:`UNKNOWN` (-1), and in ``scale``/``raw`` maps occupancy
percentages in between. ``grid[row, col]``: row 0 is the *bottom* of the map (the image's last row, since
image row 0 is the top), so row grows with y. ``origin = (x, y, yaw)`` is the world pose of the lower-left
corner of the lower-left pixel, as ``map_server``'s YAML ``origin``; cell (row, col) has its centre at
``origin + R(yaw) @ ((col + 0.5) * resolution, (row + 0.5) * resolution)``. The files are read and written by
:mod:`solonav.planning.map_files`; the example office map is in :mod:`solonav.planning.office`.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from solonav.sim.obstacles import CircleObstacle, ObstacleSet
from solonav.utils.validation import ConfigError, check_finite, check_positive

FREE = 0
OCCUPIED = 100
UNKNOWN = -1
MODES = ("trinary", "scale", "raw")
# What map_saver writes in trinary mode (and reads back with the thresholds below).
PIXEL_FREE, PIXEL_OCCUPIED, PIXEL_UNKNOWN = 254, 0, 205
SAVE_OCCUPIED_THRESH = 0.65
SAVE_FREE_THRESH = 0.196
DEFAULT_OCCUPIED_THRESHOLD = 65  # cells at least this occupied (percent) are obstacles for planning


class MapError(ConfigError):
    """A map file or map value is invalid; the message names the file, the field and the value."""


def check_origin(name: str, origin: Any) -> tuple[float, float, float]:
    if isinstance(origin, str | bytes) or not hasattr(origin, "__len__") or len(origin) != 3:
        raise MapError(f"{name} must be a list of 3 numbers [x, y, yaw], got {origin!r}")
    try:
        return tuple(check_finite(f"{name}[{i}]", v) for i, v in enumerate(origin))  # type: ignore[return-value]
    except ConfigError as exc:
        raise MapError(str(exc)) from None


@dataclass(eq=False)
class OccupancyMap:
    """A 2-D occupancy grid: ``grid[row, col]`` (row 0 at the bottom), ``resolution`` m/cell, ``origin`` (x, y, yaw).

    The grid is copied and made read-only, so a map is a value: derived maps (:meth:`inflate`) are new objects and
    planners may cache what they build from one (see :meth:`fingerprint`).
    """

    grid: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        grid = np.asarray(self.grid)
        if grid.ndim != 2 or grid.shape[0] < 1 or grid.shape[1] < 1:
            raise MapError(f"map.grid must be a non-empty 2-D array, got shape {grid.shape}")
        if not (np.issubdtype(grid.dtype, np.integer) or grid.dtype == bool):
            numeric = np.issubdtype(grid.dtype, np.floating)
            if not numeric or not np.all(np.isfinite(grid)) or not np.all(grid == np.round(grid)):
                raise MapError(f"map.grid must hold integers (0 free, 100 occupied, -1 unknown), got dtype "
                               f"{grid.dtype}" + (" with non-integer values" if numeric else ""))
        if grid.size and (grid.min() < UNKNOWN or grid.max() > OCCUPIED):
            bad = grid[(grid < UNKNOWN) | (grid > OCCUPIED)].flat[0].item()
            raise MapError(f"map.grid values must be -1 (unknown) or 0-100 (occupancy percent), got {bad!r}")
        grid = np.where(grid, OCCUPIED, FREE).astype(np.int8) if grid.dtype == bool else grid.astype(np.int8)
        grid.setflags(write=False)
        self.grid = grid
        try:
            self.resolution = check_positive("map.resolution", self.resolution)
        except ConfigError as exc:
            raise MapError(str(exc)) from None
        self.origin = check_origin("map.origin", self.origin)

    # --- shape -----------------------------------------------------------------------------------------------
    @property
    def height(self) -> int:
        """Rows (the image's height in pixels)."""
        return int(self.grid.shape[0])

    @property
    def width(self) -> int:
        """Columns (the image's width in pixels)."""
        return int(self.grid.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        return self.height, self.width

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) in metres."""
        return self.width * self.resolution, self.height * self.resolution

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the map's footprint in the world (of its rotated rectangle if yaw != 0)."""
        w, h = self.size_m
        corners = self.local_to_world(np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]))
        return (float(corners[:, 0].min()), float(corners[:, 0].max()),
                float(corners[:, 1].min()), float(corners[:, 1].max()))

    def fingerprint(self) -> str:
        """A hash of the grid, resolution and origin: equal maps have equal fingerprints."""
        h = hashlib.sha1(self.grid.tobytes())
        h.update(repr((self.grid.shape, self.resolution, self.origin)).encode())
        return h.hexdigest()

    # --- coordinates -----------------------------------------------------------------------------------------
    def world_to_local(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 2) in the map's frame: metres from the lower-left corner, along its columns/rows."""
        p = np.asarray(points, dtype=float) - np.array(self.origin[:2])
        c, s = math.cos(self.origin[2]), math.sin(self.origin[2])
        return np.stack([c * p[..., 0] + s * p[..., 1], -s * p[..., 0] + c * p[..., 1]], axis=-1)

    def local_to_world(self, points: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`world_to_local`."""
        p = np.asarray(points, dtype=float)
        c, s = math.cos(self.origin[2]), math.sin(self.origin[2])
        return np.stack([c * p[..., 0] - s * p[..., 1] + self.origin[0],
                         s * p[..., 0] + c * p[..., 1] + self.origin[1]], axis=-1)

    def world_to_cell(self, points: np.ndarray) -> np.ndarray:
        """Integer (row, col) (..., 2) of the cells holding world points (..., 2); may be outside the grid."""
        local = self.world_to_local(points)
        return np.floor(local[..., ::-1] / self.resolution).astype(np.int64)

    def cell_to_world(self, cells: np.ndarray) -> np.ndarray:
        """World coordinates (..., 2) of the centres of cells (..., 2) given as (row, col)."""
        cells = np.asarray(cells, dtype=float)
        return self.local_to_world((cells[..., ::-1] + 0.5) * self.resolution)

    def in_bounds(self, cells: np.ndarray) -> np.ndarray:
        """Whether (row, col) cells (..., 2) are inside the grid."""
        cells = np.asarray(cells)
        return ((cells[..., 0] >= 0) & (cells[..., 0] < self.height)
                & (cells[..., 1] >= 0) & (cells[..., 1] < self.width))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether world points (..., 2) lie on the map."""
        return self.in_bounds(self.world_to_cell(points))

    def value_at(self, points: np.ndarray) -> np.ndarray:
        """The grid value at world points (..., 2); :data:`UNKNOWN` off the map."""
        cells = self.world_to_cell(points)
        inside = self.in_bounds(cells)
        rows = np.where(inside, cells[..., 0], 0)
        cols = np.where(inside, cells[..., 1], 0)
        return np.where(inside, self.grid[rows, cols], UNKNOWN).astype(np.int8)

    # --- masks and distances ---------------------------------------------------------------------------------
    def obstacle_mask(self, unknown_is_obstacle: bool = True,
                      occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD) -> np.ndarray:
        """Cells that are obstacles: at least ``occupied_threshold`` percent occupied (and unknown ones if asked)."""
        threshold = _check_threshold(occupied_threshold)
        mask = self.grid >= threshold
        if unknown_is_obstacle:
            mask |= self.grid == UNKNOWN
        return mask

    @property
    def free_mask(self) -> np.ndarray:
        """Cells known to be free (value 0)."""
        return self.grid == FREE

    @property
    def unknown_mask(self) -> np.ndarray:
        return self.grid == UNKNOWN

    def distance_field(self, unknown_is_obstacle: bool = True, border_is_obstacle: bool = False,
                       occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD) -> np.ndarray:
        """Clearance of every cell centre in metres: the distance to the nearest obstacle cell's centre less half a
        cell (0 on obstacles; ``inf`` everywhere when there is no obstacle at all).

        ``border_is_obstacle`` puts a ring of obstacle cells just outside the grid (for a planner that must stay on
        the map). Computed with ``scipy.ndimage.distance_transform_edt``.
        """
        from scipy import ndimage

        obstacles = self.obstacle_mask(unknown_is_obstacle, occupied_threshold)
        if border_is_obstacle:
            obstacles = np.pad(obstacles, 1, constant_values=True)
        if not obstacles.any():
            return np.full(self.shape, np.inf)
        dist = ndimage.distance_transform_edt(~obstacles) * self.resolution
        if border_is_obstacle:
            dist = dist[1:-1, 1:-1]
        return np.where(dist > 0, np.maximum(dist - self.resolution / 2, 0.0), 0.0)

    def inflate(self, radius: float, unknown_is_obstacle: bool = False,
                occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD) -> OccupancyMap:
        """A copy where every cell whose clearance (:meth:`distance_field`) is below ``radius`` is occupied.

        The configuration space of a disc robot of that radius: its centre may go wherever the inflated map is free.
        Unknown cells stay unknown unless they fall within ``radius`` of an obstacle (with ``unknown_is_obstacle``
        unknown cells inflate too).
        """
        radius = check_positive("inflate.radius", radius, allow_zero=True)
        clearance = self.distance_field(unknown_is_obstacle, occupied_threshold=occupied_threshold)
        grid = self.grid.copy()
        grid[(clearance < radius) | self.obstacle_mask(unknown_is_obstacle, occupied_threshold)] = OCCUPIED
        return OccupancyMap(grid, self.resolution, self.origin)

    # --- images ----------------------------------------------------------------------------------------------
    def to_image(self, mode: str = "trinary") -> np.ndarray:
        """The ``uint8`` image (row 0 at the top) that ``map_saver`` would write, for :func:`save_map`'s thresholds.

        ``trinary``: unknown 205, at most ``free_thresh`` percent 254, at least ``occupied_thresh`` percent 0,
        anything between 205. ``raw``: the cell value itself, unknown 255.
        """
        mode = check_mode("save_map.mode", mode, ("trinary", "raw"))
        g = self.grid
        if mode == "raw":
            pixels = np.where(g == UNKNOWN, 255, g).astype(np.uint8)
        else:
            free_max = round(SAVE_FREE_THRESH * 100)
            occ_min = round(SAVE_OCCUPIED_THRESH * 100)
            pixels = np.full(g.shape, PIXEL_UNKNOWN, dtype=np.uint8)
            known = g != UNKNOWN
            pixels[known & (g <= free_max)] = PIXEL_FREE
            pixels[known & (g >= occ_min)] = PIXEL_OCCUPIED
        return np.ascontiguousarray(pixels[::-1])

    def __repr__(self) -> str:
        counts = {name: int(np.count_nonzero(m)) for name, m in
                  (("free", self.grid == FREE), ("occupied", self.grid == OCCUPIED), ("unknown", self.grid == UNKNOWN))}
        return (f"OccupancyMap({self.width}x{self.height} cells, resolution={self.resolution}, origin={self.origin}, "
                f"{counts})")


def _check_threshold(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 1 <= value <= OCCUPIED:
        raise ConfigError(f"occupied_threshold must be an integer percent in 1-100, got {value!r}")
    return int(value)


def check_mode(name: str, mode: Any, allowed: tuple[str, ...] = MODES) -> str:
    if mode not in allowed:
        raise MapError(f"{name} must be one of {list(allowed)}, got {mode!r}")
    return str(mode)


# --- simulator scenes as maps ------------------------------------------------------------------------------------
def _check_bounds(bounds: Any) -> tuple[float, float, float, float]:
    if not hasattr(bounds, "__len__") or len(bounds) != 4:
        raise ConfigError(f"bounds must be (xmin, xmax, ymin, ymax), got {bounds!r}")
    xmin, xmax, ymin, ymax = (check_finite(f"bounds[{i}]", v) for i, v in enumerate(bounds))
    if xmax <= xmin or ymax <= ymin:
        raise ConfigError(f"bounds must have xmin < xmax and ymin < ymax, got {bounds!r}")
    return xmin, xmax, ymin, ymax


def rasterize_obstacles(obstacles: ObstacleSet, bounds: tuple[float, float, float, float], resolution: float,
                        margin: float | None = None) -> OccupancyMap:
    """An occupancy map of ``bounds`` (xmin, xmax, ymin, ymax) where a cell is occupied if an obstacle comes within
    ``margin`` (default half a cell) of its centre, else free.

    With the default margin a cell whose centre is inside an obstacle is occupied, and so is at least one cell of
    every column and row an obstacle's edge crosses, so thin walls stay closed. The map's origin is
    (xmin, ymin, 0); it has ``ceil((xmax - xmin) / resolution)`` columns and the same for rows. Each obstacle is
    tested only against the cells of its bounding box, every cell at once.
    """
    if not isinstance(obstacles, ObstacleSet):
        obstacles = ObstacleSet(tuple(obstacles))
    xmin, xmax, ymin, ymax = _check_bounds(bounds)
    resolution = check_positive("resolution", resolution)
    margin = resolution / 2 if margin is None else check_positive("margin", margin, allow_zero=True)
    cols = max(1, math.ceil((xmax - xmin) / resolution - 1e-9))
    rows = max(1, math.ceil((ymax - ymin) / resolution - 1e-9))
    grid = np.zeros((rows, cols), dtype=np.int8)
    for obstacle in obstacles.obstacles:
        if isinstance(obstacle, CircleObstacle):
            lo = np.asarray(obstacle.center) - obstacle.radius
            hi = np.asarray(obstacle.center) + obstacle.radius
        else:
            verts = np.asarray(obstacle.vertices)
            lo, hi = verts.min(axis=0), verts.max(axis=0)
        c0 = max(0, math.floor((lo[0] - margin - xmin) / resolution))
        c1 = min(cols, math.ceil((hi[0] + margin - xmin) / resolution) + 1)
        r0 = max(0, math.floor((lo[1] - margin - ymin) / resolution))
        r1 = min(rows, math.ceil((hi[1] + margin - ymin) / resolution) + 1)
        if c0 >= c1 or r0 >= r1:
            continue
        xs = xmin + (np.arange(c0, c1) + 0.5) * resolution
        ys = ymin + (np.arange(r0, r1) + 0.5) * resolution
        gx, gy = np.meshgrid(xs, ys)
        d = ObstacleSet((obstacle,)).distance_to_points(np.stack([gx.ravel(), gy.ravel()], axis=1))
        block = (d <= margin + 1e-12).reshape(gx.shape)
        grid[r0:r1, c0:c1][block] = OCCUPIED
    return OccupancyMap(grid, resolution, (xmin, ymin, 0.0))


__all__ = [
    "DEFAULT_OCCUPIED_THRESHOLD", "FREE", "MODES", "OCCUPIED", "UNKNOWN", "MapError", "OccupancyMap",
    "rasterize_obstacles",
]
