"""Scenes beyond CrowdNav's crossings (a room with furniture, the paper's PedSim-like hall).

They are ``solonav.sim.scenarios.SCENARIOS`` entries, registered there as lazy references to this module.

``room``: a 10 m x 10 m room (walls as thin rectangles) with chairs (0.45 m squares), tables (1.2 x 0.8 m
rectangles or 0.5 m-radius round tables) placed at random, never on the robot's start (0, -4) or goal (0, 4)
and always leaving the robot a way through (checked on a grid). People start and aim at free points apart from
each other and from the robot, and pick new goals among free points of the room (``goal_region``).

``hall``: the paper's PedSim training scene: a 30 m x 30 m hall with pillars, a few tables and a service counter
with a queue of people in front of it (``scene.queue`` slots, ``extras["queue_members"]``, served one every
``service_time`` seconds by the social force crowd), some people walking in groups of two or three
(``scene.groups``) and the rest alone, everyone wandering between free points of the hall. The robot crosses
the hall from (0, -10) to (0, 10). ``extras["human_policy"]`` is ``"social_force"``.

Both draw everything from ``np.random.default_rng(seed)`` and give up with :class:`ScenarioError` after a
bounded number of tries.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.scenarios import GoalRegion, ScenarioError, Scene, apply_options
from solonav.utils.validation import ConfigError, check_positive

WALL_THICKNESS = 0.2
CHAIR_SIZE = 0.45
TABLE_SIZE = (1.2, 0.8)
ROUND_TABLE_RADIUS = 0.5
PILLAR_RADIUS = 0.4
GAP = 0.2  # the least gap between people (and the robot) at the start, and between their goals
_BATCH = 64  # candidate points drawn at once


def _check_count(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ConfigError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class RoomLayout:
    """Options of the ``room`` scenario."""

    human_num: int = 5
    n_chairs: int = 4
    n_tables: int = 2
    human_radius: float = 0.3
    human_v_pref: float = 1.0
    robot_radius: float = 0.3
    max_tries: int = 2000

    def __post_init__(self) -> None:
        for name in ("human_num", "n_chairs", "n_tables"):
            _check_count(f"room.{name}", getattr(self, name))
        for name in ("human_radius", "human_v_pref", "robot_radius"):
            check_positive(f"room.{name}", getattr(self, name))
        if _check_count("room.max_tries", self.max_tries) < 1:
            raise ConfigError(f"room.max_tries must be >= 1, got {self.max_tries!r}")


@dataclass(frozen=True)
class HallLayout:
    """Options of the ``hall`` scenario."""

    human_num: int = 30
    queue_len: int = 6
    n_groups: int = 4
    n_tables: int = 4
    service_time: float = 8.0
    human_radius: float = 0.3
    human_v_pref: float = 1.0
    robot_radius: float = 0.3
    max_tries: int = 5000

    def __post_init__(self) -> None:
        for name in ("human_num", "queue_len", "n_groups", "n_tables"):
            _check_count(f"hall.{name}", getattr(self, name))
        if self.queue_len > 12:
            raise ConfigError(f"hall.queue_len must be at most 12 (the room in front of the counter), "
                              f"got {self.queue_len!r}")
        for name in ("service_time", "human_radius", "human_v_pref", "robot_radius"):
            check_positive(f"hall.{name}", getattr(self, name))
        if _check_count("hall.max_tries", self.max_tries) < 1:
            raise ConfigError(f"hall.max_tries must be >= 1, got {self.max_tries!r}")


# --- helpers ---------------------------------------------------------------------------------------------
def _walls(half: float) -> list[PolygonObstacle]:
    """Four thin walls whose inner faces bound the square [-half, half]^2."""
    t = WALL_THICKNESS
    long = 2 * half + 2 * t
    return [PolygonObstacle.rectangle((0.0, half + t / 2), long, t, label="wall"),
            PolygonObstacle.rectangle((0.0, -half - t / 2), long, t, label="wall"),
            PolygonObstacle.rectangle((half + t / 2, 0.0), t, long, label="wall"),
            PolygonObstacle.rectangle((-half - t / 2, 0.0), t, long, label="wall")]


def passage_exists(obstacles: ObstacleSet, start: np.ndarray, goal: np.ndarray, radius: float,
                   bounds: tuple[float, float, float, float], resolution: float = 0.1) -> bool:
    """Whether a disc of ``radius`` can travel from ``start`` to ``goal`` within ``bounds`` among ``obstacles``.

    Conservative: grid cells whose centre has a clearance of ``radius + resolution / 2`` are free, so the
    straight segment between two neighbouring free cells is free for the disc (distance is 1-Lipschitz);
    start and goal must reach their own cells the same way.
    """
    from scipy import ndimage

    xmin, xmax, ymin, ymax = bounds
    xs = np.arange(xmin + resolution / 2, xmax, resolution)
    ys = np.arange(ymin + resolution / 2, ymax, resolution)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    need = radius + resolution / 2
    clearance = obstacles.distance_to_points(np.stack([gx.ravel(), gy.ravel()], axis=1)) if len(obstacles) \
        else np.full(gx.size, np.inf)
    free = (clearance > need).reshape(gx.shape)
    labels, _ = ndimage.label(free)
    ends = np.array([start, goal], dtype=float)
    if len(obstacles) and np.any(obstacles.distance_to_points(ends) <= radius + resolution):
        return False
    cells = [(int(np.clip(round((x - xs[0]) / resolution), 0, len(xs) - 1)),
              int(np.clip(round((y - ys[0]) / resolution), 0, len(ys) - 1))) for x, y in ends]
    a, b = labels[cells[0]], labels[cells[1]]
    return bool(a != 0 and a == b)


class _Sampler:
    """Draws points uniformly in a box until a test passes, in batches, within a bounded number of tries."""

    def __init__(self, rng: np.random.Generator, scenario: str, seed: int, max_tries: int) -> None:
        self.rng, self.scenario, self.seed, self.max_tries = rng, scenario, seed, max_tries

    def point(self, low: tuple[float, float], high: tuple[float, float], ok: Callable[[np.ndarray], np.ndarray],
              what: str, hint: str) -> np.ndarray:
        tries = 0
        while tries < self.max_tries:
            k = min(_BATCH, self.max_tries - tries)
            candidates = self.rng.uniform(low, high, size=(k, 2))
            tries += k
            good = np.flatnonzero(ok(candidates))
            if len(good):
                return candidates[good[0]]
        raise ScenarioError(f"{self.scenario} (seed {self.seed}): could not place {what} after {self.max_tries} "
                            f"tries; {hint}")


def _apart(points: np.ndarray, others: list, radius: float, gap: float) -> np.ndarray:
    """Which points (K, 2) keep ``radius + r_j + gap`` from every placed disc (x_j, y_j, r_j) in ``others``."""
    if not others:
        return np.ones(len(points), dtype=bool)
    placed = np.asarray(others, dtype=float)
    d = np.linalg.norm(points[:, None, :] - placed[None, :, :2], axis=-1)
    return np.all(d >= radius + placed[None, :, 2] + gap, axis=1)


def _free(obstacles: ObstacleSet, points: np.ndarray, clearance: float) -> np.ndarray:
    return obstacles.distance_to_points(points) >= clearance


def _clear_of(points: np.ndarray, center: np.ndarray, distance: float) -> np.ndarray:
    return np.linalg.norm(points - center, axis=1) >= distance


def _goal_points(sampler: _Sampler, obstacles: ObstacleSet, half: float, count: int, clearance: float,
                 spacing: float, keep_out: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Up to ``count`` free points ``spacing`` apart (fewer if the tries run out, but at least two)."""
    points: list[tuple[float, float, float]] = []
    rng = sampler.rng
    tries = 0
    while len(points) < count and tries < sampler.max_tries:
        candidates = rng.uniform(-half + clearance, half - clearance, size=(_BATCH, 2))
        tries += _BATCH
        ok = _free(obstacles, candidates, clearance)
        if keep_out is not None:
            ok &= ~keep_out(candidates)
        for c in candidates[ok]:
            if len(points) < count and _apart(c[None], points, 0.0, spacing)[0]:
                points.append((float(c[0]), float(c[1]), 0.0))
    if len(points) < 2:
        raise ScenarioError(f"{sampler.scenario} (seed {sampler.seed}): could not find two free goal points "
                            f"after {tries} tries")
    return np.array([p[:2] for p in points])


