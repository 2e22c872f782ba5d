"""Pedestrians that walk to their goals along global paths on a map, not in a straight line through walls.

A social-force pedestrian steers straight at its goal; on a map of rooms a goal behind a wall pins it against the
wall, or in a door it is half through, for good (on the office map with seed 1, a person stood in the 1 m door
between two rooms for the whole run, and no robot can pass a person standing there). :class:`RoutedHumans` wraps
any crowd model (``HumanPolicy``): each person gets a path to its goal from a :class:`VoronoiPlanner` (the map's
free-space roadmap: through the middle of doors and corridors), and the crowd model is shown, in place of each
person's goal, the next point of that path. The world keeps the true goals (arrivals and new goals on arrival
work as before); a new goal gets a new path.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from solonav.planning.free_space import PlanningError
from solonav.planning.global_planner import VoronoiPlanner
from solonav.sim.humans import CrowdState, HumanPolicy
from solonav.utils.validation import check_positive


class _GoalView:
    """The world as the crowd model sees it: everything the world has, with ``human_goal`` replaced."""

    def __init__(self, world: CrowdState, goals: np.ndarray) -> None:
        self._world = world
        self.human_goal = goals

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)


class RoutedHumans:
    """A crowd model (``inner``) whose people follow ``planner``'s paths to their goals (module docstring).

    ``reach`` (m): a path point this near is passed and the person steers at the next one. ``carrot`` (m): an
    intermediate point nearer than this is shown this far away along the same direction, so the crowd model's
    slowing down near a goal happens only at the true goal.
    """

    def __init__(self, inner: HumanPolicy, planner: VoronoiPlanner, reach: float = 0.6, carrot: float = 1.0) -> None:
        self.inner = inner
        self.planner = planner
        self.reach = check_positive("routes.reach", reach)
        self.carrot = check_positive("routes.carrot", carrot)

    def reset(self, world: CrowdState) -> None:
        self.inner.reset(world)
        n = len(world.human_pos)
        self._goals = np.full((n, 2), np.nan)  # the goals the routes were planned to
        self._routes = np.zeros((n, 1, 2))  # (N, L, 2): each route padded with its last point
        self._lengths = np.ones(n, dtype=int)
        self._next = np.zeros(n, dtype=int)
        self._update_routes(world)

    def routes(self) -> list[np.ndarray]:
        """Each person's current path (its own points, (L_i, 2)), from the point it steers at to its goal."""
        return [self._routes[i, self._next[i]:self._lengths[i]] for i in range(len(self._lengths))]

    def _plan(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        try:
            return self.planner.plan(start, goal).waypoints[1:]
        except PlanningError:  # pressed against a wall or a goal cut off: walk straight, as the crowd model would
            return goal[None]

    def _update_routes(self, world: CrowdState) -> None:
        """New paths for the people whose goal changed (all, at reset)."""
        changed = np.flatnonzero(np.any(world.human_goal != self._goals, axis=1))
        if not len(changed):
            return
        routes = [self._routes[i, :self._lengths[i]] for i in range(len(self._lengths))]
        for i in changed.tolist():  # one plan per person with a new goal (a few per world step at most)
            routes[i] = self._plan(np.asarray(world.human_pos[i], float), np.asarray(world.human_goal[i], float))
            self._next[i] = 0
        self._lengths = np.array([len(r) for r in routes], dtype=int)
        longest = int(self._lengths.max())
        self._routes = np.stack([np.vstack([r, np.repeat(r[-1:], longest - len(r), axis=0)]) for r in routes])
        self._goals = np.array(world.human_goal, dtype=float).copy()

    def steering_goals(self, world: CrowdState) -> np.ndarray:
        """The points (N, 2) the crowd model is shown as goals this step (advancing each person along its path)."""
        self._update_routes(world)
        pos = np.asarray(world.human_pos, dtype=float)
        n, length = self._routes.shape[:2]
        index = np.arange(length)
        d = np.linalg.norm(self._routes - pos[:, None, :], axis=-1)  # (N, L)
        # Pass every point up to the furthest one within reach (never the goal itself: the world decides arrival).
        passed = (d <= self.reach) & (index >= self._next[:, None]) & (index < self._lengths[:, None] - 1)
        furthest = np.where(passed.any(axis=1), length - 1 - np.argmax(passed[:, ::-1], axis=1) + 1, 0)
        self._next = np.maximum(self._next, furthest)
        target = self._routes[np.arange(n), self._next]
        last = self._next >= self._lengths - 1
        offset = target - pos
        dist = np.linalg.norm(offset, axis=1)
        stretch = np.where(last, 1.0, np.maximum(1.0, self.carrot / np.maximum(dist, 1e-9)))
        return np.where(last[:, None], np.asarray(world.human_goal, dtype=float), pos + offset * stretch[:, None])

    def velocities(self, world: CrowdState) -> np.ndarray:
        if not len(world.human_pos):
            return np.zeros((0, 2))
        return self.inner.velocities(_GoalView(world, self.steering_goals(world)))

    def peek_velocities(self, world: CrowdState) -> np.ndarray:
        """The inner model's look-ahead toward the same points, leaving the progress along the routes as it was."""
        before = self._next.copy()
        goals = self.steering_goals(world)
        self._next = before
        return self.inner.peek_velocities(_GoalView(world, goals))

    def after_step(self, world: CrowdState) -> None:
        update = getattr(self.inner, "after_step", None)
        if update is not None:
            update(world)


__all__ = ["RoutedHumans"]
