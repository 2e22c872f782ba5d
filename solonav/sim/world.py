"""The crowd world: a robot and people as discs, static obstacles, sensors, and CrowdNav's step semantics.

One :meth:`World.step` follows CrowdNav's ``CrowdSim.step``:

1. the humans' velocities for this step come from their policy, from the state at the current time (the robot
   is among the agents they avoid only when it is visible);
2. robot-human collision is checked continuously over the step: the closest distance between the discs while
   both move at their velocities (the human's current velocity, the robot's command), and likewise against
   every static obstacle;
3. the outcome, in CrowdNav's order of precedence: timeout (the clock has reached ``time_limit - 1`` s before
   the step, CrowdNav's rule), collision, success (the robot's end position within one robot radius of its
   goal), discomfort (closest human gap below ``discomfort_dist``), nothing;
4. everyone moves and the clock advances by ``time_step``.

Who is present: ``World.human_active`` (N,) says which of the scene's people are in the world now; it is all True
unless the crowd model changes it (the ETH/UCY replay of :mod:`solonav.sim.replay`, where people appear and leave
as their recorded tracks do). An absent person is left out of the observation (so of every sensor and policy),
of ``peek_human_velocities`` and of the collision and discomfort checks; the crowd model parks them far away at
rest, and the trajectory records the mask (``Trajectory.human_active``) for the metrics.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from solonav.sim.forces import SocialForceParams
from solonav.sim.geometry import point_segment_distance
from solonav.sim.humans import HUMAN_POLICIES, HumanPolicy, make_human_policy
from solonav.sim.obstacles import ObstacleSet
from solonav.sim.orca import ORCAParams
from solonav.sim.robot import (
    ActionVW,
    ActionXY,
    Command,
    RobotConfig,
    RobotMotion,
    apply_command,
    validate_command,
)
from solonav.sim.scenarios import Scene, make_scene
from solonav.sim.sensors import Lidar, LidarConfig, LidarScan, PeopleTracker, PeopleTracks, TrackerConfig
from solonav.sim.social import DISCOMFORT_DIST
from solonav.utils.validation import ConfigError, check_in, check_positive


@dataclass(frozen=True)
class HumanConfig:
    """How the people move: ``orca`` (CrowdNav) or ``social_force`` (a ``HUMAN_POLICIES`` name, whose parameters
    are the field of the same name); optionally a new goal on arrival."""

    policy: str = "orca"
    orca: ORCAParams = field(default_factory=ORCAParams)
    new_goal_on_arrival: bool = False
    social_force: SocialForceParams = field(default_factory=SocialForceParams)

    def __post_init__(self) -> None:
        check_in("humans.policy", self.policy, HUMAN_POLICIES)


@dataclass(frozen=True)
class WorldConfig:
    """Everything about the world except the scene; defaults are CrowdNav's env.config."""

    time_step: float = 0.25
    time_limit: float = 25.0
    discomfort_dist: float = DISCOMFORT_DIST
    robot: RobotConfig = field(default_factory=RobotConfig)
    humans: HumanConfig = field(default_factory=HumanConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)

    def __post_init__(self) -> None:
        check_positive("world.time_step", self.time_step)
        check_positive("world.time_limit", self.time_limit)
        check_positive("world.discomfort_dist", self.discomfort_dist, allow_zero=True)
        if self.time_limit <= 1.0:
            raise ConfigError(f"world.time_limit must exceed 1 s (CrowdNav stops at time_limit - 1), "
                              f"got {self.time_limit!r}")


class Event(enum.Enum):
    """What a step ended in."""

    NOTHING = "nothing"
    DISCOMFORT = "discomfort"
    SUCCESS = "success"
    COLLISION = "collision"
    TIMEOUT = "timeout"

    @property
    def terminal(self) -> bool:
        return self in (Event.SUCCESS, Event.COLLISION, Event.TIMEOUT)


@dataclass(frozen=True)
class RobotState:
    """The robot's own state, as its policy knows it."""

    position: np.ndarray
    velocity: np.ndarray
    heading: float
    goal: np.ndarray
    radius: float
    v_pref: float
    kinematics: str
    v: float = 0.0
    w: float = 0.0

    def check_finite(self) -> RobotState:
        """This state, if every number in it is finite; else ConfigError naming the first that is not (a NaN pose
        from a broken localisation would otherwise fail deep inside a planner's grids)."""
        for name in ("position", "velocity", "heading", "goal", "radius", "v_pref", "v", "w"):
            value = getattr(self, name)
            if not np.all(np.isfinite(np.asarray(value, dtype=float))):
                raise ConfigError(f"robot.{name} must be finite, got {value!r}")
        return self


