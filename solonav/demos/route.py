"""The way around static obstacles that a demonstrator who sees the map follows (:class:`Route`)."""

from __future__ import annotations

import math

import numpy as np

from solonav.planning.graph import grid_graph

ROUTE_RESOLUTION = 0.15  # m: grid cell of the route planner
ROUTE_CLEARANCE = 0.1  # m: kept between the robot's disc and the obstacles along a route


class Route:
    """Shortest ways to one goal around static obstacles, for a disc of ``radius``: an operator who sees the map.

    Grid cells (``resolution``) whose centre clears every obstacle by ``radius + clearance`` are free; Dijkstra
    over their 8-neighbourhood (diagonals only between free orthogonal neighbours) from the goal's cell gives
    every free cell its next cell toward the goal. :meth:`target` walks that chain ``lookahead`` metres from the
    robot's cell and returns the farthest of those cells the robot can drive to in a straight line.
    """

    def __init__(self, obstacles, start: np.ndarray, goal: np.ndarray, radius: float, *,
                 resolution: float = ROUTE_RESOLUTION, clearance: float = ROUTE_CLEARANCE) -> None:
        from scipy.sparse.csgraph import dijkstra

        self.obstacles = obstacles
        self.goal = np.asarray(goal, float)
        self.radius = float(radius)
        self.clearance = float(clearance)
        self.resolution = float(resolution)
        corners = [np.asarray(start, float)[None], self.goal[None], obstacles.edges_a.reshape(-1, 2),
                   (obstacles.circle_centers - obstacles.circle_radii[:, None]).reshape(-1, 2),
                   (obstacles.circle_centers + obstacles.circle_radii[:, None]).reshape(-1, 2)]
        pts = np.concatenate(corners)
        lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
        self.origin = lo
        self.shape = tuple(int(n) for n in np.ceil((hi - lo) / resolution).astype(int))
        nx, ny = self.shape
        ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        self.centers = np.stack([ix.ravel(), iy.ravel()], axis=1) * resolution + lo + resolution / 2
        self.free = obstacles.distance_to_points(self.centers) > radius + clearance
        # Both directions of every edge stored (as the search has always run): the same predecessors on ties.
        once = grid_graph(self.free.reshape(self.shape), resolution, cut_corners=False)
        graph = (once + once.T).tocsr()
        self.goal_cell = self._nearest_free(self.goal)
        if self.goal_cell is None:
            self.distance = np.full(nx * ny, np.inf)
            self.next_cell = np.full(nx * ny, -9999)
        else:
            self.distance, self.next_cell = dijkstra(graph, directed=False, indices=self.goal_cell,
                                                     return_predecessors=True)

    def _nearest_free(self, point: np.ndarray) -> int | None:
        if not self.free.any():
            return None
        cell = np.floor((np.asarray(point, float) - self.origin) / self.resolution).astype(int)
        if np.all(cell >= 0) and np.all(cell < self.shape):
            k = int(cell[0] * self.shape[1] + cell[1])
            if self.free[k]:
                return k
        candidates = np.flatnonzero(self.free)
        return int(candidates[np.argmin(np.linalg.norm(self.centers[candidates] - point, axis=1))])

    def distance_to_goal(self, position: np.ndarray) -> float:
        """The length of the way to the goal from the free cell nearest ``position`` (inf if there is none)."""
        cell = self._nearest_free(np.asarray(position, float))
        return math.inf if cell is None else float(self.distance[cell])

    def _clear(self, a: np.ndarray, b: np.ndarray) -> bool:
        return self.obstacles.swept_disc_clearance(a, b, self.radius + self.clearance / 2) > 0

    def target(self, position: np.ndarray, lookahead: float) -> np.ndarray:
        """Where to head from ``position``: the goal when in sight within ``lookahead``, else a route point."""
        position = np.asarray(position, float)
        if np.hypot(*(self.goal - position)) <= lookahead and self._clear(position, self.goal):
            return self.goal
        cell = self._nearest_free(position)
        if cell is None or not np.isfinite(self.distance[cell]):
            return self.goal  # no way around is known: head straight for the goal
        chain = [cell]
        for _ in range(int(lookahead / self.resolution)):
            nxt = int(self.next_cell[chain[-1]])
            if nxt < 0:
                break
            chain.append(nxt)
        if chain[-1] == self.goal_cell and self._clear(position, self.goal):
            return self.goal
        for k in reversed(chain):
            if self._clear(position, self.centers[k]):
                return self.centers[k]
        return self.centers[chain[min(1, len(chain) - 1)]]
