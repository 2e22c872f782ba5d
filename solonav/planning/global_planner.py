"""Layer 2 of the navigation stack: a roadmap planner on the generalised Voronoi diagram of a static map's free space.

Construction (once per map and robot radius, cached):

1. Obstacles are the map's occupied cells (and unknown ones, by default) plus a ring of cells around the map. Their
   *boundary cells* (obstacle cells with a free 4-neighbour) are the point sites; a point's clearance is its distance
   to the nearest site's centre (a ``scipy.spatial.cKDTree``) less half a cell, 0 on an obstacle cell.
2. ``scipy.spatial.Voronoi`` of the sites. A Voronoi ridge between sites p and q is equidistant from both and
   farther from every other site, so its clearance is exactly its distance to p (less half a cell). Ridges whose
   clearance is at least the robot radius, with both ends on free cells, form the generalised Voronoi diagram of
   the free space for that robot: the curves of locally maximal clearance between distinct obstacles (ridges
   between neighbouring sites of one wall run into that wall and drop out by clearance).
3. The kept ridges are a weighted graph (``scipy.sparse.csgraph``, weights = their lengths).

A query connects the start and the goal to their nearest visible roadmap nodes (segments whose clearance is at
least the robot radius), runs Dijkstra on the roadmap, smooths the polyline (shortcuts that keep the clearance
of the stretch they replace, capped at ``preferred_clearance``, so the path stays on a corridor's centre line and
straightens in open space) and resamples it every ``waypoint_spacing`` metres. When the roadmap cannot join the
two (an end sees no roadmap node, or a passage too narrow for the roadmap's resolution), the planner falls back to a
shortest path over the 8-connected grid of cells that leave the robot room, so every goal in the start's free region
is reached; goals in other regions raise :class:`PlanningError`.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from solonav.planning.graph import grid_graph
from solonav.planning.maps import DEFAULT_OCCUPIED_THRESHOLD, OccupancyMap
from solonav.sim.geometry import point_segment_distance
from solonav.utils.validation import ConfigError, check_finite, check_positive

_CACHE_SIZE = 8
_DIJKSTRA_CACHE = 64
_CONNECT_K = (32, 256)  # nearest roadmap nodes tried for a connection, then more
_REFINE_PASSES = 2  # smoothing: passes that move and drop corners
_REFINE_CANDIDATES = 16  # smoothing: candidate positions of a corner per batch


class PlanningError(RuntimeError):
    """No path: the start or goal is off the map or in an obstacle, or the goal cannot be reached."""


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


@dataclass(eq=False)
class Roadmap:
    """The generalised Voronoi diagram as a graph: ``nodes`` (N, 2) world coordinates and their ``clearance``,
    ``edges`` (E, 2) node indices with ``lengths``; ``graph`` the symmetric ``scipy.sparse`` adjacency matrix."""

    nodes: np.ndarray
    clearance: np.ndarray
    edges: np.ndarray
    lengths: np.ndarray
    graph: object
    n_components: int
    component: np.ndarray
    build_seconds: float
    n_sites: int

    @property
    def total_length(self) -> float:
        return float(self.lengths.sum())

    def segments(self) -> np.ndarray:
        """The edges as (E, 2, 2) world segments, e.g. for ``matplotlib.collections.LineCollection``."""
        return self.nodes[self.edges]


@dataclass(eq=False)
class _Space:
    """Everything built once per (map, robot radius, options); geometry in the map's local frame."""

    resolution: float
    shape: tuple[int, int]
    obstacle: np.ndarray  # (H, W) bool
    cell_clearance: np.ndarray  # (H, W) metres, the map's border counted as an obstacle
    labels: np.ndarray  # (H, W) int: 8-connected regions of cells with clearance >= robot radius (0: none)
    sites: np.ndarray  # (S, 2) local coordinates of the boundary cells' centres
    tree: object  # cKDTree over sites
    nodes: np.ndarray  # (N, 2) local
    node_clearance: np.ndarray
    edges: np.ndarray
    lengths: np.ndarray
    graph: object
    component: np.ndarray
    n_components: int
    node_tree: object | None
    build_seconds: float
    grid_graph: object | None = None
    dijkstra: OrderedDict = field(default_factory=OrderedDict)