# --- room ------------------------------------------------------------------------------------------------
ROOM_HALF = 5.0
ROOM_LAYOUTS = 50  # furniture layouts tried before giving up on a passage


def room(seed: int, layout: RoomLayout | None = None, **overrides: Any) -> Scene:
    """A furnished 10 m x 10 m room; options are :class:`RoomLayout` fields."""
    layout = apply_options(RoomLayout, "room", layout, overrides)
    rng = np.random.default_rng(seed)
    sampler = _Sampler(rng, "room", seed, layout.max_tries)
    half = ROOM_HALF
    start, goal = np.array([0.0, -half + 1.0]), np.array([0.0, half - 1.0])
    walls = _walls(half)
    bounds = (-half, half, -half, half)
    hint_furniture = "too much furniture for the room (reduce n_chairs or n_tables)"
    for _ in range(ROOM_LAYOUTS):
        furniture: list = []
        bodies: list[tuple[float, float, float]] = []
        pieces = ["chair"] * layout.n_chairs + ["table"] * layout.n_tables
        for k, piece in enumerate(pieces):
            angle = float(rng.uniform(0, np.pi / 2))
            if piece == "chair":
                kind, bound = "chair", CHAIR_SIZE / math.sqrt(2)
            elif rng.random() < 0.5:
                kind, bound = "table", math.hypot(*TABLE_SIZE) / 2
            else:
                kind, bound = "round_table", ROUND_TABLE_RADIUS
            clear_ends = bound + layout.robot_radius + 0.5

            def ok(c: np.ndarray, bound: float = bound, clear_ends: float = clear_ends,
                   bodies: list = bodies) -> np.ndarray:
                # Bounding circles keep 0.1 m from each other and clear the robot's start and goal.
                return (_clear_of(c, start, clear_ends) & _clear_of(c, goal, clear_ends)
                        & _apart(c, bodies, bound, 0.1))

            lim = half - bound
            c = sampler.point((-lim, -lim), (lim, lim), ok, f"{piece} {k}", hint_furniture)
            center = (float(c[0]), float(c[1]))
            if kind == "chair":
                furniture.append(PolygonObstacle.rectangle(center, CHAIR_SIZE, CHAIR_SIZE, angle, label="chair"))
            elif kind == "table":
                furniture.append(PolygonObstacle.rectangle(center, *TABLE_SIZE, angle, label="table"))
            else:
                furniture.append(CircleObstacle(center, ROUND_TABLE_RADIUS, label="round_table"))
            bodies.append((center[0], center[1], bound))
        obstacles = ObstacleSet(tuple(walls + furniture))
        if passage_exists(obstacles, start, goal, layout.robot_radius, bounds):
            break
    else:
        raise ScenarioError(f"room (seed {seed}): no layout of {layout.n_chairs} chairs and {layout.n_tables} "
                            f"tables out of {ROOM_LAYOUTS} left the robot a passage from start to goal; "
                            f"reduce n_chairs or n_tables")

    r = layout.human_radius
    starts_placed = [(start[0], start[1], layout.robot_radius)]
    goals_placed = [(goal[0], goal[1], layout.robot_radius)]
    lim = half - r - 0.1
    hint = "the room is too crowded (reduce human_num or the furniture)"
    starts, goals = [], []
    for i in range(layout.human_num):
        s = sampler.point((-lim, -lim), (lim, lim),
                          lambda c: _free(obstacles, c, r + GAP) & _apart(c, starts_placed, r, GAP),
                          f"human {i} start", hint)
        g = sampler.point((-lim, -lim), (lim, lim),
                          lambda c, s=s: (_free(obstacles, c, r + GAP) & _apart(c, goals_placed, r, GAP)
                                          & (np.linalg.norm(c - s, axis=1) >= 2.0)),
                          f"human {i} goal", hint)
        starts_placed.append((s[0], s[1], r))
        goals_placed.append((g[0], g[1], r))
        starts.append(s)
        goals.append(g)
    points = _goal_points(sampler, obstacles, half, 20, r + 0.3, 1.0)
    return Scene("room", seed, start, goal, np.pi / 2, np.array(starts).reshape(-1, 2),
                 np.array(goals).reshape(-1, 2), r, layout.human_v_pref, obstacles=obstacles,
                 bounds=(-half - 0.5, half + 0.5, -half - 0.5, half + 0.5),
                 goal_region=GoalRegion("points", tuple(map(tuple, points.tolist()))))


