"""Scenarios: where the robot and the people start and go, and what static obstacles stand in the way.

``circle_crossing`` and ``square_crossing`` reproduce CrowdNav's ``crowd_sim`` sampling draw for draw (test
``tests/sim/test_scenarios.py`` checks all 1200 validation and test cases of CrowdNav's env.config). Their
randomness is a local ``np.random.RandomState(seed)``, the same Mersenne-Twister stream as CrowdNav's
``np.random.seed(seed)`` followed by ``np.random.random()`` draws, so no global state is touched.

Seeds follow CrowdNav: validation case i has seed i, test case i seed 1000 + i, training case i seed 2000 + i.

Every scenario is a ``SCENARIOS`` entry, registered below: the crossings as objects, the scenes of
:mod:`solonav.sim.scenes` (room, hall) and the recorded ETH/UCY crowds of :mod:`solonav.sim.replay` (eth, hotel,
univ, zara1, zara2; 100 val and 100 test cases each, their own ``split_sizes``) as lazy references, loaded on
first use. A new scenario is one factory
``f(seed, **options) -> Scene`` and one ``SCENARIOS.register(name, f)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.social import DISCOMFORT_DIST
from solonav.utils.registry import Registry
from solonav.utils.validation import ConfigError, check_in, check_positive, with_options

SPLIT_OFFSETS = {"val": 0, "test": 1000, "train": 2000}
SPLIT_SIZES = {"val": 100, "test": 500, "train": 2**32 - 1 - 2000}


class ScenarioError(ConfigError, RuntimeError):
    """A scenario could not be generated (e.g. it cannot place its people within the retry budget): a ConfigError,
    since the options asked for (too many people for the scene) are what to change."""


def split_size(split: str, scenario: str | None = None) -> int:
    """The number of cases of ``split``: CrowdNav's (``SPLIT_SIZES``), or the scenario's own where it registered
    ``split_sizes`` (the ETH/UCY scenes: 100 val and 100 test cases, no train split)."""
    check_in("split", split, SPLIT_OFFSETS)
    sizes = SCENARIOS.info(scenario).get("split_sizes", SPLIT_SIZES) if scenario is not None else SPLIT_SIZES
    if split not in sizes:
        raise ConfigError(f"scenario {scenario!r} has no {split!r} cases (its splits: "
                          f"{', '.join(f'{k} {v}' for k, v in sizes.items())})")
    return sizes[split]


def _of(scenario: str | None) -> str:
    return f" of scenario {scenario!r}" if scenario is not None and "split_sizes" in SCENARIOS.info(scenario) else ""


def case_seed(split: str, index: int, scenario: str | None = None) -> int:
    """CrowdNav's seed for case ``index`` of ``split`` (val 0+i, test 1000+i, train 2000+i), the index checked
    against the split's size (the ``scenario``'s own, where it has one)."""
    size = split_size(split, scenario)
    if not (0 <= int(index) < size):
        raise ConfigError(f"case index must be in [0, {size}) for split {split!r}{_of(scenario)}, got {index!r}")
    return SPLIT_OFFSETS[split] + int(index)


def case_range(split: str, start: int, count: int, *, names: tuple[str, str] = ("start", "episodes"),
               scenario: str | None = None) -> range:
    """The case indices ``start`` .. ``start + count - 1`` of ``split`` (of ``scenario``, which may have its own
    split sizes); a count below 1, a negative start or a range past the end of the split raises ConfigError naming
    ``names`` (the start's and the count's), so a run is refused before its first episode rather than failing at
    its last."""
    size = split_size(split, scenario)
    start_name, count_name = names
    if count < 1:
        raise ConfigError(f"{count_name} must be >= 1, got {count}")
    if start < 0:
        raise ConfigError(f"{start_name} must be >= 0, got {start}")
    if start + count > size:
        raise ConfigError(f"case index must be in [0, {size}) for split {split!r}{_of(scenario)}, but {start_name} "
                          f"{start} with {count_name} {count} reaches case {start + count - 1}")
    return range(start, start + count)


@dataclass(frozen=True)
class GoalRegion:
    """Where a person picks a new goal on arrival (for long scenes); sampled from the world's own generator."""

    kind: str  # "circle" (opposite-ish point on a circle), "box" (uniform in a box), "points" (one of them)
    params: tuple = ()

    def sample(self, rng: np.random.Generator, position: np.ndarray) -> np.ndarray:
        if self.kind == "circle":
            (radius,) = self.params
            angle = rng.uniform(0, 2 * np.pi)
            return np.array([radius * np.cos(angle), radius * np.sin(angle)])
        if self.kind == "box":
            xmin, xmax, ymin, ymax = self.params
            return np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)])
        if self.kind == "points":
            points = np.asarray(self.params, dtype=float)
            far = np.linalg.norm(points - position, axis=1) > 1.0
            choices = points[far] if far.any() else points
            return choices[rng.integers(len(choices))].copy()
        raise ConfigError(f"goal region kind must be circle, box or points, got {self.kind!r}")


