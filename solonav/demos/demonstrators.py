"""Scripted demonstrators: robot policies that drive like human operators of uneven skill and manners.

SoLo T-DIRL learns its reward from demonstrations *ranked* by how much they disturb the people around the
robot, so the demonstrations must differ widely in manners while mostly still reaching the goal. Each
demonstrator here is an honest robot policy (``name``, ``reset(info)``, ``act(observation) -> command``): it uses
only what the observation gives it (``observation.robot`` and the people, either the ground-truth
``observation.humans`` as CrowdNav's robots do or the tracker's ``observation.people``) and, where the episode
info carries one, the static map. It drives a holonomic robot with :class:`~solonav.sim.robot.ActionXY` and a
unicycle one with :class:`~solonav.sim.robot.ActionVW` (tracking its desired velocity with
:func:`~solonav.baselines.orca.velocity_to_unicycle`).

The presets (registered in :data:`solonav.demos.presets.DEMONSTRATORS`, built by
:func:`~solonav.demos.presets.make_demonstrator`; the classes in :mod:`~solonav.demos.orca_demonstrator`,
:mod:`~solonav.demos.reactive` and :mod:`~solonav.demos.social_force_demonstrator`):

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
around the obstacles (:class:`~solonav.demos.route.Route`) instead of heading straight at the goal; margins fade
near the goal so that a goal beside a standing person can be reached; the ORCA presets get impatient (drop margins
and shyness) after a few seconds without progress.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from solonav.baselines.orca import velocity_to_unicycle
from solonav.demos.route import Route
from solonav.sim.robot import ActionXY, Command
from solonav.sim.world import EpisodeInfo, Observation
from solonav.utils.validation import ConfigError, check_finite, check_in, check_positive

PERCEPTIONS = ("humans", "people")
STUCK_PROGRESS = 0.5  # m: less progress toward the goal than this within ``patience`` seconds is being stuck


def check_fraction(name: str, value: object, *, upper_open: bool = False, allow_zero: bool = True) -> float:
    """``value`` as a float in [0, 1] (``upper_open``: [0, 1); not ``allow_zero``: (0, ...]), else ConfigError."""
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
        check_fraction("demonstrator.speed", self.speed, allow_zero=False)
        check_positive("demonstrator.noise_std", self.noise_std, allow_zero=True)
        check_fraction("demonstrator.noise_corr", self.noise_corr, upper_open=True)
        check_in("demonstrator.perception", self.perception, PERCEPTIONS)
        check_positive("demonstrator.assumed_radius", self.assumed_radius)
        check_positive("demonstrator.route_lookahead", self.route_lookahead, allow_zero=True)
        check_positive("demonstrator.patience", self.patience, allow_zero=True)



def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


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
