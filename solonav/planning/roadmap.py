"""The roadmap of the global planner: the generalised Voronoi diagram of a map's free space for a disc robot.

``scipy.spatial.Voronoi`` of the free space's sites (see :mod:`solonav.planning.free_space`). A Voronoi ridge
between sites p and q is equidistant from both and farther from every other site, so its clearance is exactly its
distance to p (less half a cell). Ridges whose clearance is at least the robot radius, with both ends on free
cells, form the generalised Voronoi diagram of the free space for that robot: the curves of locally maximal
clearance between distinct obstacles (ridges between neighbouring sites of one wall run into that wall and drop
out by clearance). The kept ridges are a weighted graph (``scipy.sparse.csgraph``, weights = their lengths).

:class:`RoadmapCache` keeps the last few built (free space, roadmap) pairs for whoever plans on the same maps
again and passes it to the planner.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field

import numpy as np

from solonav.planning.free_space import FreeSpace, PlanningError
from solonav.sim.geometry import point_segment_distance
from solonav.utils.validation import ConfigError

_DIJKSTRA_CACHE = 64
_CONNECT_K = (32, 256)  # nearest roadmap nodes tried for a connection, then more


@dataclass(frozen=True, eq=False)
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


def _voronoi_ridges(space: FreeSpace) -> tuple[np.ndarray, np.ndarray]:
    """The Voronoi vertices of the sites (V, 2) and the finite ridges (R, 2 vertex indices) that keep the robot
    radius at both ends and along their length."""
    from scipy.spatial import QhullError, Voronoi

    res, r, sites = space.resolution, space.robot_radius, space.sites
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
    vclear[used] = space.clearance(verts[used])
    keep = (vclear[ridge_v[:, 0]] >= r) & (vclear[ridge_v[:, 1]] >= r)
    ridge_v, ridge_p = ridge_v[keep], ridge_p[keep]
    ridge_clear = point_segment_distance(sites[ridge_p[:, 0]], verts[ridge_v[:, 0]], verts[ridge_v[:, 1]])
    return verts, ridge_v[ridge_clear - res / 2 >= r]


def _merge_vertices(verts: np.ndarray, ridge_v: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (N, 2) and distinct undirected edges (E, 2) of the kept ridges, vertices that coincide (degenerate,
    cocircular sites on the grid) merged."""
    used, inverse = np.unique(ridge_v, return_inverse=True)
    key = np.round(verts[used] / (resolution * 1e-6)).astype(np.int64)
    _, first, merged = np.unique(key, axis=0, return_index=True, return_inverse=True)
    nodes = verts[used][first]
    edges = merged.reshape(-1)[inverse.reshape(-1, 2)]
    edges = np.sort(edges[edges[:, 0] != edges[:, 1]], axis=1)
    return nodes, np.unique(edges, axis=0)