# --- hall ------------------------------------------------------------------------------------------------
HALL_HALF = 15.0
HALL_ROBOT_START = (0.0, -10.0)
HALL_ROBOT_GOAL = (0.0, 10.0)
COUNTER_CENTER = (9.0, 14.5)
COUNTER_SIZE = (5.0, 1.0)
QUEUE_HEAD = (9.0, 13.2)  # 0.8 m in front of the counter
QUEUE_SPACING = 0.9
QUEUE_EXIT = (4.5, 12.5)
PILLARS = ((-7.5, -7.5), (-7.5, 7.5), (7.5, -7.5), (7.5, 7.5))
HALL_LAYOUTS = 50
GROUP_TRIES = 200  # group placements (each a free centre and goal) tried before giving up


@dataclass(frozen=True)
class _Lane:
    """The queue's lane in front of the counter, kept clear of furniture and of everyone else."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def contains(self, c: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which points (K, 2) lie within the lane grown by ``margin``."""
        return ((c[:, 0] > self.xmin - margin) & (c[:, 0] < self.xmax + margin)
                & (c[:, 1] > self.ymin - margin) & (c[:, 1] < self.ymax + margin))


def _hall_tables(sampler: _Sampler, layout: HallLayout, bodies: list, start: np.ndarray, goal: np.ndarray,
                 lane: _Lane) -> list:
    """One draw of the hall's tables, 1.2 m apart from each other and from ``bodies`` (which grows with them)."""
    rng = sampler.rng
    tables: list = []
    for k in range(layout.n_tables):
        angle = float(rng.uniform(0, np.pi / 2))
        round_table = rng.random() < 0.5
        bound = ROUND_TABLE_RADIUS if round_table else math.hypot(*TABLE_SIZE) / 2
        clear_ends = bound + layout.robot_radius + 1.0

        def ok(c: np.ndarray, bound: float = bound, clear_ends: float = clear_ends) -> np.ndarray:
            # 1.2 m between pieces for people to pass; clear of the robot's ends, the queue and its exit.
            return (_clear_of(c, start, clear_ends) & _clear_of(c, goal, clear_ends)
                    & _clear_of(c, np.array(QUEUE_EXIT), bound + 1.0) & ~lane.contains(c, bound + 1.0)
                    & _apart(c, bodies, bound, 1.2))

        lim = HALL_HALF - 2.5
        c = sampler.point((-lim, -lim), (lim, lim), ok, f"table {k}", "too many tables (reduce n_tables)")
        center = (float(c[0]), float(c[1]))
        if round_table:
            tables.append(CircleObstacle(center, ROUND_TABLE_RADIUS, label="round_table"))
        else:
            tables.append(PolygonObstacle.rectangle(center, *TABLE_SIZE, angle, label="table"))
        bodies.append((center[0], center[1], bound))
    return tables