@dataclass(frozen=True)
class HumanStates:
    """Ground-truth observable states of the people (CrowdNav's ObservableState): what an oracle robot sees."""

    ids: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)


class Observation:
    """What the robot senses at one instant. ``scan`` and ``people`` are computed on first access."""

    def __init__(self, world: World) -> None:
        self.time = world.time
        self.step_index = world.step_index
        self.robot = RobotState(world.robot_pos.copy(), world.robot_vel.copy(), world.robot_heading,
                                world.robot_goal.copy(), world.robot_config.radius, world.robot_config.v_pref,
                                world.robot_config.kinematics, world.motion.v, world.motion.w)
        self.humans = HumanStates(world.human_ids.copy(), world.human_pos.copy(), world.human_vel.copy(),
                                  world.human_radius.copy())
        if not world.human_active.all():  # absent people (a replayed crowd) are not there to be sensed
            active = world.human_active
            self.humans = HumanStates(*(getattr(self.humans, k)[active] for k in ("ids", "positions", "velocities",
                                                                                  "radii")))
        self._lidar = world.lidar
        self._tracker = world.tracker
        self._obstacles = world.obstacles
        self._seed = (world.scene.seed, world.step_index)

    @cached_property
    def scan(self) -> LidarScan:
        rng = np.random.default_rng((*self._seed, 1))
        return self._lidar.scan(self.robot.position, self.robot.heading, self.humans.positions,
                                self.humans.radii, self._obstacles, rng)

    @cached_property
    def people(self) -> PeopleTracks:
        rng = np.random.default_rng((*self._seed, 2))
        return self._tracker.track(self.robot.position, self.robot.heading, self.humans.positions,
                                   self.humans.velocities, self.humans.ids, rng)


@dataclass(frozen=True)
class EpisodeInfo:
    """What a robot policy is told when an episode starts: its body, the clock, and any known static map."""

    time_step: float
    robot: RobotConfig
    static_map: ObstacleSet | None = None


@dataclass
class StepResult:
    """The outcome of one step (Gymnasium-like: observation, event, done, info)."""

    observation: Observation
    event: Event
    done: bool
    min_gap: float  # smallest robot-human gap during the step (boundary to boundary, < 0 on contact)
    info: dict


@dataclass
class Trajectory:
    """Every agent's recorded states, one row per time (T + 1 rows for T steps)."""

    times: np.ndarray
    robot_pos: np.ndarray  # (T+1, 2)
    robot_vel: np.ndarray  # (T+1, 2)
    robot_heading: np.ndarray  # (T+1,)
    human_pos: np.ndarray  # (T+1, N, 2)
    human_vel: np.ndarray  # (T+1, N, 2)
    human_goal: np.ndarray  # (T+1, N, 2)
    commands: np.ndarray  # (T, 2) the commands as given
    min_gaps: np.ndarray  # (T,) smallest robot-human gap during each step
    events: list[Event]
    human_active: np.ndarray | None = None  # (T+1, N) who was present (None: everyone, always)


