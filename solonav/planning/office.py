"""The example office map shipped in ``solonav/data/maps``: its obstacles, its rasterised map and its files.

``python -m solonav.planning.office [YAML]`` regenerates the shipped ``office.yaml`` + ``office.pgm`` (or writes
them to YAML).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from solonav.planning.map_files import save_map
from solonav.planning.maps import FREE, UNKNOWN, OccupancyMap, rasterize_obstacles
from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.utils.validation import ConfigError

MAPS_DIR = Path(__file__).resolve().parents[1] / "data" / "maps"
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


if __name__ == "__main__":  # python -m solonav.planning.office [YAML]: regenerate the example office map
    import sys

    print(write_office_map(sys.argv[1] if len(sys.argv) > 1 else None))


__all__ = ["MAPS_DIR", "example_map_path", "office_map", "office_obstacles", "write_office_map"]