_SPACES: OrderedDict = OrderedDict()


def clear_cache() -> None:
    """Forget every cached roadmap (they are kept for the last few maps and radii)."""
    _SPACES.clear()


def _segment_samples(a: np.ndarray, b: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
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


class VoronoiPlanner:
    """Global planner on the generalised Voronoi diagram of ``occupancy_map``'s free space for a disc robot.

    ``robot_radius`` (m): every point of a path keeps at least this clearance. ``waypoint_spacing`` (m): the
    longest gap between waypoints. ``preferred_clearance`` (m, at least the radius): smoothing may straighten the
    path wherever it keeps this much clearance; below it, shortcuts must keep the clearance of the roadmap stretch
    they replace (so paths stay centred in corridors and doors). ``unknown_is_obstacle``: whether unknown cells are
    obstacles (default yes); ``occupied_threshold``: the occupancy percent from which a cell is an obstacle.
    The roadmap is built here, or taken from a cache of the last few (map, radius, options).
    """

    def __init__(self, occupancy_map: OccupancyMap, robot_radius: float, *, waypoint_spacing: float = 0.5,
                 preferred_clearance: float = 1.0, unknown_is_obstacle: bool = True,
                 occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD) -> None:
        if not isinstance(occupancy_map, OccupancyMap):
            raise ConfigError(f"VoronoiPlanner needs an OccupancyMap, got {type(occupancy_map).__name__}")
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
        self._tol = self.resolution  # how much clearance smoothing may give up below the replaced stretch's
        key = (occupancy_map.fingerprint(), self.robot_radius, self.unknown_is_obstacle, occupied_threshold)
        space = _SPACES.get(key)
        if space is None:
            space = self._build(occupancy_map.obstacle_mask(self.unknown_is_obstacle, occupied_threshold))
            _SPACES[key] = space
            while len(_SPACES) > _CACHE_SIZE:
                _SPACES.popitem(last=False)
        else:
            _SPACES.move_to_end(key)
        self._space = space
        self._lengths: OrderedDict = OrderedDict()

    # --- construction ----------------------------------------------------------------------------------------
    def _build(self, obstacle: np.ndarray) -> _Space:
        from scipy import ndimage
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import QhullError, Voronoi, cKDTree

        t0 = time.perf_counter()
        res, r = self.resolution, self.robot_radius
        h, w = obstacle.shape
        padded = np.pad(obstacle, 1, constant_values=True)
        cross = ndimage.generate_binary_structure(2, 1)
        boundary = padded & ~ndimage.binary_erosion(padded, structure=cross, border_value=1)
        rows, cols = np.nonzero(boundary)
        sites = np.stack([cols - 0.5, rows - 0.5], axis=1) * res  # (x, y) of centres; padded index - 1 + 0.5
        tree = cKDTree(sites)
        dist = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1] * res
        cell_clearance = np.where(dist > 0, np.maximum(dist - res / 2, 0.0), 0.0)
        labels, _ = ndimage.label(cell_clearance >= r, structure=np.ones((3, 3), dtype=bool))
        space = _Space(res, (h, w), obstacle, cell_clearance, labels, sites, tree, np.zeros((0, 2)), np.zeros(0),
                       np.zeros((0, 2), dtype=np.int64), np.zeros(0), None, np.zeros(0, dtype=np.int64), 0, None, 0.0)
        self._space = space

        nodes = np.zeros((0, 2))
        edges = np.zeros((0, 2), dtype=np.int64)
        if (~obstacle).any() and len(sites) >= 4:
            try:
                vor = Voronoi(sites)
            except QhullError as exc:  # pragma: no cover - the ring of border sites keeps the input 2-D
                raise PlanningError(f"the Voronoi diagram of the map's obstacles could not be built: {exc}") from None
            verts = vor.vertices
            ridge_v = np.asarray(vor.ridge_vertices, dtype=np.int64).reshape(-1, 2)
            ridge_p = np.asarray(vor.ridge_points, dtype=np.int64).reshape(-1, 2)
            finite = (ridge_v >= 0).all(axis=1)
            ridge_v, ridge_p = ridge_v[finite], ridge_p[finite]
            used = np.unique(ridge_v)
            vclear = np.zeros(len(verts))
            vclear[used] = self._clearance(verts[used])
            keep = (vclear[ridge_v[:, 0]] >= r) & (vclear[ridge_v[:, 1]] >= r)
            ridge_v, ridge_p = ridge_v[keep], ridge_p[keep]
            ridge_clear = point_segment_distance(sites[ridge_p[:, 0]], verts[ridge_v[:, 0]], verts[ridge_v[:, 1]])
            ridge_v = ridge_v[ridge_clear - res / 2 >= r]
            if len(ridge_v):
                used, inverse = np.unique(ridge_v, return_inverse=True)
                # Merge vertices that coincide (degenerate, cocircular sites on the grid).
                key = np.round(verts[used] / (res * 1e-6)).astype(np.int64)
                _, first, merged = np.unique(key, axis=0, return_index=True, return_inverse=True)
                nodes = verts[used][first]
                edges = merged.reshape(-1)[inverse.reshape(-1, 2)]
                edges = np.sort(edges[edges[:, 0] != edges[:, 1]], axis=1)
                edges = np.unique(edges, axis=0)
        lengths = np.linalg.norm(nodes[edges[:, 1]] - nodes[edges[:, 0]], axis=1) if len(edges) else np.zeros(0)
        n = len(nodes)
        weights = np.maximum(lengths, 1e-12)
        graph = coo_matrix((np.concatenate([weights, weights]),
                            (np.concatenate([edges[:, 0], edges[:, 1]]), np.concatenate([edges[:, 1], edges[:, 0]]))),
                           shape=(n, n)).tocsr()
        n_comp, component = connected_components(graph, directed=False) if n else (0, np.zeros(0, dtype=np.int64))
        space.nodes, space.edges, space.lengths, space.graph = nodes, edges, lengths, graph
        space.node_clearance = self._clearance(nodes) if n else np.zeros(0)
        space.component, space.n_components = component, int(n_comp)
        space.node_tree = cKDTree(nodes) if n else None
        space.build_seconds = time.perf_counter() - t0
        return space

    @property
    def roadmap(self) -> Roadmap:
        """The roadmap, in world coordinates."""
        s = self._space
        return Roadmap(self.map.local_to_world(s.nodes) if len(s.nodes) else np.zeros((0, 2)), s.node_clearance,
                       s.edges, s.lengths, s.graph, s.n_components, s.component, s.build_seconds, len(s.sites))

    # --- clearance -------------------------------------------------------------------------------------------
    def _clearance(self, points: np.ndarray, cap: float | None = None) -> np.ndarray:
        """Clearance of local points (K, 2); values above ``cap`` may be reported as ``cap``."""
        s = self._space
        res = s.resolution
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        cells = np.floor(points[:, ::-1] / res).astype(np.int64)
        h, w = s.shape
        ok = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
        ok[ok] = ~s.obstacle[cells[ok, 0], cells[ok, 1]]
        out = np.zeros(len(points))
        if ok.any():
            bound = np.inf if cap is None else cap + res / 2 + 1e-9
            d, _ = s.tree.query(points[ok], distance_upper_bound=bound)
            d = np.minimum(d, bound)
            out[ok] = np.maximum(d - res / 2, 0.0)
        return out

    def _clear_enough(self, points: np.ndarray, need: np.ndarray) -> np.ndarray:
        """Whether local points (K, 2) have clearance >= ``need`` (K,), as :meth:`_clearance` says, quickly: the
        clearance of a point is within its distance of that of its cell's centre (precomputed), so only points
        near the bound ask the k-d tree."""
        s = self._space
        res = s.resolution
        cells = np.floor(points[:, ::-1] / res).astype(np.int64)
        h, w = s.shape
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
        rows, cols = np.where(inside, cells[:, 0], 0), np.where(inside, cells[:, 1], 0)
        free = inside & ~s.obstacle[rows, cols]
        centre = s.cell_clearance[rows, cols]
        offset = np.hypot(points[:, 0] - (cols + 0.5) * res, points[:, 1] - (rows + 0.5) * res)
        need = need - 1e-9
        ok = free & (centre - offset >= need)
        unsure = free & ~ok & (centre + offset >= need)
        if unsure.any():
            ok[unsure] = self._clearance(points[unsure], cap=float(need[unsure].max()) + 1e-9) >= need[unsure]
        return ok

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Clearance (m) of world points (..., 2) from the map's obstacles (and its border); 0 on an obstacle."""
        points = np.asarray(points, dtype=float)
        return self._clearance(self.map.world_to_local(points).reshape(-1, 2)).reshape(points.shape[:-1])

    def _segments_clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each local segment a_k-b_k keeps the robot radius (checked every half cell)."""
        points, seg, _, _ = _segment_samples(a, b, self._step)
        good = self._clear_enough(points, np.full(len(points), self.robot_radius))
        ok = np.ones(len(np.atleast_2d(a)), dtype=bool)
        np.logical_and.at(ok, seg, good)
        return ok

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
        c = float(self._clearance(local)[0])
        if c < self.robot_radius:
            what = "in an obstacle" if c == 0 else "too close to an obstacle"
            raise PlanningError(f"{where} is {what}: clearance {c:.3f} m < robot_radius {self.robot_radius} m")
        return p, local

    def _region_cell(self, name: str, local: np.ndarray) -> tuple[int, int]:
        """A grid cell with room for the robot next to a local point (its own cell if possible)."""
        s = self._space
        row, col = (int(v) for v in np.floor(local[::-1] / s.resolution))
        best, best_c = None, -1.0
        for dr in (0, -1, 1):
            for dc in (0, -1, 1):
                rr, cc = row + dr, col + dc
                if 0 <= rr < s.shape[0] and 0 <= cc < s.shape[1] and s.labels[rr, cc]:
                    if (dr, dc) == (0, 0):
                        return rr, cc
                    if s.cell_clearance[rr, cc] > best_c:
                        best, best_c = (rr, cc), s.cell_clearance[rr, cc]
        if best is None:
            raise PlanningError(f"{name} is in a space too narrow for the robot: no grid cell around it keeps "
                                f"robot_radius {self.robot_radius} m")
        return best

    def _candidates(self, local: np.ndarray) -> np.ndarray:
        """Visible roadmap nodes, nearest first."""
        s = self._space
        if s.node_tree is None:
            return np.zeros(0, dtype=np.int64)
        for k in _CONNECT_K:
            k = min(k, len(s.nodes))
            _, idx = s.node_tree.query(local, k=k)
            idx = np.atleast_1d(idx)
            visible = self._segments_clear(np.broadcast_to(local, (len(idx), 2)), s.nodes[idx])
            if visible.any() or k == len(s.nodes):
                return idx[visible]
        return np.zeros(0, dtype=np.int64)

    def _shortest(self, source: int) -> tuple[np.ndarray, np.ndarray]:
        from scipy.sparse.csgraph import dijkstra

        s = self._space
        hit = s.dijkstra.get(source)
        if hit is None:
            hit = dijkstra(s.graph, directed=False, indices=source, return_predecessors=True)
            s.dijkstra[source] = hit
            while len(s.dijkstra) > _DIJKSTRA_CACHE:
                s.dijkstra.popitem(last=False)
        else:
            s.dijkstra.move_to_end(source)
        return hit

    def _roadmap_polyline(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        s = self._space
        ca, cb = self._candidates(a), self._candidates(b)
        if not len(ca) or not len(cb):
            return None
        comp_b = s.component[cb]
        for na in ca:
            same = cb[comp_b == s.component[na]]
            if len(same):
                nb = int(same[0])
                break
        else:
            return None
        dist, pred = self._shortest(int(na))
        if not np.isfinite(dist[nb]):  # pragma: no cover - same component
            return None
        chain = [nb]
        while chain[-1] != na:
            chain.append(int(pred[chain[-1]]))
        return np.vstack([a, s.nodes[chain[::-1]], b])

    def _grid_polyline(self, a: np.ndarray, b: np.ndarray, cell_a: tuple[int, int],
                       cell_b: tuple[int, int]) -> np.ndarray:
        from scipy.sparse.csgraph import dijkstra

        s = self._space
        if s.grid_graph is None:
            s.grid_graph = self._build_grid_graph()
        w = s.shape[1]
        src, dst = cell_a[0] * w + cell_a[1], cell_b[0] * w + cell_b[1]
        dist, pred = dijkstra(s.grid_graph, directed=False, indices=src, return_predecessors=True)
        if not np.isfinite(dist[dst]):  # pragma: no cover - labels said they are joined
            raise PlanningError("no grid path between cells of one region")
        chain = [dst]
        while chain[-1] != src:
            chain.append(int(pred[chain[-1]]))
        cells = np.array(chain[::-1])
        centres = (np.stack([cells % w, cells // w], axis=1) + 0.5) * s.resolution
        return np.vstack([a, centres, b])

    def _build_grid_graph(self):
        return grid_graph(self._space.labels > 0, self._space.resolution)

    # --- smoothing -------------------------------------------------------------------------------------------
    def _shortcuts_ok(self, poly: np.ndarray, clear: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Whether each straight segment poly[i_k]-poly[j_k] may replace the stretch of ``poly`` between them.

        It must keep, at every point, the robot radius and ``min(preferred_clearance, c_in) - one cell``, where c_in
        is the least clearance of the replaced inner vertices; within distance s of an end whose clearance is c it
        need only keep c + s (clearance cannot grow faster than distance), so it may start from a tight spot.
        """
        i = np.atleast_1d(np.asarray(i, dtype=np.int64))
        j = np.atleast_1d(np.asarray(j, dtype=np.int64))
        ok = np.ones(len(i), dtype=bool)
        todo = np.flatnonzero(j > i + 1)
        if not len(todo):
            return ok
        ii, jj = i[todo], j[todo]
        inner = np.array([clear[a + 1:b].min() for a, b in zip(ii.tolist(), jj.tolist(), strict=True)])
        points, seg, s, length = _segment_samples(poly[ii], poly[jj], self._step)
        need = np.minimum(np.minimum(self.preferred_clearance, inner[seg]),
                          np.minimum(clear[ii][seg] + s, clear[jj][seg] + (length - s))) - self._tol
        need = np.maximum(need, self.robot_radius)
        good = self._clear_enough(points, need)
        sub = np.ones(len(todo), dtype=bool)
        np.logical_and.at(sub, seg, good)
        ok[todo] = sub
        return ok

    def _shortcut_ok(self, poly: np.ndarray, clear: np.ndarray, i: int, j: int) -> bool:
        return bool(self._shortcuts_ok(poly, clear, np.array([i]), np.array([j]))[0])

    def _smooth(self, poly: np.ndarray) -> np.ndarray:
        """Greedy shortcuts (the farthest vertex each corner may join, found in batches), then each corner
        moved to the vertex of the original polyline between its neighbours that shortens the path most, and
        corners whose neighbours may be joined dropped."""
        n = len(poly)
        if n <= 2:
            return poly
        clear = self._clearance(poly)
        keep = [0]
        i = 0
        while i < n - 1:
            # The farthest acceptable vertex: a batch spread over the rest (denser near i), then batches between
            # the farthest acceptable one and the next refused one.
            cands = np.unique(np.concatenate([i + 2 ** np.arange(1, max(2, int(np.log2(n)) + 2)),
                                              np.linspace(i + 2, n - 1, _REFINE_CANDIDATES).round()]))
            cands = cands[cands <= n - 1].astype(np.int64)
            lo = i + 1
            while len(cands):
                ok = self._shortcuts_ok(poly, clear, np.full(len(cands), i), cands)
                if ok.any():
                    lo = max(lo, int(cands[ok].max()))
                above = cands[~ok & (cands > lo)]
                hi = int(above.min()) if len(above) else n
                if hi - lo <= 1 or lo == n - 1:
                    break
                cands = np.unique(np.linspace(lo + 1, hi - 1, min(hi - lo - 1, 2 * _REFINE_CANDIDATES)).round())
                cands = cands.astype(np.int64)
            keep.append(lo)
            i = lo
        for _ in range(_REFINE_PASSES):
            changed = self._relocate(poly, clear, keep)
            k = 1
            while k < len(keep) - 1:
                if self._shortcut_ok(poly, clear, keep[k - 1], keep[k + 1]):
                    del keep[k]
                    changed = True
                else:
                    k += 1
            if not changed:
                break
        return poly[keep]

    def _relocate(self, poly: np.ndarray, clear: np.ndarray, keep: list[int]) -> bool:
        """Move each corner keep[t] to the polyline vertex between its neighbours that makes the two segments
        shortest while both stay acceptable: a coarse then a fine batch of candidates. Returns whether one moved."""
        changed = False
        for t in range(1, len(keep) - 1):
            lo, hi, best = keep[t - 1], keep[t + 1], keep[t]
            if hi - lo <= 2:
                continue

            def two_legs(m: np.ndarray, lo: int = lo, hi: int = hi) -> np.ndarray:
                return np.linalg.norm(poly[m] - poly[lo], axis=1) + np.linalg.norm(poly[hi] - poly[m], axis=1)

            best_len = float(two_legs(np.array([best]))[0])
            span = hi - lo - 1
            stride = max(1, span // _REFINE_CANDIDATES)
            for cands in (np.arange(lo + 1, hi, stride), None):
                if cands is None:  # fine: around the best so far
                    cands = np.arange(max(lo + 1, best - stride + 1), min(hi, best + stride))
                cands = cands[cands != best]
                lengths = two_legs(cands)
                cands, lengths = cands[lengths < best_len - 1e-9], lengths[lengths < best_len - 1e-9]
                if not len(cands):
                    continue
                m = len(cands)
                ok = self._shortcuts_ok(poly, clear, np.concatenate([np.full(m, lo), cands]),
                                        np.concatenate([cands, np.full(m, hi)]))
                feasible = ok[:m] & ok[m:]
                if feasible.any():
                    k = int(np.argmin(np.where(feasible, lengths, np.inf)))
                    best, best_len = int(cands[k]), float(lengths[k])
            if best != keep[t]:
                keep[t] = best
                changed = True
        return changed

    def _resample(self, vertices: np.ndarray) -> np.ndarray:
        a, b = vertices[:-1], vertices[1:]
        lengths = np.linalg.norm(b - a, axis=1)
        counts = np.maximum(np.ceil(lengths / self.waypoint_spacing - 1e-9).astype(np.int64), 1)
        seg = np.repeat(np.arange(len(a)), counts)
        t = (np.arange(len(seg)) - (np.cumsum(counts) - counts)[seg]) / counts[seg]
        return np.vstack([a[seg] + t[:, None] * (b - a)[seg], vertices[-1:]])

    def plan(self, start: Sequence[float], goal: Sequence[float]) -> Path:
        """The path from ``start`` to ``goal`` (world (x, y)); :class:`PlanningError` if there is none."""
        start_w, a = self._endpoint("start", start)
        goal_w, b = self._endpoint("goal", goal)
        cell_a = self._region_cell(f"start ({start_w[0]:.3f}, {start_w[1]:.3f})", a)
        cell_b = self._region_cell(f"goal ({goal_w[0]:.3f}, {goal_w[1]:.3f})", b)
        s = self._space
        if s.labels[cell_a] != s.labels[cell_b]:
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
                poly, source = self._grid_polyline(a, b, cell_a, cell_b), "grid"
        vertices = self._smooth(poly)
        if flip:
            vertices = vertices[::-1]
        waypoints = self._resample(vertices)
        length = float(np.linalg.norm(np.diff(vertices, axis=0), axis=1).sum())
        samples = _segment_samples(vertices[:-1], vertices[1:], self._step)[0]
        min_clear = float(self._clearance(samples).min())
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
            while len(self._lengths) > 4096:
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


__all__ = ["Path", "PlanningError", "Roadmap", "VoronoiPlanner", "clear_cache"]