class World:
    """A crowd world built from a :class:`WorldConfig` and reset to a :class:`Scene` each episode."""

    def __init__(self, config: WorldConfig | None = None, human_policy: HumanPolicy | None = None) -> None:
        self.config = config or WorldConfig()
        self.robot_config = self.config.robot
        self.time_step = self.config.time_step
        if human_policy is None:
            humans = self.config.humans
            human_policy = make_human_policy(humans.policy, getattr(humans, humans.policy, None))
        self.human_policy = human_policy
        self.lidar = Lidar(self.config.lidar)
        self.tracker = PeopleTracker(self.config.tracker)
        self.scene: Scene | None = None

    # --- episode control ---------------------------------------------------------------------------
    def reset(self, scene: Scene) -> Observation:
        """Place everyone as ``scene`` says, at rest, and return the first observation."""
        self.scene = scene
        self.obstacles: ObstacleSet = scene.obstacles
        self.rng = np.random.default_rng(scene.seed)
        self.time = 0.0
        self.step_index = 0
        self.done = False
        self.robot_pos = scene.robot_start.astype(float).copy()
        self.robot_goal = scene.robot_goal.astype(float).copy()
        self.robot_heading = float(scene.robot_heading)
        self.robot_vel = np.zeros(2)
        self.motion = RobotMotion.at_rest(self.robot_heading)
        n = scene.n_humans
        self.human_ids = np.arange(n)
        self.human_pos = scene.human_starts.astype(float).copy()
        self.human_goal = scene.human_goals.astype(float).copy()
        self.human_vel = np.zeros((n, 2))
        self.human_radius = scene.human_radii.astype(float).copy()
        self.human_v_pref = scene.human_v_pref.astype(float).copy()
        self.human_reach_time = np.full(n, np.nan)
        self.human_active = np.ones(n, dtype=bool)
        self.human_policy.reset(self)
        self._frames: list[tuple] = []
        self._commands: list[tuple[float, float]] = []
        self._gaps: list[float] = []
        self._events: list[Event] = []
        self._record()
        return Observation(self)

    def episode_info(self, known_map: bool = False) -> EpisodeInfo:
        """The start-of-episode information for a robot policy; the static map only if it is ``known``."""
        return EpisodeInfo(self.time_step, self.robot_config, self.obstacles if known_map else None)

    def observe(self) -> Observation:
        return Observation(self)

    def peek_human_velocities(self) -> np.ndarray:
        """The velocities the humans will take over the coming step, without moving anyone, ``(N, 2)``.

        This is CrowdNav's ``query_env`` oracle (its ``onestep_lookahead``): the humans react to the robot's
        current state, so the answer is the same whatever the robot does next. A real robot cannot know it; only
        baselines that reproduce CrowdNav's setting use it.
        """
        if self.scene is None:
            raise RuntimeError("World.peek_human_velocities called before World.reset")
        if not len(self.human_pos):
            return np.zeros((0, 2))
        peek = getattr(self.human_policy, "peek_velocities", None)
        if peek is None:
            raise NotImplementedError(f"{type(self.human_policy).__name__} cannot be queried ahead of a step")
        return np.asarray(peek(self), dtype=float)[self.human_active]

    def _record(self) -> None:
        self._frames.append((self.time, self.robot_pos.copy(), self.robot_vel.copy(), self.robot_heading,
                             self.human_pos.copy(), self.human_vel.copy(), self.human_goal.copy(),
                             self.human_active.copy()))

    # --- one step ----------------------------------------------------------------------------------
    def step(self, command: Command | tuple[float, float]) -> StepResult:
        """Advance the world by one time step under the robot's ``command``."""
        if self.scene is None:
            raise RuntimeError("World.step called before World.reset")
        if self.done:
            raise RuntimeError("World.step called after the episode ended; call reset")
        cfg = self.config
        dt = self.time_step
        command = validate_command(command, self.robot_config.kinematics)
        motion = apply_command(self.robot_config, command, self.robot_heading, self.motion, dt)
        human_vel_next = self.human_policy.velocities(self) if len(self.human_pos) else np.zeros((0, 2))

        # Continuous robot-human check in the robot's frame, as CrowdNav: the relative motion over the step.
        if len(self.human_pos):
            rel = self.human_pos - self.robot_pos
            rel_end = rel + (self.human_vel - motion.velocity) * dt
            gaps = point_segment_distance(np.zeros(2), rel, rel_end) - self.human_radius - self.robot_config.radius
            gaps = np.where(self.human_active, gaps, math.inf)  # nobody collides with an absent person
            collision_idx = np.flatnonzero(gaps < 0)
            min_gap = float(gaps.min())
        else:
            min_gap, collision_idx = math.inf, np.zeros(0, int)
        human_collision = len(collision_idx) > 0
        end_pos = self.robot_pos + motion.velocity * dt
        obstacle_gap = (self.obstacles.swept_disc_clearance(self.robot_pos, end_pos, self.robot_config.radius)
                        if len(self.obstacles) else math.inf)
        reaching_goal = float(np.linalg.norm(end_pos - self.robot_goal)) < self.robot_config.radius

        info: dict = {}
        if self.time >= cfg.time_limit - 1:
            event = Event.TIMEOUT
        elif human_collision or obstacle_gap < 0:
            event = Event.COLLISION
            info["with"] = f"human {int(collision_idx[0])}" if human_collision else "obstacle"
        elif reaching_goal:
            event = Event.SUCCESS
        elif min_gap < cfg.discomfort_dist:
            event = Event.DISCOMFORT
        else:
            event = Event.NOTHING

        # Everyone moves.
        self.robot_pos = end_pos
        self.robot_vel = motion.velocity
        self.robot_heading = motion.heading
        self.motion = motion
        if len(self.human_pos):
            self.human_pos = self.human_pos + human_vel_next * dt
            self.human_vel = human_vel_next
        self.time += dt
        self.step_index += 1
        self._after_move()
        self._commands.append(tuple(command))
        self._gaps.append(min_gap)
        self._events.append(event)
        self._record()
        self.done = event.terminal
        return StepResult(Observation(self), event, self.done, min_gap, info)

    def _after_move(self) -> None:
        if not len(self.human_pos):
            return
        arrived = np.linalg.norm(self.human_pos - self.human_goal, axis=1) < self.human_radius
        first = arrived & np.isnan(self.human_reach_time)
        self.human_reach_time[first] = self.time
        region = self.scene.goal_region
        if self.config.humans.new_goal_on_arrival and region is not None:
            for i in np.flatnonzero(arrived):
                self.human_goal[i] = region.sample(self.rng, self.human_pos[i])
        update = getattr(self.human_policy, "after_step", None)
        if update is not None:
            update(self)

    # --- results -----------------------------------------------------------------------------------
    def trajectory(self) -> Trajectory:
        """The episode so far as arrays."""
        t, rp, rv, rh, hp, hv, hg, active = zip(*self._frames, strict=True)
        n = len(self.human_ids)
        active = np.array(active).reshape(len(t), n)
        return Trajectory(
            times=np.array(t), robot_pos=np.array(rp), robot_vel=np.array(rv), robot_heading=np.array(rh),
            human_pos=np.array(hp).reshape(len(t), n, 2), human_vel=np.array(hv).reshape(len(t), n, 2),
            human_goal=np.array(hg).reshape(len(t), n, 2),
            commands=np.array(self._commands, dtype=float).reshape(-1, 2),
            min_gaps=np.array(self._gaps, dtype=float), events=list(self._events),
            human_active=None if active.all() else active,
        )