@dataclass
class Scene:
    """One episode's initial layout; the world copies it at reset and never changes it."""

    name: str
    seed: int
    robot_start: np.ndarray
    robot_goal: np.ndarray
    robot_heading: float
    human_starts: np.ndarray  # (N, 2)
    human_goals: np.ndarray  # (N, 2)
    human_radii: np.ndarray  # (N,)
    human_v_pref: np.ndarray  # (N,)
    obstacles: ObstacleSet = field(default_factory=ObstacleSet)
    bounds: tuple[float, float, float, float] = (-6.0, 6.0, -6.0, 6.0)
    goal_region: GoalRegion | None = None
    groups: list[list[int]] = field(default_factory=list)  # walking groups (indices of humans)
    queue: np.ndarray | None = None  # queue slots (K, 2) for a queueing scene, head first
    extras: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.robot_start = np.asarray(self.robot_start, dtype=float)
        self.robot_goal = np.asarray(self.robot_goal, dtype=float)
        self.human_starts = np.asarray(self.human_starts, dtype=float).reshape(-1, 2)
        self.human_goals = np.asarray(self.human_goals, dtype=float).reshape(-1, 2)
        n = len(self.human_starts)
        self.human_radii = np.broadcast_to(np.asarray(self.human_radii, dtype=float), (n,)).copy()
        self.human_v_pref = np.broadcast_to(np.asarray(self.human_v_pref, dtype=float), (n,)).copy()
        if self.human_goals.shape != self.human_starts.shape:
            raise ConfigError(f"scene {self.name}: {len(self.human_goals)} goals for {n} humans")

    @property
    def n_humans(self) -> int:
        return len(self.human_starts)

    @property
    def human_policy(self) -> str | None:
        """The crowd model this scene asks for, if any (``extras["human_policy"]``)."""
        return self.extras.get("human_policy")


@dataclass(frozen=True)
class CrowdNavLayout:
    """CrowdNav's env.config defaults for its two crossing scenarios."""

    human_num: int = 5
    circle_radius: float = 4.0
    square_width: float = 10.0
    human_radius: float = 0.3
    human_v_pref: float = 1.0
    robot_radius: float = 0.3
    discomfort_dist: float = DISCOMFORT_DIST
    max_tries: int = 10_000

    def __post_init__(self) -> None:
        if not isinstance(self.human_num, int) or self.human_num < 0:
            raise ConfigError(f"scenario.human_num must be a non-negative integer, got {self.human_num!r}")
        for name in ("circle_radius", "square_width", "human_radius", "human_v_pref", "robot_radius"):
            check_positive(f"scenario.{name}", getattr(self, name))
        check_positive("scenario.discomfort_dist", self.discomfort_dist, allow_zero=True)


def _place(draw: Callable[[], tuple[float, float]], clear: Callable[[float, float], bool], what: str,
           max_tries: int) -> tuple[float, float]:
    for _ in range(max_tries):
        x, y = draw()
        if clear(x, y):
            return x, y
    raise ScenarioError(f"could not place {what} after {max_tries} tries; the scene is too crowded "
                        f"(reduce human_num or enlarge the scene)")


def apply_options(layout_cls: type, scenario: str, layout, overrides: dict):
    """``layout`` (or the defaults) with the scenario options ``overrides``, refusing unknown ones by name."""
    return with_options(layout or layout_cls(), "scenario", overrides, f" for {scenario}")


def circle_crossing(seed: int, layout: CrowdNavLayout | None = None, **overrides) -> Scene:
    """CrowdNav's circle crossing: people start on a 4 m circle (with noise) and cross to the opposite point."""
    layout = apply_options(CrowdNavLayout, "circle_crossing", layout, overrides)
    rs = np.random.RandomState(seed)
    radius = layout.circle_radius
    # Agents placed so far: (px, py, gx, gy, radius); the robot first.
    placed = [(0.0, -radius, 0.0, radius, layout.robot_radius)]
    starts, goals = [], []
    for i in range(layout.human_num):
        def draw() -> tuple[float, float]:
            angle = rs.random_sample() * np.pi * 2
            px_noise = (rs.random_sample() - 0.5) * layout.human_v_pref
            py_noise = (rs.random_sample() - 0.5) * layout.human_v_pref
            return radius * np.cos(angle) + px_noise, radius * np.sin(angle) + py_noise

        def clear(px: float, py: float) -> bool:
            for ax, ay, gx, gy, ar in placed:
                min_dist = layout.human_radius + ar + layout.discomfort_dist
                if np.linalg.norm((px - ax, py - ay)) < min_dist or np.linalg.norm((px - gx, py - gy)) < min_dist:
                    return False
            return True

        px, py = _place(draw, clear, f"human {i} of circle_crossing (seed {seed})", layout.max_tries)
        placed.append((px, py, -px, -py, layout.human_radius))
        starts.append((px, py))
        goals.append((-px, -py))
    bound = radius + 2.0
    return Scene("circle_crossing", seed, np.array([0.0, -radius]), np.array([0.0, radius]), np.pi / 2,
                 np.array(starts).reshape(-1, 2), np.array(goals).reshape(-1, 2), layout.human_radius,
                 layout.human_v_pref, bounds=(-bound, bound, -bound, bound),
                 goal_region=GoalRegion("circle", (radius,)))