@dataclass(eq=False)
class VoronoiRoadmap:
    """The roadmap in the map's local frame, and the queries on it: the visible nodes of a point and shortest
    routes between nodes (the last few Dijkstra trees are kept)."""

    nodes: np.ndarray  # (N, 2) local
    node_clearance: np.ndarray
    edges: np.ndarray
    lengths: np.ndarray
    graph: object
    component: np.ndarray
    n_components: int
    node_tree: object | None
    build_seconds: float
    _dijkstra: OrderedDict = field(default_factory=OrderedDict, repr=False)

    @classmethod
    def build(cls, space: FreeSpace) -> VoronoiRoadmap:
        """The generalised Voronoi diagram of ``space`` for its robot radius."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import cKDTree

        t0 = time.perf_counter()
        nodes = np.zeros((0, 2))
        edges = np.zeros((0, 2), dtype=np.int64)
        if (~space.obstacle).any() and len(space.sites) >= 4:
            verts, ridge_v = _voronoi_ridges(space)
            if len(ridge_v):
                nodes, edges = _merge_vertices(verts, ridge_v, space.resolution)
        lengths = np.linalg.norm(nodes[edges[:, 1]] - nodes[edges[:, 0]], axis=1) if len(edges) else np.zeros(0)
        n = len(nodes)
        weights = np.maximum(lengths, 1e-12)
        graph = coo_matrix((np.concatenate([weights, weights]),
                            (np.concatenate([edges[:, 0], edges[:, 1]]), np.concatenate([edges[:, 1], edges[:, 0]]))),
                           shape=(n, n)).tocsr()
        n_comp, component = connected_components(graph, directed=False) if n else (0, np.zeros(0, dtype=np.int64))
        node_clearance = space.clearance(nodes) if n else np.zeros(0)
        node_tree = cKDTree(nodes) if n else None
        return cls(nodes, node_clearance, edges, lengths, graph, component, int(n_comp), node_tree,
                   time.perf_counter() - t0)

    def candidates(self, space: FreeSpace, local: np.ndarray, step: float) -> np.ndarray:
        """Roadmap nodes visible from a local point (segments keeping the robot radius, checked every ``step``),
        nearest first."""
        if self.node_tree is None:
            return np.zeros(0, dtype=np.int64)
        for k in _CONNECT_K:
            k = min(k, len(self.nodes))
            _, idx = self.node_tree.query(local, k=k)
            idx = np.atleast_1d(idx)
            visible = space.segments_clear(np.broadcast_to(local, (len(idx), 2)), self.nodes[idx], step)
            if visible.any() or k == len(self.nodes):
                return idx[visible]
        return np.zeros(0, dtype=np.int64)

    def shortest(self, source: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances and predecessors of the shortest routes from node ``source`` (kept for the last few)."""
        from scipy.sparse.csgraph import dijkstra

        hit = self._dijkstra.get(source)
        if hit is None:
            hit = dijkstra(self.graph, directed=False, indices=source, return_predecessors=True)
            self._dijkstra[source] = hit
            while len(self._dijkstra) > _DIJKSTRA_CACHE:
                self._dijkstra.popitem(last=False)
        else:
            self._dijkstra.move_to_end(source)
        return hit

    def polyline(self, ca: np.ndarray, cb: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """The route from local point ``a`` through the roadmap to ``b``, given their visible nodes ``ca`` and
        ``cb`` (nearest first): the first node of ``ca`` with a node of ``cb`` in its component, to the nearest
        such node. ``None`` if no two share a component."""
        if not len(ca) or not len(cb):
            return None
        comp_b = self.component[cb]
        for na in ca:
            same = cb[comp_b == self.component[na]]
            if len(same):
                nb = int(same[0])
                break
        else:
            return None
        dist, pred = self.shortest(int(na))
        if not np.isfinite(dist[nb]):  # pragma: no cover - same component
            return None
        chain = [nb]
        while chain[-1] != na:
            chain.append(int(pred[chain[-1]]))
        return np.vstack([a, self.nodes[chain[::-1]], b])


class RoadmapCache:
    """The last ``size`` built (free space, roadmap) pairs, keyed by (map fingerprint, radius, options): pass one
    to several planners on the same maps so each builds once."""

    def __init__(self, size: int = 8) -> None:
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise ConfigError(f"RoadmapCache size must be a positive integer, got {size!r}")
        self.size = size
        self._entries: OrderedDict = OrderedDict()

    def get(self, key: Hashable, build: Callable[[], tuple[FreeSpace, VoronoiRoadmap]]
            ) -> tuple[FreeSpace, VoronoiRoadmap]:
        """The entry for ``key``, built by ``build()`` if it is not kept."""
        hit = self._entries.get(key)
        if hit is None:
            hit = build()
            self._entries[key] = hit
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
        else:
            self._entries.move_to_end(key)
        return hit

    def clear(self) -> None:
        """Forget every kept roadmap."""
        self._entries.clear()

    def __len__(self) -> int:
        return len(self._entries)


__all__ = ["Roadmap", "RoadmapCache", "VoronoiRoadmap"]
