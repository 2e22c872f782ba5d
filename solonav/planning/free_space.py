"""The free space of a static map for a disc robot: clearance of any point, of segments, and the grid of cells
with room for the robot (the global planner's geometry, built once per map and robot radius).

Obstacles are the map's obstacle cells plus a ring of cells around the map. Their *boundary cells* (obstacle cells
with a free 4-neighbour) are point sites; a point's clearance is its distance to the nearest site's centre (a
``scipy.spatial.cKDTree``) less half a cell, 0 on an obstacle cell. All geometry is in the map's local frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solonav.planning.graph import grid_graph


class PlanningError(RuntimeError):
    """No path: the start or goal is off the map or in an obstacle, or the goal cannot be reached."""


def segment_samples(a: np.ndarray, b: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                         np.ndarray]:
    """Points every ``step`` (at most) along segments a_k-b_k (K, 2), ends included: (points, segment index,
    arc length from a_k, segment length), all flattened."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    lengths = np.linalg.norm(b - a, axis=1)
    counts = np.maximum(np.ceil(lengths / step).astype(np.int64), 1) + 1
    seg = np.repeat(np.arange(len(a)), counts)
    starts = np.cumsum(counts) - counts
    t = (np.arange(len(seg)) - starts[seg]) / (counts[seg] - 1)
    points = a[seg] + t[:, None] * (b - a)[seg]
    return points, seg, t * lengths[seg], lengths[seg]