def square_crossing(seed: int, layout: CrowdNavLayout | None = None, **overrides) -> Scene:
    """CrowdNav's square crossing: people start on one half of a 10 m square and cross to the other half."""
    layout = apply_options(CrowdNavLayout, "square_crossing", layout, overrides)
    rs = np.random.RandomState(seed)
    width = layout.square_width
    placed = [(0.0, -layout.circle_radius, 0.0, layout.circle_radius, layout.robot_radius)]
    starts, goals = [], []
    for i in range(layout.human_num):
        sign = -1 if rs.random_sample() > 0.5 else 1

        def clear_start(px: float, py: float) -> bool:
            return all(np.linalg.norm((px - ax, py - ay)) >= layout.human_radius + ar + layout.discomfort_dist
                       for ax, ay, _, _, ar in placed)

        def clear_goal(gx: float, gy: float) -> bool:
            return all(np.linalg.norm((gx - bx, gy - by)) >= layout.human_radius + ar + layout.discomfort_dist
                       for _, _, bx, by, ar in placed)

        px, py = _place(lambda s=sign: (rs.random_sample() * width * 0.5 * s, (rs.random_sample() - 0.5) * width),
                        clear_start, f"human {i} start of square_crossing (seed {seed})", layout.max_tries)
        gx, gy = _place(lambda s=sign: (rs.random_sample() * width * 0.5 * -s, (rs.random_sample() - 0.5) * width),
                        clear_goal, f"human {i} goal of square_crossing (seed {seed})", layout.max_tries)
        placed.append((px, py, gx, gy, layout.human_radius))
        starts.append((px, py))
        goals.append((gx, gy))
    half = width / 2 + 1.0
    return Scene("square_crossing", seed, np.array([0.0, -layout.circle_radius]),
                 np.array([0.0, layout.circle_radius]), np.pi / 2, np.array(starts).reshape(-1, 2),
                 np.array(goals).reshape(-1, 2), layout.human_radius, layout.human_v_pref,
                 bounds=(-half, half, -half, half),
                 goal_region=GoalRegion("box", (-width / 2, width / 2, -width / 2, width / 2)))


SceneFactory = Callable[..., Scene]
SCENARIOS: Registry[SceneFactory] = Registry("scenario")
SCENARIOS.register("circle_crossing", circle_crossing, description="CrowdNav's circle crossing (5 people, 4 m circle)")
SCENARIOS.register("square_crossing", square_crossing, description="CrowdNav's square crossing (5 people, 10 m square)")
SCENARIOS.register("room", "solonav.sim.scenes:room", description="a furnished 10 m x 10 m room with walls")
SCENARIOS.register("hall", "solonav.sim.scenes:hall",
                   description="the paper's PedSim-like 30 m hall: social force, groups, a queue")
_REPLAY_SPLITS = {"val": 100, "test": 100}  # solonav.sim.replay.SPLIT_SIZES (a test checks they agree)
for _name, _what in (("eth", "ETH (biwi_eth; speeds ~1.67x too high, as published)"), ("hotel", "HOTEL (biwi_hotel)"),
                     ("univ", "UNIV (students001, students003)"), ("zara1", "ZARA1 (crowds_zara01)"),
                     ("zara2", "ZARA2 (crowds_zara02)")):
    SCENARIOS.register(_name, f"solonav.sim.replay:{_name}", split_sizes=_REPLAY_SPLITS,
                       description=f"the recorded crowd of {_what}, replayed (ETH/UCY)")


def make_scene(name: str, split: str = "test", index: int = 0, **options: Any) -> Scene:
    """Scene ``index`` of ``split`` for the scenario ``name`` (CrowdNav's seeding), with scenario options."""
    factory = SCENARIOS[name]
    return factory(case_seed(split, index, name), **options)


__all__ = [
    "CircleObstacle",
    "CrowdNavLayout",
    "GoalRegion",
    "ObstacleSet",
    "PolygonObstacle",
    "SCENARIOS",
    "Scene",
    "ScenarioError",
    "case_range",
    "case_seed",
    "circle_crossing",
    "make_scene",
    "split_size",
    "square_crossing",
]