def _hall_obstacles(sampler: _Sampler, layout: HallLayout, start: np.ndarray, goal: np.ndarray,
                    lane: _Lane) -> ObstacleSet:
    """Walls, counter, pillars and the first draw of tables that leaves the robot a passage from start to goal."""
    half = HALL_HALF
    fixed = _walls(half) + [PolygonObstacle.rectangle(COUNTER_CENTER, *COUNTER_SIZE, label="counter")]
    fixed += [CircleObstacle(c, PILLAR_RADIUS, label="pillar") for c in PILLARS]
    fixed_bodies = [(x, y, PILLAR_RADIUS) for x, y in PILLARS]
    fixed_bodies.append((*COUNTER_CENTER, math.hypot(*COUNTER_SIZE) / 2))
    for _ in range(HALL_LAYOUTS):
        tables = _hall_tables(sampler, layout, list(fixed_bodies), start, goal, lane)
        obstacles = ObstacleSet(tuple(fixed + tables))
        if passage_exists(obstacles, start, goal, layout.robot_radius, (-half, half, -half, half), resolution=0.25):
            return obstacles
    raise ScenarioError(f"hall (seed {sampler.seed}): no layout of {layout.n_tables} tables out of {HALL_LAYOUTS} "
                        f"left the robot a passage from start to goal; reduce n_tables")


