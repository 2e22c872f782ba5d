"""Scripted demonstrators: robot policies that drive like human operators of uneven skill and manners.

SoLo T-DIRL learns its reward from demonstrations *ranked* by how much they disturb the people around the
robot, so the demonstrations must differ widely in manners while mostly still reaching the goal. Each
demonstrator here is an honest robot policy (``name``, ``reset(info)``, ``act(observation) -> command``): it uses
only what the observation gives it (``observation.robot`` and the people, either the ground-truth
``observation.humans`` as CrowdNav's robots do or the tracker's ``observation.people``) and, where the episode
info carries one, the static map. It drives a holonomic robot with :class:`~solonav.sim.robot.ActionXY` and a
unicycle one with :class:`~solonav.sim.robot.ActionVW` (tracking its desired velocity with
:func:`~solonav.baselines.orca.velocity_to_unicycle`).

The presets (:data:`DEMONSTRATORS`, built by :func:`make_demonstrator`):

- ``careful``: ORCA with a 0.3 m safety margin and 80 % of the preferred speed, a steady hand;
- ``normal``: ORCA with a 0.1 m margin at full speed;
- ``timid``: ORCA with a 0.35 m margin at 70 % speed that slows down as people come near, crawls for people
  walking towards it (flinching aside if they keep coming) and now and then hesitates while anyone is close;
- ``hurried``: ORCA with a 0.5 s time horizon and a 1 cm margin at full speed: nearly straight, cutting close;
- ``reckless``: straight at the goal at full speed, swerving only from a collision less than 0.5 s away;
- ``sf_polite`` / ``sf_pushy``: a social-force robot (attraction to the goal, exponential repulsion from people
  ahead, a last-moment swerve from a collision within 0.5 s), strongly repelled over a long range and
  anticipating people's motion / weakly and briefly repelled with a strong pull to the goal;
- ``noisy``: ORCA (0.15 m margin, full speed) behind a shaky joystick (strong, temporally correlated Gaussian
  command noise, 0.25 m/s).

Randomness (command noise, hesitation) comes from a ``numpy.random.Generator`` seeded per episode, so an episode is
reproducible: :meth:`Demonstrator.set_episode_seed` fixes the next episode's stream to ``(seed, episode_seed)``
(:func:`solonav.demos.collect.collect` passes the case seed); without it the ``k``-th :meth:`~Demonstrator.reset`
of a demonstrator uses ``(seed, k)``.

Common habits (:class:`DemonstratorParams`): with a known static map a demonstrator follows the shortest way
around the obstacles (:class:`Route`) instead of heading straight at the goal; margins fade near the goal so that
a goal beside a standing person can be reached; the ORCA presets get impatient (drop margins and shyness) after
a few seconds without progress.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from solonav.baselines.orca import velocity_to_unicycle
from solonav.sim.orca import ORCAParams, ORCAPlanner
from solonav.sim.robot import ActionXY, Command
from solonav.sim.world import EpisodeInfo, Observation
from solonav.utils.validation import ConfigError, check_finite, check_in, check_positive

PERCEPTIONS = ("humans", "people")
_SWERVE_TURNS = np.radians([0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90])
STUCK_PROGRESS = 0.5  # m: less progress toward the goal than this within ``patience`` seconds is being stuck


def _check_fraction(name: str, value: object, *, upper_open: bool = False, allow_zero: bool = True) -> float:
    number = check_finite(name, value)
    lo_ok = number >= 0 if allow_zero else number > 0
    hi_ok = number < 1 if upper_open else number <= 1
    if not (lo_ok and hi_ok):
        lo = "0 <=" if allow_zero else "0 <"
        hi = "< 1" if upper_open else "<= 1"
        raise ConfigError(f"{name} must satisfy {lo} {name.rsplit('.', 1)[-1]} {hi}, got {value!r}")
    return number


@dataclass(frozen=True)
class DemonstratorParams:
    """What every demonstrator shares: its speed, its hand's noise, and what it perceives.

    ``speed`` is the preferred speed as a fraction of the robot's ``v_pref``; command noise is Gaussian with
    standard deviation ``noise_std`` (m/s, per velocity component), an AR(1) process with coefficient
    ``noise_corr`` (0 = white; near 1 = slow drift) scaled to keep that deviation. ``perception`` is ``humans``
    (ground-truth people, with their radii) or ``people`` (the tracker's detections, taken as discs of
    ``assumed_radius``). When the episode info carries a static map, the demonstrator heads for a point
    ``route_lookahead`` metres ahead on the shortest way to the goal around the obstacles (:class:`Route`)
    instead of straight at the goal (0 = always straight at the goal). An operator who has not got
    ``STUCK_PROGRESS`` metres nearer the goal (along the route, if any) in ``patience`` seconds gets impatient
    for the next ``patience`` seconds: margins and shyness are dropped to squeeze past (0 = never impatient).
    """

    speed: float = 1.0
    noise_std: float = 0.0
    noise_corr: float = 0.0
    perception: str = "humans"
    assumed_radius: float = 0.3
    route_lookahead: float = 2.0
    patience: float = 0.0

    def __post_init__(self) -> None:
        _check_fraction("demonstrator.speed", self.speed, allow_zero=False)
        check_positive("demonstrator.noise_std", self.noise_std, allow_zero=True)
        _check_fraction("demonstrator.noise_corr", self.noise_corr, upper_open=True)
        check_in("demonstrator.perception", self.perception, PERCEPTIONS)
        check_positive("demonstrator.assumed_radius", self.assumed_radius)
        check_positive("demonstrator.route_lookahead", self.route_lookahead, allow_zero=True)
        check_positive("demonstrator.patience", self.patience, allow_zero=True)


@dataclass(frozen=True)
class ORCADemoParams(DemonstratorParams):
    """ORCA (RVO2, CrowdNav's parameters otherwise) with a safety margin, a time horizon and timid habits.

    Timidity: with ``slow_gap`` > 0 the top speed is scaled by ``(gap - stop_gap) / (slow_gap - stop_gap)``
    (clipped to [0, 1]) for the nearest person ahead (on the goal's side of the robot), where ``gap`` is the
    boundary-to-boundary distance; it never drops below ``creep`` for a person who is not approaching. While
    anyone is within ``slow_gap``, each step starts a hesitation of ``hesitate_time`` seconds (crawling at the
    ``dodge`` speed) with probability ``hesitate_prob``. Slowing caps ORCA's top speed (never below the fraction
    ``dodge``), so that a robot standing (nearly) still still steps aside; and when someone approaching comes
    closer than ``stop_gap`` anyway, the robot flinches out of their way at ORCA's full speed rather than being
    walked into.

    Within ``approach_dist`` of the goal the safety margin shrinks linearly to zero at the goal, as an operator
    squeezes past someone standing beside the goal (with the full margin ORCA could never reach a goal next to
    a person who stands still).
    """

    safety_space: float = 0.1
    approach_dist: float = 1.5
    time_horizon: float = 5.0
    time_horizon_obst: float = 2.0
    neighbor_dist: float = 10.0
    slow_gap: float = 0.0
    stop_gap: float = 0.0
    creep: float = 0.3
    dodge: float = 0.15
    hesitate_prob: float = 0.0
    hesitate_time: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("demonstrator.safety_space", self.safety_space, allow_zero=True)
        check_positive("demonstrator.approach_dist", self.approach_dist, allow_zero=True)
        check_positive("demonstrator.time_horizon", self.time_horizon)
        check_positive("demonstrator.time_horizon_obst", self.time_horizon_obst)
        check_positive("demonstrator.neighbor_dist", self.neighbor_dist)
        check_positive("demonstrator.slow_gap", self.slow_gap, allow_zero=True)
        check_positive("demonstrator.stop_gap", self.stop_gap, allow_zero=True)
        if self.slow_gap > 0 and self.stop_gap >= self.slow_gap:
            raise ConfigError(f"demonstrator.stop_gap ({self.stop_gap!r}) must be below demonstrator.slow_gap "
                              f"({self.slow_gap!r})")
        _check_fraction("demonstrator.creep", self.creep)
        _check_fraction("demonstrator.dodge", self.dodge)
        _check_fraction("demonstrator.hesitate_prob", self.hesitate_prob)
        check_positive("demonstrator.hesitate_time", self.hesitate_time, allow_zero=True)


@dataclass(frozen=True)
class ReactiveParams(DemonstratorParams):
    """Straight at the goal; swerves (or brakes) only when a collision is less than ``react_time`` seconds away.

    The candidate velocities are the goal direction turned by up to ``max_turn`` degrees (in ``turn_step``
    steps, the smallest turn first), at full and half speed, then standing still; the first whose predicted
    clearance over ``react_time`` (people at constant velocity) exceeds ``margin`` is taken.
    """

    react_time: float = 0.5
    margin: float = 0.0
    max_turn: float = 90.0
    turn_step: float = 15.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("demonstrator.react_time", self.react_time)
        check_positive("demonstrator.margin", self.margin, allow_zero=True)
        check_positive("demonstrator.max_turn", self.max_turn, allow_zero=True)
        if self.max_turn > 180:
            raise ConfigError(f"demonstrator.max_turn must be at most 180 degrees, got {self.max_turn!r}")
        check_positive("demonstrator.turn_step", self.turn_step)


@dataclass(frozen=True)
class SocialForceDemoParams(DemonstratorParams):
    """A social-force robot: ``(v0 e - v) / relaxation_time`` toward the goal plus repulsion from people.

    Each person within ``interaction_range`` pushes with ``strength * exp((r - d) / range_b)`` along the line
    from them (``d`` the centre distance, ``r`` the radii's sum) at their position ``lookahead`` seconds ahead,
    weighted by ``anisotropy + (1 - anisotropy) (1 + cos phi) / 2`` (``phi``: the angle between the robot's
    heading of travel and the person), plus a sideways share ``side_bias`` of it that turns the robot to its
    right of a person ahead (so that head-on meetings resolve). Known static obstacles push with
    ``obstacle_strength * exp((r_robot - d) / obstacle_range)``. Integrated in sub-steps of ``substep`` seconds.
    With ``emergency_time`` > 0 the result is checked as ``reckless`` checks its course: a velocity that would
    touch someone (or something) within that many seconds is swerved from at the last moment.
    Within ``approach_dist`` of the goal the people's push fades linearly to ``approach_floor`` of itself at the
    goal, so that someone standing beside the goal does not keep the robot off it forever.
    """

    relaxation_time: float = 0.5
    strength: float = 2.0
    range_b: float = 0.5
    interaction_range: float = 4.0
    anisotropy: float = 0.3
    lookahead: float = 0.0
    side_bias: float = 0.3
    obstacle_strength: float = 5.0
    obstacle_range: float = 0.2
    substep: float = 0.05
    approach_dist: float = 1.5
    approach_floor: float = 0.2
    emergency_time: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_fraction("demonstrator.approach_floor", self.approach_floor)
        check_positive("demonstrator.emergency_time", self.emergency_time, allow_zero=True)
        check_positive("demonstrator.approach_dist", self.approach_dist, allow_zero=True)
        for name in ("relaxation_time", "range_b", "interaction_range", "obstacle_range", "substep"):
            check_positive(f"demonstrator.{name}", getattr(self, name))
        for name in ("strength", "lookahead", "side_bias", "obstacle_strength"):
            check_positive(f"demonstrator.{name}", getattr(self, name), allow_zero=True)
        _check_fraction("demonstrator.anisotropy", self.anisotropy)


def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value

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
        from scipy.sparse import coo_matrix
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
        free = self.free.reshape(self.shape)
        rows, cols, weights = [], [], []
        index = np.arange(nx * ny).reshape(self.shape)
        for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
            xa, xb = slice(0, nx - dx), slice(dx, nx)
            ya, yb = (slice(0, ny - dy), slice(dy, ny)) if dy >= 0 else (slice(-dy, ny), slice(0, ny + dy))
            ok = free[xa, ya] & free[xb, yb]
            if dx and dy:  # no corner cutting
                ok &= free[xb, ya] & free[xa, yb]
            rows.append(index[xa, ya][ok])
            cols.append(index[xb, yb][ok])
            weights.append(np.full(int(ok.sum()), resolution * math.hypot(dx, dy)))
        r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
        graph = coo_matrix((np.concatenate([w, w]), (np.concatenate([r, c]), np.concatenate([c, r]))),
                           shape=(nx * ny, nx * ny)).tocsr()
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


class Demonstrator:
    """Base of the scripted demonstrators: episode seeding, command noise, speed cap and kinematics.

    Subclasses implement :meth:`desired_velocity` (world frame, m/s) from the observation.
    """

    kind = "demonstrator"

    def __init__(self, params: DemonstratorParams, seed: int = 0, name: str | None = None) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ConfigError(f"demonstrator.seed must be a non-negative integer, got {seed!r}")
        self.params = params
        self.seed = int(seed)
        self.name = name or self.kind
        self.info: EpisodeInfo | None = None
        self.rng = np.random.default_rng((self.seed, 0, 0))
        self._episodes = 0
        self._episode_seed: int | None = None
        self._noise = np.zeros(2)

    # --- episode control ----------------------------------------------------------------------------
    def set_episode_seed(self, episode_seed: int) -> None:
        """Fix the random stream of the next episode (the next :meth:`reset`) to ``(seed, episode_seed)``."""
        if isinstance(episode_seed, bool) or not isinstance(episode_seed, int | np.integer) or episode_seed < 0:
            raise ConfigError(f"episode_seed must be a non-negative integer, got {episode_seed!r}")
        self._episode_seed = int(episode_seed)

    def reset(self, info: EpisodeInfo) -> None:
        self.info = info
        if self._episode_seed is not None:
            self.rng = np.random.default_rng((self.seed, 1, self._episode_seed))
            self._episode_seed = None
        else:
            self.rng = np.random.default_rng((self.seed, 0, self._episodes))
        self._episodes += 1
        self._noise = np.zeros(2)
        self._route: Route | None = None
        self._progress: list[float] = []
        self._impatient_steps = 0
        self.reset_state()

    def reset_state(self) -> None:
        """Clear per-episode state (subclasses)."""

    def describe(self) -> dict:
        """The demonstrator's name, kind, seed and parameters, as stored in an episode's meta record."""
        params = {k: _jsonable(v) for k, v in dataclasses.asdict(self.params).items()}
        return {"name": self.name, "kind": self.kind, "seed": self.seed, "params": params}

    # --- perception -----------------------------------------------------------------------------------
    def perceived(self, observation: Observation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The people as this demonstrator perceives them: positions (N, 2), velocities (N, 2), radii (N,)."""
        if self.params.perception == "people":
            people = observation.people
            return (np.asarray(people.positions, float).reshape(-1, 2),
                    np.asarray(people.velocities, float).reshape(-1, 2),
                    np.full(len(people), self.params.assumed_radius))
        humans = observation.humans
        return (np.asarray(humans.positions, float).reshape(-1, 2),
                np.asarray(humans.velocities, float).reshape(-1, 2), np.asarray(humans.radii, float))

    @property
    def time_step(self) -> float:
        return self.info.time_step if self.info is not None else 0.25

    @property
    def static_map(self):
        return self.info.static_map if self.info is not None else None

    @property
    def impatient(self) -> bool:
        """Whether the operator is squeezing past after being stuck (see ``DemonstratorParams.patience``)."""
        return self._impatient_steps > 0

    def _update_patience(self, robot) -> None:
        p = self.params
        if p.patience <= 0:
            return
        if self._impatient_steps > 0:
            self._impatient_steps -= 1
        window = max(1, int(round(p.patience / self.time_step)))
        if self._route is not None:
            remaining = self._route.distance_to_goal(robot.position)
        else:
            remaining = float(np.hypot(*(robot.goal - robot.position)))
        self._progress.append(remaining)
        if len(self._progress) > window:
            self._progress.pop(0)
            if not self._progress[0] - remaining >= STUCK_PROGRESS and self._impatient_steps == 0:
                self._impatient_steps = window
                self._progress = []

    def route_margin(self) -> float:
        """Extra clearance (m) the demonstrator wants from obstacles along its route (subclasses)."""
        return 0.0

    def _make_route(self, obstacles, robot) -> Route:
        margin = self.route_margin()
        route = Route(obstacles, robot.position, robot.goal, robot.radius + margin)
        if margin > 0:
            start = route._nearest_free(np.asarray(robot.position, float))
            if start is None or not np.isfinite(route.distance[start]):
                route = Route(obstacles, robot.position, robot.goal, robot.radius)  # squeeze through after all
        return route

    def target(self, robot) -> np.ndarray:
        """The point to head for now: the goal, or with a known static map the next point of the way around.

        A route point nearer than 1 m is pushed out to 1 m along its direction, so that planners which slow
        down near what they head for (ORCA prefers ``goal - position`` within 1 m) do not crawl around corners.
        """
        obstacles = self.static_map
        lookahead = self.params.route_lookahead
        if obstacles is None or not len(obstacles) or lookahead <= 0:
            return np.asarray(robot.goal, float)
        if self._route is None:
            self._route = self._make_route(obstacles, robot)
        point = self._route.target(robot.position, lookahead)
        if point is self._route.goal:
            return np.asarray(robot.goal, float)
        delta = point - robot.position
        dist = float(np.hypot(*delta))
        return robot.position + delta / dist * 1.0 if 1e-9 < dist < 1.0 else point

    # --- acting ---------------------------------------------------------------------------------------
    def desired_velocity(self, observation: Observation) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def act(self, observation: Observation) -> Command:
        if self.info is None:
            raise RuntimeError(f"{type(self).__name__}.act called before reset")
        robot = observation.robot
        self._update_patience(robot)
        velocity = np.asarray(self.desired_velocity(observation), dtype=float).reshape(2)
        p = self.params
        if p.noise_std > 0:
            innovation = self.rng.normal(0.0, p.noise_std, 2) * math.sqrt(1.0 - p.noise_corr**2)
            self._noise = p.noise_corr * self._noise + innovation
            velocity = velocity + self._noise
        speed = float(np.hypot(*velocity))
        if speed > robot.v_pref:
            velocity = velocity * (robot.v_pref / speed)
        if not np.all(np.isfinite(velocity)):  # never hand the world a NaN: stand still instead
            velocity = np.zeros(2)
        if robot.kinematics == "holonomic":
            return ActionXY(float(velocity[0]), float(velocity[1]))
        return velocity_to_unicycle(velocity, robot.heading, self.time_step)


def goal_velocity(robot, speed: float, time_step: float, target: np.ndarray | None = None) -> np.ndarray:
    """Straight at ``target`` (default the goal) at ``speed``, slowing so as to stop on it within one step."""
    target = robot.goal if target is None else target
    delta = np.asarray(target, float) - np.asarray(robot.position, float)
    dist = float(np.hypot(*delta))
    if dist < 1e-9:
        return np.zeros(2)
    return delta / dist * min(speed, dist / time_step)


class ORCADemonstrator(Demonstrator):
    """ORCA toward the goal with a demonstrator's margin, horizon, speed and (optionally) timid habits."""

    kind = "orca"
    params: ORCADemoParams

    def reset_state(self) -> None:
        self.planner: ORCAPlanner | None = None
        self._pause_steps = 0
        self._margin = self.params.safety_space

    def _set_margin(self, robot, radii: np.ndarray) -> None:
        p = self.params
        if p.safety_space <= 0 or (p.approach_dist <= 0 and p.patience <= 0):
            return
        dist = float(np.hypot(*(robot.goal - robot.position)))
        near = min(1.0, dist / p.approach_dist) if p.approach_dist > 0 else 1.0
        margin = 0.0 if self.impatient else p.safety_space * near
        if abs(margin - self._margin) < 1e-9:
            return
        self._margin = margin
        sim = self.planner.sim
        sim.set_agent_radius(0, robot.radius + 0.01 + margin)
        for i, r in enumerate(radii):
            sim.set_agent_radius(i + 1, float(r) + 0.01 + margin)

    def route_margin(self) -> float:
        return self.params.safety_space  # ORCA pads the robot by its margin against obstacles too

    def _orca_params(self) -> ORCAParams:
        p = self.params
        return ORCAParams(neighbor_dist=p.neighbor_dist, time_horizon=p.time_horizon,
                          time_horizon_obst=p.time_horizon_obst, safety_space=p.safety_space)

    def desired_velocity(self, observation: Observation) -> np.ndarray:
        robot = observation.robot
        positions, velocities, radii = self.perceived(observation)
        p = self.params
        if self.planner is None or self.planner.n_others != len(radii):
            self.planner = ORCAPlanner(self.time_step, self._orca_params(), robot.radius, p.speed * robot.v_pref,
                                       radii, self.static_map)
            self._margin = p.safety_space
        self._set_margin(robot, radii)
        if p.slow_gap > 0 and len(radii) and not self.impatient:
            # Slowing down is done within ORCA (a smaller top speed), so that a slow robot still dodges.
            factor = max(self._timid_factor(robot, positions, velocities, radii), p.dodge)
            self.planner.sim.set_agent_max_speed(0, p.speed * robot.v_pref * factor)
        elif p.slow_gap > 0:
            self.planner.sim.set_agent_max_speed(0, p.speed * robot.v_pref)
        target = self.target(robot)
        vx, vy = self.planner.velocity(tuple(robot.position.tolist()), tuple(robot.velocity.tolist()),
                                       tuple(target.tolist()), positions.tolist(), velocities.tolist())
        return np.array([vx, vy])

    def _timid_factor(self, robot, positions, velocities, radii) -> float:
        p = self.params
        if self._pause_steps > 0:
            self._pause_steps -= 1
            return 0.0
        rel = positions - robot.position
        dist = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
        gap = dist - radii - robot.radius
        if gap.min() < p.slow_gap and p.hesitate_prob > 0 and self.rng.random() < p.hesitate_prob:
            self._pause_steps = max(int(round(p.hesitate_time / self.time_step)) - 1, 0)
            return 0.0
        ahead = rel @ (robot.goal - robot.position) > 0  # between the robot and its goal, roughly
        if not ahead.any():
            return 1.0
        closing = -np.sum(rel * (velocities - robot.velocity), axis=1) / dist > 0.05
        if np.any(closing & (gap < p.stop_gap)):
            return 1.0  # someone keeps coming closer: get out of their way (ORCA at full speed)
        factor = np.clip((gap - p.stop_gap) / (p.slow_gap - p.stop_gap), 0.0, 1.0)
        factor = np.where(closing, factor, np.maximum(factor, p.creep))
        return float(factor[ahead].min())


def turn_angles(max_turn: float, turn_step: float) -> np.ndarray:
    """0, +-step, +-2 step, ... up to ``max_turn`` (degrees), as radians, the smallest turn first."""
    turns = [0.0]
    k = 1
    while k * turn_step <= max_turn + 1e-9:
        turns += [k * turn_step, -k * turn_step]
        k += 1
    return np.radians(turns)


def predicted_clearance(robot, positions, velocities, radii, velocity: np.ndarray, horizon: float,
                        obstacles=None) -> float:
    """Smallest gap over ``horizon`` s if the robot keeps ``velocity`` and the people theirs (and obstacles)."""
    best = math.inf
    if len(radii):
        rel = positions - robot.position
        rel_vel = velocities - velocity
        a = np.sum(rel_vel * rel_vel, axis=1)
        t = np.where(a > 1e-12, -np.sum(rel * rel_vel, axis=1) / np.maximum(a, 1e-12), 0.0)
        t = np.clip(t, 0.0, horizon)
        closest = rel + rel_vel * t[:, None]
        best = float((np.linalg.norm(closest, axis=1) - radii - robot.radius).min())
    if obstacles is not None and len(obstacles):
        end = robot.position + velocity * horizon
        best = min(best, obstacles.swept_disc_clearance(robot.position, end, robot.radius))
    return best


def last_moment_swerve(robot, preferred: np.ndarray, positions, velocities, radii, *, horizon: float,
                       margin: float, turns: np.ndarray, obstacles=None) -> np.ndarray:
    """``preferred`` if it stays clear by ``margin`` for ``horizon`` s; else the smallest turn of it (at full,
    then half speed) that does, else the candidate (standing still included) with the largest clearance."""
    clear = predicted_clearance(robot, positions, velocities, radii, preferred, horizon, obstacles)
    if clear > margin:
        return preferred
    speed = float(np.hypot(*preferred))
    if speed < 1e-9:
        return preferred
    base = math.atan2(preferred[1], preferred[0])
    best, best_clearance = preferred, clear
    stand = predicted_clearance(robot, positions, velocities, radii, np.zeros(2), horizon, obstacles)
    if stand > best_clearance:
        best, best_clearance = np.zeros(2), stand
    for fraction in (1.0, 0.5):
        for turn in turns:
            velocity = fraction * speed * np.array([math.cos(base + turn), math.sin(base + turn)])
            clearance = predicted_clearance(robot, positions, velocities, radii, velocity, horizon, obstacles)
            if clearance > margin:
                return velocity
            if clearance > best_clearance:
                best, best_clearance = velocity, clearance
    return best


class ReactiveDemonstrator(Demonstrator):
    """Straight to the goal at full speed, avoiding only an imminent collision at the last moment."""

    kind = "reactive"
    params: ReactiveParams

    def reset_state(self) -> None:
        self._turns = turn_angles(self.params.max_turn, self.params.turn_step)

    def desired_velocity(self, observation: Observation) -> np.ndarray:
        robot = observation.robot
        p = self.params
        straight = goal_velocity(robot, p.speed * robot.v_pref, self.time_step, self.target(robot))
        positions, velocities, radii = self.perceived(observation)
        return last_moment_swerve(robot, straight, positions, velocities, radii, horizon=p.react_time,
                                  margin=p.margin, turns=self._turns, obstacles=self.static_map)


class SocialForceDemonstrator(Demonstrator):
    """A social-force robot: pulled to its goal, pushed away from the people (and known obstacles)."""

    kind = "social_force"
    params: SocialForceDemoParams

    def desired_velocity(self, observation: Observation) -> np.ndarray:
        robot = observation.robot
        p = self.params
        dt = self.time_step
        positions, velocities, radii = self.perceived(observation)
        n_sub = max(1, int(math.ceil(dt / p.substep - 1e-9)))
        h = dt / n_sub
        pos = np.asarray(robot.position, float).copy()
        vel = np.asarray(robot.velocity, float).copy()
        goal = self.target(robot)
        final = bool(np.array_equal(goal, robot.goal))  # heading for the goal itself, not a route point
        v0 = p.speed * robot.v_pref
        people = positions + velocities * p.lookahead
        for k in range(n_sub):
            delta = goal - pos
            dist = float(np.hypot(*delta))
            # Desired velocity: toward the goal, arriving at rest (speed limited by the remaining distance).
            desired = delta / dist * min(v0, dist / max(dt, p.relaxation_time)) if dist > 1e-9 else np.zeros(2)
            force = (desired - vel) / p.relaxation_time
            if len(radii):
                push = self._people_force(pos, vel, desired, people + velocities * (k * h), radii, robot.radius)
                if self.impatient:
                    push *= p.approach_floor
                elif final and p.approach_dist > 0 and dist < p.approach_dist:
                    push *= p.approach_floor + (1 - p.approach_floor) * dist / p.approach_dist
                force += push
            obstacles = self.static_map
            if obstacles is not None and len(obstacles) and p.obstacle_strength > 0:
                nearest, d = obstacles.nearest_points(pos[None])
                away = pos - nearest[0]
                norm = float(np.hypot(*away))
                if norm > 1e-9:
                    force += p.obstacle_strength * math.exp((robot.radius - float(d[0])) / p.obstacle_range) \
                        * away / norm
            vel = vel + force * h
            speed = float(np.hypot(*vel))
            if speed > robot.v_pref:
                vel *= robot.v_pref / speed
            pos = pos + vel * h
        if p.emergency_time > 0:
            vel = last_moment_swerve(robot, vel, positions, velocities, radii, horizon=p.emergency_time, margin=0.0,
                                     turns=_SWERVE_TURNS, obstacles=self.static_map)
        return vel

    def _people_force(self, pos, vel, desired, people, radii, robot_radius) -> np.ndarray:
        p = self.params
        rel = pos - people  # from each person to the robot
        d = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
        near = d < p.interaction_range
        if not near.any():
            return np.zeros(2)
        rel, d, radii = rel[near], d[near], radii[near]
        n = rel / d[:, None]
        travel = vel if np.hypot(*vel) > 1e-3 else desired
        tnorm = float(np.hypot(*travel))
        e = travel / tnorm if tnorm > 1e-9 else np.zeros(2)
        cos_phi = -(n @ e)
        weight = p.anisotropy + (1 - p.anisotropy) * (1 + cos_phi) / 2
        magnitude = p.strength * np.exp((radii + robot_radius - d) / p.range_b) * weight
        right = np.array([e[1], -e[0]])  # the robot's right-hand side
        side = p.side_bias * np.maximum(cos_phi, 0.0)
        return np.sum(magnitude[:, None] * (n + side[:, None] * right[None]), axis=0)


# --- presets -----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Preset:
    """A named demonstrator: its class, default parameters and a one-line description."""

    name: str
    cls: type
    params: DemonstratorParams
    description: str

    def __call__(self, seed: int = 0, **overrides) -> Demonstrator:
        params = self.params
        if overrides:
            known = sorted(f.name for f in dataclasses.fields(params))
            unknown = sorted(set(overrides) - set(known))
            if unknown:
                raise ConfigError(f"unknown demonstrator parameter(s) {unknown} for {self.name!r}; known: {known}")
            params = dataclasses.replace(params, **overrides)
        return self.cls(params, seed=seed, name=self.name)


def _presets() -> dict[str, Preset]:
    presets = [
        Preset("careful", ORCADemonstrator, ORCADemoParams(safety_space=0.3, speed=0.8, noise_std=0.02, patience=6.0),
               "ORCA, 0.3 m safety margin, 80% speed, a steady hand"),
        Preset("normal", ORCADemonstrator, ORCADemoParams(safety_space=0.1, noise_std=0.05, patience=5.0),
               "ORCA, 0.1 m safety margin, full speed"),
        Preset("timid", ORCADemonstrator,
               ORCADemoParams(safety_space=0.35, speed=0.7, noise_std=0.03, slow_gap=1.2, stop_gap=0.4, creep=0.3,
                              hesitate_prob=0.05, hesitate_time=0.75, patience=8.0),
               "ORCA, big margin, 70% speed, slows near people, stops for approaching ones, hesitates"),
        Preset("hurried", ORCADemonstrator,
               ORCADemoParams(safety_space=0.01, time_horizon=0.5, time_horizon_obst=1.0, noise_std=0.05),
               "ORCA with a 0.5 s horizon and a 1 cm margin: near-straight at full speed, cutting close"),
        Preset("reckless", ReactiveDemonstrator, ReactiveParams(react_time=0.5, noise_std=0.03),
               "straight at the goal at full speed, swerving only from a collision < 0.5 s away"),
        Preset("sf_polite", SocialForceDemonstrator,
               SocialForceDemoParams(speed=0.9, relaxation_time=0.8, strength=3.0, range_b=0.7,
                                     interaction_range=5.0, anisotropy=0.4, lookahead=1.0, side_bias=0.4,
                                     noise_std=0.03, emergency_time=0.5),
               "social force: strong long-range repulsion from people, anticipating their motion"),
        Preset("sf_pushy", SocialForceDemonstrator,
               SocialForceDemoParams(speed=1.0, relaxation_time=0.3, strength=1.0, range_b=0.2,
                                     interaction_range=2.0, anisotropy=0.2, lookahead=0.0, side_bias=0.2,
                                     noise_std=0.03, emergency_time=0.5),
               "social force: weak short-range repulsion, strong pull to the goal"),
        Preset("noisy", ORCADemonstrator, ORCADemoParams(safety_space=0.15, noise_std=0.25, noise_corr=0.5),
               "ORCA (0.15 m margin) behind a shaky joystick: strong correlated command noise"),
    ]
    return {p.name: p for p in presets}


DEMONSTRATORS: dict[str, Callable[..., Demonstrator]] = _presets()


def make_demonstrator(name: str, seed: int = 0, **overrides) -> Demonstrator:
    """The demonstrator ``name`` (see :data:`DEMONSTRATORS`) with noise ``seed`` and parameter ``overrides``."""
    check_in("demonstrator", name, DEMONSTRATORS)
    return DEMONSTRATORS[name](seed, **overrides)


def describe_demonstrators() -> dict[str, str]:
    """Each demonstrator's one-line description."""
    return {name: getattr(factory, "description", (factory.__doc__ or "").strip().splitlines()[0])
            for name, factory in DEMONSTRATORS.items()}


__all__ = [
    "DEMONSTRATORS",
    "Demonstrator",
    "DemonstratorParams",
    "ORCADemoParams",
    "ORCADemonstrator",
    "Preset",
    "ROUTE_CLEARANCE",
    "ROUTE_RESOLUTION",
    "ReactiveDemonstrator",
    "ReactiveParams",
    "Route",
    "STUCK_PROGRESS",
    "SocialForceDemoParams",
    "SocialForceDemonstrator",
    "describe_demonstrators",
    "goal_velocity",
    "last_moment_swerve",
    "make_demonstrator",
    "predicted_clearance",
    "turn_angles",
]