@dataclass(eq=False)
class FreeSpace:
    """The clearance geometry of one obstacle mask for one robot radius, in the map's local frame.

    ``cell_clearance`` (H, W) is the clearance of each cell centre (the map's border counted as an obstacle);
    ``labels`` (H, W) numbers the 8-connected regions of cells with clearance >= ``robot_radius`` (0: none);
    ``sites`` (S, 2) are the boundary cells' centres, ``tree`` a k-d tree over them. The 8-connected graph of the
    labelled cells is built on first use of :meth:`grid_polyline` and kept.
    """

    resolution: float
    robot_radius: float
    obstacle: np.ndarray
    cell_clearance: np.ndarray
    labels: np.ndarray
    sites: np.ndarray
    tree: object
    build_seconds: float = 0.0
    _grid_graph: object | None = field(default=None, repr=False)

    @classmethod
    def build(cls, obstacle: np.ndarray, resolution: float, robot_radius: float) -> FreeSpace:
        """Sites, their k-d tree, the cells' clearance and the regions with room for the robot."""
        import time

        from scipy import ndimage
        from scipy.spatial import cKDTree

        t0 = time.perf_counter()
        res = resolution
        padded = np.pad(obstacle, 1, constant_values=True)
        cross = ndimage.generate_binary_structure(2, 1)
        boundary = padded & ~ndimage.binary_erosion(padded, structure=cross, border_value=1)
        rows, cols = np.nonzero(boundary)
        sites = np.stack([cols - 0.5, rows - 0.5], axis=1) * res  # (x, y) of centres; padded index - 1 + 0.5
        dist = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1] * res
        cell_clearance = np.where(dist > 0, np.maximum(dist - res / 2, 0.0), 0.0)
        labels, _ = ndimage.label(cell_clearance >= robot_radius, structure=np.ones((3, 3), dtype=bool))
        return cls(res, robot_radius, obstacle, cell_clearance, labels, sites, cKDTree(sites),
                   time.perf_counter() - t0)

    @property
    def shape(self) -> tuple[int, int]:
        return self.obstacle.shape

    def _cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (row, col) cells of local points (K, 2) and whether each lies on the map."""
        cells = np.floor(points[:, ::-1] / self.resolution).astype(np.int64)
        h, w = self.shape
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
        return cells, inside

    def clearance(self, points: np.ndarray, cap: float | None = None) -> np.ndarray:
        """Clearance of local points (K, 2); values above ``cap`` may be reported as ``cap``."""
        res = self.resolution
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        cells, ok = self._cells(points)
        ok[ok] = ~self.obstacle[cells[ok, 0], cells[ok, 1]]
        out = np.zeros(len(points))
        if ok.any():
            bound = np.inf if cap is None else cap + res / 2 + 1e-9
            d, _ = self.tree.query(points[ok], distance_upper_bound=bound)
            d = np.minimum(d, bound)
            out[ok] = np.maximum(d - res / 2, 0.0)
        return out

    def clear_enough(self, points: np.ndarray, need: np.ndarray) -> np.ndarray:
        """Whether local points (K, 2) have clearance >= ``need`` (K,), as :meth:`clearance` says, quickly: the
        clearance of a point is within its distance of that of its cell's centre (precomputed), so only points
        near the bound ask the k-d tree."""
        res = self.resolution
        cells, inside = self._cells(points)
        rows, cols = np.where(inside, cells[:, 0], 0), np.where(inside, cells[:, 1], 0)
        free = inside & ~self.obstacle[rows, cols]
        centre = self.cell_clearance[rows, cols]
        offset = np.hypot(points[:, 0] - (cols + 0.5) * res, points[:, 1] - (rows + 0.5) * res)
        need = need - 1e-9
        ok = free & (centre - offset >= need)
        unsure = free & ~ok & (centre + offset >= need)
        if unsure.any():
            ok[unsure] = self.clearance(points[unsure], cap=float(need[unsure].max()) + 1e-9) >= need[unsure]
        return ok

    def segments_clear(self, a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
        """Whether each local segment a_k-b_k keeps the robot radius (checked every ``step``)."""
        points, seg, _, _ = segment_samples(a, b, step)
        good = self.clear_enough(points, np.full(len(points), self.robot_radius))
        ok = np.ones(len(np.atleast_2d(a)), dtype=bool)
        np.logical_and.at(ok, seg, good)
        return ok

    def region_cell(self, name: str, local: np.ndarray) -> tuple[int, int]:
        """A grid cell with room for the robot next to a local point (its own cell if possible)."""
        row, col = (int(v) for v in np.floor(local[::-1] / self.resolution))
        h, w = self.shape
        best, best_c = None, -1.0
        for dr in (0, -1, 1):
            for dc in (0, -1, 1):
                rr, cc = row + dr, col + dc
                if 0 <= rr < h and 0 <= cc < w and self.labels[rr, cc]:
                    if (dr, dc) == (0, 0):
                        return rr, cc
                    if self.cell_clearance[rr, cc] > best_c:
                        best, best_c = (rr, cc), self.cell_clearance[rr, cc]
        if best is None:
            raise PlanningError(f"{name} is in a space too narrow for the robot: no grid cell around it keeps "
                                f"robot_radius {self.robot_radius} m")
        return best

    def grid_polyline(self, a: np.ndarray, b: np.ndarray, cell_a: tuple[int, int],
                      cell_b: tuple[int, int]) -> np.ndarray:
        """The shortest 8-connected path of cell centres with room for the robot from ``cell_a`` to ``cell_b``,
        between the local points ``a`` and ``b`` (the planner's fallback when the roadmap cannot join them)."""
        from scipy.sparse.csgraph import dijkstra

        if self._grid_graph is None:
            self._grid_graph = grid_graph(self.labels > 0, self.resolution)
        w = self.shape[1]
        src, dst = cell_a[0] * w + cell_a[1], cell_b[0] * w + cell_b[1]
        dist, pred = dijkstra(self._grid_graph, directed=False, indices=src, return_predecessors=True)
        if not np.isfinite(dist[dst]):  # pragma: no cover - labels said they are joined
            raise PlanningError("no grid path between cells of one region")
        chain = [dst]
        while chain[-1] != src:
            chain.append(int(pred[chain[-1]]))
        cells = np.array(chain[::-1])
        centres = (np.stack([cells % w, cells // w], axis=1) + 0.5) * self.resolution
        return np.vstack([a, centres, b])


__all__ = ["FreeSpace", "PlanningError", "segment_samples"]