class _HallCrowd:
    """The hall's people as they are placed: starts and goals free of obstacles and the lane, apart from the
    robot's and from each other's."""

    hint = "the hall is too crowded (reduce human_num)"

    def __init__(self, obstacles: ObstacleSet, lane: _Lane, layout: HallLayout, start: np.ndarray,
                 goal: np.ndarray) -> None:
        self.obstacles, self.lane, self.r = obstacles, lane, layout.human_radius
        self.lim = HALL_HALF - self.r - 0.5
        self.starts_placed: list = [(start[0], start[1], layout.robot_radius)]
        self.goals_placed: list = [(goal[0], goal[1], layout.robot_radius)]
        self.starts: list[np.ndarray] = []
        self.goals: list[np.ndarray] = []

    def free_start(self, c: np.ndarray) -> np.ndarray:
        return (_free(self.obstacles, c, self.r + GAP) & ~self.lane.contains(c)
                & _apart(c, self.starts_placed, self.r, GAP))

    def free_goal(self, c: np.ndarray, origin: np.ndarray) -> np.ndarray:
        return (_free(self.obstacles, c, self.r + GAP) & ~self.lane.contains(c)
                & _apart(c, self.goals_placed, self.r, GAP) & (np.linalg.norm(c - origin, axis=1) >= 5.0))

    def add(self, start: np.ndarray, goal: np.ndarray) -> None:
        self.starts.append(start)
        self.goals.append(goal)
        self.starts_placed.append((start[0], start[1], self.r))
        self.goals_placed.append((goal[0], goal[1], self.r))

    def place_group(self, sampler: _Sampler, g: int, size: int) -> tuple[np.ndarray, np.ndarray]:
        """Starts and goals of walking group ``g``: ``size`` people side by side across their walking direction."""
        lim = self.lim
        offsets = (np.arange(size) - (size - 1) / 2) * (2 * self.r + GAP)
        for _ in range(GROUP_TRIES):
            center = sampler.point((-lim, -lim), (lim, lim), self.free_start, f"group {g}", self.hint)
            target = sampler.point((-lim, -lim), (lim, lim), lambda c, o=center: self.free_goal(c, o),
                                   f"group {g} goal", self.hint)
            heading = (target - center) / np.linalg.norm(target - center)
            side = np.array([-heading[1], heading[0]])
            members = center + offsets[:, None] * side
            member_goals = target + offsets[:, None] * side
            if (self.free_start(members).all() and np.all(np.abs(members) <= lim)
                    and np.all([self.free_goal(m[None], center)[0] for m in member_goals])
                    and np.all(np.abs(member_goals) <= lim)):
                return members, member_goals
        raise ScenarioError(f"hall (seed {sampler.seed}): could not place group {g} after {GROUP_TRIES} tries; "
                            f"{self.hint}")

    def groups(self, sampler: _Sampler, layout: HallLayout) -> list[list[int]]:
        """Up to ``layout.n_groups`` walking groups of two or three, while people are left to place."""
        groups: list[list[int]] = []
        for g in range(layout.n_groups):
            size = min(int(sampler.rng.integers(2, 4)), layout.human_num - len(self.starts))
            if size < 2:
                break
            members, member_goals = self.place_group(sampler, g, size)
            groups.append(list(range(len(self.starts), len(self.starts) + size)))
            for m, mg in zip(members, member_goals, strict=True):
                self.add(m, mg)
        return groups

    def singles(self, sampler: _Sampler, human_num: int) -> None:
        """Everyone not yet placed, walking alone."""
        lim = self.lim
        for i in range(len(self.starts), human_num):
            s = sampler.point((-lim, -lim), (lim, lim), self.free_start, f"human {i} start", self.hint)
            g = sampler.point((-lim, -lim), (lim, lim), lambda c, s=s: self.free_goal(c, s), f"human {i} goal",
                              self.hint)
            self.add(s, g)


