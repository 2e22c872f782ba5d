"""Occupancy maps in the ROS ``map_server`` format (an image plus a YAML file), and simulator scenes as maps.

An :class:`OccupancyMap` is a grid of ``int8`` cells stored as ``nav_msgs/OccupancyGrid`` stores them:
:data:`FREE` (0), :data:`OCCUPIED` (100), :data:`UNKNOWN` (-1), and in ``scale``/``raw`` maps occupancy
percentages in between. ``grid[row, col]``: row 0 is the *bottom* of the map (the image's last row, since
image row 0 is the top), so row grows with y. ``origin = (x, y, yaw)`` is the world pose of the lower-left
corner of the lower-left pixel, as ``map_server``'s YAML ``origin``; cell (row, col) has its centre at
``origin + R(yaw) @ ((col + 0.5) * resolution, (row + 0.5) * resolution)``.

Loading follows ``map_server`` (ROS 1 ``map_server`` / ROS 2 ``nav2_map_server``): a pixel's shade is the mean of
its colour channels (and, in ``trinary`` mode only, of its alpha) scaled to [0, 1]; its occupancy is
``p = 1 - shade`` (``p = shade`` with ``negate``); ``trinary``: ``p > occupied_thresh`` is occupied,
``p < free_thresh`` free, anything else unknown; ``scale``: the same, except that a pixel that is not opaque is
unknown and the ones in between get ``rint(100 (p - free_thresh) / (occupied_thresh - free_thresh))``; ``raw``:
the cell is the pixel value ``rint(255 shade)`` if it is 0-100, else unknown (``negate`` is ignored).
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.utils.io import atomic_path, atomic_write_text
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

MAPS_DIR = Path(__file__).resolve().parents[1] / "data" / "maps"


class MapError(ConfigError):
    """A map file or map value is invalid; the message names the file, the field and the value."""


def _check_origin(name: str, origin: Any) -> tuple[float, float, float]:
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
        self.origin = _check_origin("map.origin", self.origin)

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
        mode = _check_mode("save_map.mode", mode, ("trinary", "raw"))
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


def _check_mode(name: str, mode: Any, allowed: tuple[str, ...] = MODES) -> str:
    if mode not in allowed:
        raise MapError(f"{name} must be one of {list(allowed)}, got {mode!r}")
    return str(mode)


# --- map_server semantics --------------------------------------------------------------------------------------
def image_to_grid(pixels: np.ndarray, *, negate: bool = False, occupied_thresh: float = 0.65,
                  free_thresh: float = 0.196, mode: str = "trinary", max_value: int = 255) -> np.ndarray:
    """``map_server``'s conversion of image pixels (H, W) or (H, W, C) to an occupancy grid (row 0 at the bottom).

    Channels: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA; ``max_value`` is the full-scale pixel value (255 for 8-bit,
    65535 for 16-bit images). See the module docstring for the rules.
    """
    _check_thresholds(occupied_thresh, free_thresh, "image_to_grid")
    mode = _check_mode("mode", mode)
    px = np.asarray(pixels)
    if px.ndim == 2:
        px = px[..., None]
    if px.ndim != 3 or px.shape[2] not in (1, 2, 3, 4) or px.shape[0] < 1 or px.shape[1] < 1:
        raise MapError(f"map image must be (H, W) or (H, W, 1-4 channels), got shape {np.shape(pixels)}")
    px = px.astype(float) / float(max_value)
    has_alpha = px.shape[2] in (2, 4)
    colour = px[..., :-1] if has_alpha else px
    alpha = px[..., -1] if has_alpha else None
    if mode == "trinary" and has_alpha:
        shade = px.mean(axis=2)  # map_server averages alpha in with the colours in trinary mode
    else:
        shade = colour.mean(axis=2)
    if mode == "raw":
        value = np.rint(shade * 255.0)
        grid = np.where((value >= 0) & (value <= OCCUPIED), value, UNKNOWN)
    else:
        occ = shade if negate else 1.0 - shade
        grid = np.full(shade.shape, UNKNOWN, dtype=float)
        if mode == "scale":
            between = np.rint((occ - free_thresh) / max(occupied_thresh - free_thresh, 1e-12) * 100.0)
            grid = np.clip(between, 0, OCCUPIED)
        grid = np.where(occ > occupied_thresh, OCCUPIED, grid)
        grid = np.where(occ < free_thresh, FREE, grid)
        if mode == "scale" and alpha is not None:
            grid = np.where(alpha < 1.0, UNKNOWN, grid)
    return np.ascontiguousarray(grid.astype(np.int8)[::-1])


def _check_thresholds(occupied_thresh: Any, free_thresh: Any, where: str) -> tuple[float, float]:
    occ = _number(f"{where}: occupied_thresh", occupied_thresh)
    free = _number(f"{where}: free_thresh", free_thresh)
    for name, v in (("occupied_thresh", occ), ("free_thresh", free)):
        if not 0.0 <= v <= 1.0:
            raise MapError(f"{where}: {name} must be in [0, 1], got {v!r}")
    if free > occ:
        raise MapError(f"{where}: free_thresh ({free!r}) must not exceed occupied_thresh ({occ!r})")
    return occ, free


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise MapError(f"{name} must be a number, got {value!r}")
    try:
        return check_finite(name, value)
    except ConfigError as exc:
        raise MapError(str(exc)) from None


def _read_image(path: Path, where: str) -> tuple[np.ndarray, int]:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            img.load()
            m = img.mode
            if m == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif m == "1":
                img = img.convert("L")
            elif m == "PA":
                img = img.convert("RGBA")
            m = img.mode
            if m in ("L", "LA", "RGB", "RGBA"):
                return np.asarray(img), 255
            if m.startswith("I;16") or m == "I":
                return np.asarray(img).astype(np.int64), 65535
            raise MapError(f"{where}: image {str(path)!r} has unsupported pixel mode {m!r} (use 8/16-bit grey, "
                           f"grey+alpha, RGB or RGBA)")
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        if isinstance(exc, MapError):
            raise
        raise MapError(f"{where}: image {str(path)!r} could not be read as PGM/PNG: {exc}") from None


def load_map(yaml_path: str | os.PathLike) -> OccupancyMap:
    """Load a ``map_server`` map: the YAML (``image``, ``resolution``, ``origin``, ``negate``, ``occupied_thresh``,
    ``free_thresh``, optional ``mode``) and the image it names (relative to the YAML's folder).

    Raises :class:`MapError` naming the file, the field and the value for a missing file, malformed YAML, a
    missing or wrong field, or an unreadable image. Unknown fields are ignored, as ``map_server`` does.
    """
    import yaml

    path = Path(yaml_path)
    if not path.is_file():
        raise MapError(f"map YAML file {str(path)!r} does not exist")
    where = f"map YAML {str(path)!r}"
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise MapError(f"{where} is not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise MapError(f"{where} must be a mapping of fields (image, resolution, origin, ...), got {doc!r}")
    for key in ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"):
        if key not in doc:
            raise MapError(f"{where}: missing field {key!r}")
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise MapError(f"{where}: image must be a file name, got {image!r}")
    resolution = _number(f"{where}: resolution", doc["resolution"])
    if resolution <= 0:
        raise MapError(f"{where}: resolution must be > 0, got {doc['resolution']!r}")
    origin = _check_origin(f"{where}: origin", doc["origin"])
    negate = doc["negate"]
    if isinstance(negate, bool):
        negate = int(negate)
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapError(f"{where}: negate must be 0 or 1, got {doc['negate']!r}")
    occ, free = _check_thresholds(doc["occupied_thresh"], doc["free_thresh"], where)
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise MapError(f"{where}: mode must be one of {list(MODES)}, got {mode!r}")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    if not image_path.is_file():
        raise MapError(f"{where}: image file {str(image_path)!r} (field image: {image!r}) does not exist")
    pixels, max_value = _read_image(image_path, where)
    grid = image_to_grid(pixels, negate=bool(negate), occupied_thresh=occ, free_thresh=free, mode=mode,
                         max_value=max_value)
    return OccupancyMap(grid, resolution, origin)


def save_map(occupancy_map: OccupancyMap, yaml_path: str | os.PathLike, image: str | None = None,
             mode: str = "trinary") -> Path:
    """Write ``occupancy_map`` as ``map_saver`` does: the image (``<yaml stem>.pgm`` unless ``image`` names a
    ``.pgm``/``.png`` file beside the YAML), then the YAML; each atomically. Returns the YAML's path.

    ``trinary`` (default) loses the percentages of a ``scale`` map (see :meth:`OccupancyMap.to_image`); ``raw``
    keeps every value.
    """
    import yaml
    from PIL import Image

    if not isinstance(occupancy_map, OccupancyMap):
        raise ConfigError(f"save_map needs an OccupancyMap, got {type(occupancy_map).__name__}")
    mode = _check_mode("save_map.mode", mode, ("trinary", "raw"))
    path = Path(yaml_path)
    image = image or path.with_suffix(".pgm").name
    if Path(image).name != image or Path(image).suffix.lower() not in (".pgm", ".png"):
        raise MapError(f"save_map.image must be a .pgm or .png file name beside the YAML, got {image!r}")
    fmt = "PPM" if image.lower().endswith(".pgm") else "PNG"
    pixels = occupancy_map.to_image(mode)
    with atomic_path(path.parent / image) as tmp:
        Image.fromarray(pixels, mode="L").save(tmp, format=fmt)
    doc = {
        "image": image,
        "mode": mode,
        "resolution": float(occupancy_map.resolution),
        "origin": [float(v) for v in occupancy_map.origin],
        "negate": 0,
        "occupied_thresh": SAVE_OCCUPIED_THRESH,
        "free_thresh": SAVE_FREE_THRESH,
    }
    atomic_write_text(path, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    return path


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


# --- the example office map --------------------------------------------------------------------------------------
OFFICE_SIZE = (20.0, 14.0)  # the building's inside, metres
OFFICE_WALL = 0.15
OFFICE_MARGIN = 0.5  # unknown space around the building on the map


def _wall(x0: float, y0: float, x1: float, y1: float, doors: tuple[tuple[float, float], ...] = ()) -> list:
    """An axis-aligned wall from (x0, y0) to (x1, y1), centred on that line, with door gaps (from, to) along it."""
    t = OFFICE_WALL
    horizontal = y0 == y1
    a, b = (x0, x1) if horizontal else (y0, y1)
    pieces, cursor = [], a
    for d0, d1 in sorted(doors):
        pieces.append((cursor, d0))
        cursor = d1
    pieces.append((cursor, b))
    walls = []
    for p0, p1 in pieces:
        if p1 - p0 <= 1e-9:
            continue
        if horizontal:
            walls.append(PolygonObstacle.rectangle(((p0 + p1) / 2, y0), p1 - p0, t, label="wall"))
        else:
            walls.append(PolygonObstacle.rectangle((x0, (p0 + p1) / 2), t, p1 - p0, label="wall"))
    return walls


def office_obstacles() -> ObstacleSet:
    """The example office: a 20 m x 14 m floor with a 2 m corridor across it, three rooms below (the middle and
    right ones also joined by a door), an open-plan office with six desks and a meeting room above, all joined to
    the corridor by 1-1.2 m doors; tables, round tables and a cabinet in the rooms."""
    w, h = OFFICE_SIZE
    t = OFFICE_WALL
    obstacles: list = []
    # Outer walls, their inner faces on the building's rectangle.
    obstacles += _wall(-t / 2, -t, -t / 2, h + t) + _wall(w + t / 2, -t, w + t / 2, h + t)
    obstacles += _wall(-t, -t / 2, w + t, -t / 2) + _wall(-t, h + t / 2, w + t, h + t / 2)
    # The corridor, y in [6, 8], and its doors.
    obstacles += _wall(0.0, 6.0, w, 6.0, doors=((2.5, 3.5), (9.5, 10.5), (16.0, 17.0)))
    obstacles += _wall(0.0, 8.0, w, 8.0, doors=((2.0, 3.2), (8.5, 9.7), (15.0, 16.2)))
    # Rooms below: A x in [0, 7], B [7, 13], C [13, 20] (B and C joined by a door); above: open plan [0, 12],
    # meeting room [12, 20].
    obstacles += _wall(7.0, 0.0, 7.0, 6.0)
    obstacles += _wall(13.0, 0.0, 13.0, 6.0, doors=((1.5, 2.5),))
    obstacles += _wall(12.0, 8.0, 12.0, h)
    table = (1.6, 0.8)
    # Room A: a table and a round table.
    obstacles.append(PolygonObstacle.rectangle((3.5, 2.5), *table, label="table"))
    obstacles.append(CircleObstacle((5.6, 4.4), 0.5, label="round_table"))
    # Room B: two tables, one turned.
    obstacles.append(PolygonObstacle.rectangle((9.0, 2.0), *table, label="table"))
    obstacles.append(PolygonObstacle.rectangle((11.0, 4.2), *table, angle=math.pi / 6, label="table"))
    # Room C: a round table and a cabinet against the far wall.
    obstacles.append(CircleObstacle((16.0, 3.0), 0.6, label="round_table"))
    obstacles.append(PolygonObstacle.rectangle((19.7, 3.0), 0.6, 2.0, label="cabinet"))
    # Open plan: two rows of three desks and a round table.
    for y in (10.3, 12.4):
        for x in (2.5, 5.0, 7.5):
            obstacles.append(PolygonObstacle.rectangle((x, y), *table, label="desk"))
    obstacles.append(CircleObstacle((10.4, 11.3), 0.5, label="round_table"))
    # Meeting room: a long table and a round one in the corner.
    obstacles.append(PolygonObstacle.rectangle((16.0, 11.2), 3.0, 1.2, label="table"))
    obstacles.append(CircleObstacle((18.9, 13.0), 0.4, label="round_table"))
    return ObstacleSet(tuple(obstacles))


def office_map(resolution: float = 0.05) -> OccupancyMap:
    """The example office rasterised at ``resolution``, with unknown space around the building (as a SLAM map)."""
    w, h = OFFICE_SIZE
    m = OFFICE_MARGIN
    occupancy = rasterize_obstacles(office_obstacles(), (-m, w + m, -m, h + m), resolution)
    centres = occupancy.cell_to_world(np.stack(np.indices(occupancy.shape), axis=-1))
    t = OFFICE_WALL
    outside = ((centres[..., 0] < -t) | (centres[..., 0] > w + t) | (centres[..., 1] < -t) | (centres[..., 1] > h + t))
    grid = occupancy.grid.copy()
    grid[outside & (grid == FREE)] = UNKNOWN
    return OccupancyMap(grid, occupancy.resolution, occupancy.origin)


def example_map_path(name: str = "office") -> Path:
    """The YAML of a map shipped in ``solonav/data/maps`` (``office``)."""
    path = MAPS_DIR / f"{name}.yaml"
    if not path.is_file():
        shipped = sorted(p.stem for p in MAPS_DIR.glob("*.yaml"))
        raise ConfigError(f"example map name must be one of {shipped}, got {name!r}")
    return path


def write_office_map(yaml_path: str | os.PathLike | None = None, resolution: float = 0.05) -> Path:
    """(Re)generate the shipped example ``office.yaml`` + ``office.pgm`` (or write them to ``yaml_path``)."""
    return save_map(office_map(resolution), yaml_path or MAPS_DIR / "office.yaml")


if __name__ == "__main__":  # python -m solonav.planning.maps [YAML]: regenerate the example office map
    import sys

    print(write_office_map(sys.argv[1] if len(sys.argv) > 1 else None))


__all__ = [
    "FREE", "MODES", "OCCUPIED", "UNKNOWN", "MapError", "OccupancyMap", "example_map_path", "image_to_grid",
    "load_map", "office_map", "office_obstacles", "rasterize_obstacles", "save_map", "write_office_map",
]