def scene_time_limit(scene: Scene, config: WorldConfig) -> float:
    """CrowdNav's time limit, or for a longer crossing (the 20 m hall) enough time to cross it slowly: at least
    ``2.5 x`` the straight-line travel time at ``v_pref`` plus 5 s; a scene that sets ``extras["time_limit"]`` (the
    ETH/UCY replay, whose recorded window is that long) gets exactly that."""
    if scene.extras.get("time_limit") is not None:
        return float(scene.extras["time_limit"])
    distance = float(np.linalg.norm(np.asarray(scene.robot_goal) - np.asarray(scene.robot_start)))
    return max(config.time_limit, 2.5 * distance / config.robot.v_pref + 5.0)


def scenario_world_config(scenario: str, config: WorldConfig | None = None, *, time_limit: bool = True,
                          human_policy: str | None = None) -> WorldConfig:
    """``config`` (CrowdNav's world by default) as ``scenario`` needs it: the crowd model the scene asks for
    (``human_policy`` overrides it; social force, e.g. the hall, keeps people walking to new goals) and, with
    ``time_limit``, a time limit long enough for its crossing (:func:`scene_time_limit`). Every command and the
    Gymnasium environment build their world through this, so an episode of a scenario is the same everywhere."""
    config = config or WorldConfig()
    scene = make_scene(scenario, "test", 0)
    policy = human_policy or scene.human_policy
    if policy:
        humans = config.humans
        config = dataclasses.replace(config, humans=dataclasses.replace(
            humans, policy=policy, new_goal_on_arrival=humans.new_goal_on_arrival or policy == "social_force"))
    if time_limit:
        config = dataclasses.replace(config, time_limit=scene_time_limit(scene, config))
    return config


__all__ = ["ActionVW", "ActionXY", "EpisodeInfo", "Event", "HumanConfig", "Observation", "StepResult", "Trajectory",
           "World", "WorldConfig", "scenario_world_config", "scene_time_limit"]