def hall(seed: int, layout: HallLayout | None = None, **overrides: Any) -> Scene:
    """The paper's PedSim-like 30 m x 30 m hall; options are :class:`HallLayout` fields."""
    layout = apply_options(HallLayout, "hall", layout, overrides)
    sampler = _Sampler(np.random.default_rng(seed), "hall", seed, layout.max_tries)
    half = HALL_HALF
    start, goal = np.array(HALL_ROBOT_START), np.array(HALL_ROBOT_GOAL)
    slots = np.array([[QUEUE_HEAD[0], QUEUE_HEAD[1] - k * QUEUE_SPACING] for k in range(layout.queue_len)])
    lane = _Lane(QUEUE_HEAD[0] - 1.2, QUEUE_HEAD[0] + 1.2, (slots[-1, 1] if len(slots) else QUEUE_HEAD[1]) - 0.8,
                 half)
    obstacles = _hall_obstacles(sampler, layout, start, goal, lane)
    crowd = _HallCrowd(obstacles, lane, layout, start, goal)
    # The queue: its first members stand at the slots, which are also their goals.
    queue_n = min(layout.queue_len, layout.human_num)
    for k in range(queue_n):
        crowd.add(slots[k].copy(), slots[k].copy())
    groups = crowd.groups(sampler, layout)
    crowd.singles(sampler, layout.human_num)

    points = _goal_points(sampler, obstacles, half, 40, 0.8, 1.5, keep_out=lambda c: lane.contains(c, 0.5))
    extras = {"human_policy": "social_force"}
    if queue_n:
        extras.update(queue_members=list(range(queue_n)), queue_service_time=float(layout.service_time),
                      queue_exit_goal=QUEUE_EXIT)
    r = layout.human_radius
    return Scene("hall", seed, start, goal, np.pi / 2, np.array(crowd.starts).reshape(-1, 2),
                 np.array(crowd.goals).reshape(-1, 2), r, layout.human_v_pref, obstacles=obstacles,
                 bounds=(-half - 0.5, half + 0.5, -half - 0.5, half + 0.5),
                 goal_region=GoalRegion("points", tuple(map(tuple, points.tolist()))), groups=groups,
                 queue=slots if queue_n else None, extras=extras)


__all__ = ["HallLayout", "RoomLayout", "hall", "passage_exists", "room"]
