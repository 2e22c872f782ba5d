"""The last check on every command: no motion into an imminent collision with a person or an obstacle.

Each candidate command is simulated for ``horizon`` (3) seconds against the people (moving at their tracked
velocities), and for ``static_horizon`` seconds against the LiDAR returns (static: the robot can always stop
before them, so only the near future matters, with ``static_margin``). A candidate is admissible when its
smallest gap stays above ``margin``.
The planner's command is kept if admissible; otherwise the admissible candidate closest to it is taken; if none is
admissible, the candidate that keeps the largest gap, when it beats standing still (escaping someone who walks at
the robot); otherwise the robot stops (brakes as hard as it can).

Holonomic candidates: the command turned by up to ``max_turn`` and/or slowed by ``scales``, and with ``escape``
every such turn at full speed ``v_pref``; each is a straight line at constant velocity.
Unicycle candidates: ``speed_steps`` x ``turn_rate_steps`` commands (v, w) spanning what the robot can reach in one
step from its current (v, w) under the robot's speed, turn-rate and acceleration limits (``robot_config``); each is
rolled out as the command for one step, then (``rollout``) the same arc ("arc"), or straightening out at the
largest angular deceleration ("straighten"), or whichever of the two keeps the larger gap ("best"). Against the
LiDAR returns a unicycle keeps its command for ``static_horizon`` and then brakes as hard as it can: that path
must clear them. Standing still, for a unicycle, is braking as hard as the limits allow.
``SafetyConfig(enabled=False)`` switches the check off, for ablations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from solonav.sim.robot import ActionVW, ActionXY, RobotConfig
from solonav.sim.sensors import valid_returns
from solonav.utils.validation import ConfigError, check_in, check_positive

ROLLOUTS = ("arc", "straighten", "best")


@dataclass(frozen=True)
class SafetyConfig:
    enabled: bool = True
    horizon: float = 3.0  # s of look-ahead against people (1.5 before; see docs/planning.md)
    margin: float = 0.2
    samples: int = 24  # one every 0.125 s
    scales: tuple[float, ...] = (1.0, 0.6, 0.3)
    max_turn: float = np.pi
    turn_steps: int = 12
    uncertainty: float = 0.0  # m/s: each person's disc grows by this much per second of look-ahead
    static_horizon: float = 0.5  # static obstacles: the robot can always stop, so look only this far ahead
    static_margin: float = 0.05
    escape: bool = True  # holonomic: also try every turn at full speed (v_pref), e.g. to outrun someone behind
    # Holonomic: the planner's own command is kept unless its gap falls below the margin within this many s
    # (None: the whole horizon); the candidates replacing it are still judged over the whole horizon.
    trigger: float | None = None
    # Unicycle only (the holonomic search ignores these; chosen on validation and unseen training cases,
    # docs/planning.md):
    unicycle_horizon: float = 4.0  # s of look-ahead against people: a unicycle needs longer to get out of the way
    unicycle_samples: int = 32  # one every 0.125 s
    unicycle_speed_steps: int = 5  # forward speeds tried across the range reachable in one step
    unicycle_turn_rate_steps: int = 9  # turn rates tried across the range reachable in one step
    unicycle_rollout: str = "arc"  # after the first step: "arc", "straighten" or "best" (module docstring)
    unicycle_follow: bool = True  # closest to the holonomic search's velocity (else to the command's)
    unicycle_buffer: float = 0.3  # an adjusted command's gap short of margin + buffer costs ...
    unicycle_buffer_weight: float = 2.0  # ... this many m/s of closeness per m
    unicycle_uncertainty: float = 0.0  # each person's disc grows by this times their speed, per second

    def __post_init__(self) -> None:
        check_positive("safety.horizon", self.horizon)
        check_positive("safety.margin", self.margin, allow_zero=True)
        if self.trigger is not None:
            check_positive("safety.trigger", self.trigger)
            if self.trigger > self.horizon:
                raise ConfigError(f"safety.trigger must be at most safety.horizon ({self.horizon}), got "
                                  f"{self.trigger!r}")
        check_positive("safety.unicycle_horizon", self.unicycle_horizon)
        check_in("safety.unicycle_rollout", self.unicycle_rollout, ROLLOUTS)
        for name in ("unicycle_buffer", "unicycle_buffer_weight", "unicycle_uncertainty"):
            check_positive(f"safety.{name}", getattr(self, name), allow_zero=True)
        for name in ("unicycle_samples", "unicycle_speed_steps", "unicycle_turn_rate_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 2:
                raise ConfigError(f"safety.{name} must be an integer >= 2, got {value!r}")


@dataclass
class SafetyReport:
    command: ActionXY | ActionVW
    reason: str  # "clear", "adjusted", "stop", "off"
    gap: float  # the predicted smallest gap of the chosen command (m)


@dataclass(frozen=True)
class _Surroundings:
    """What the candidates are checked against: people (positions, velocities, radius) and static LiDAR points."""

    people: np.ndarray
    velocities: np.ndarray
    radius: float
    points: np.ndarray


def path_gaps(robot: np.ndarray, times: np.ndarray, radius: float, people: np.ndarray,
              people_velocities: np.ndarray, people_radius: float, points: np.ndarray,
              uncertainty: float = 0.0) -> np.ndarray:
    """Smallest gap (m) along each candidate's robot positions (C, K, 2) at ``times`` (K,) -> (C,).

    People move at their velocities and their discs grow by ``uncertainty`` m per second (they may turn): one
    figure for all, or one per person (N,).
    """
    gaps = np.full(len(robot), np.inf)
    if len(people):
        future = people[None] + people_velocities[None] * times[:, None, None]  # (K, N, 2)
        d = np.sqrt(((robot[:, :, None] - future[None]) ** 2).sum(-1)) - people_radius - radius
        d = d - uncertainty * times[None, :, None]
        gaps = np.minimum(gaps, d.min(axis=(1, 2)))
    if len(points):
        d = np.sqrt(((robot[:, :, None] - points[None, None]) ** 2).sum(-1)) - radius
        gaps = np.minimum(gaps, d.min(axis=(1, 2)))
    return gaps


def min_gaps(position: np.ndarray, velocities: np.ndarray, radius: float, people: np.ndarray,
             people_velocities: np.ndarray, people_radius: float, points: np.ndarray, horizon: float,
             samples: int, uncertainty: float = 0.0) -> np.ndarray:
    """Smallest gap (m) over (0, horizon] for each candidate robot velocity (C, 2) -> (C,) (straight lines)."""
    times = np.linspace(horizon / samples, horizon, samples)
    robot = position + velocities[:, None, :] * times[None, :, None]  # (C, K, 2)
    return path_gaps(robot, times, radius, people, people_velocities, people_radius, points, uncertainty)


def _slowed(limit: float, after: np.ndarray) -> np.ndarray:
    """How much a speed has dropped ``after`` s of the largest deceleration ``limit`` (inf: all of it at once)."""
    if math.isfinite(limit):
        return limit * after
    return np.where(after > 0, np.inf, 0.0)


def unicycle_paths(position: np.ndarray, heading: float, v: np.ndarray, w: np.ndarray, dt: float,
                   times: np.ndarray, then: str, robot_config: RobotConfig, hold: float | None = None) -> np.ndarray:
    """Robot positions (C, K, 2) at ``times`` (K,) for commands (v, w) (C,) held for ``hold`` s (default ``dt``).

    Afterwards ``then`` is "arc" (the same v, w), "straighten" (w decays to 0 at the largest angular deceleration)
    or "brake" (v and w both decay to 0 at the largest decelerations). During the first step the heading is
    ``heading + w dt`` and the robot moves along it, as the simulator applies a command (solonav.sim.robot).
    """
    hold = dt if hold is None else hold
    steps = np.diff(np.concatenate([[0.0], times]))  # (K,)
    after = np.maximum(times - hold, 0.0)[None, :]  # (1, K) time since the command's hold ended
    w_k = np.repeat(w[:, None], len(times), 1)
    v_k = np.repeat(v[:, None], len(times), 1)
    if then in ("straighten", "brake"):
        w_k = np.sign(w_k) * np.maximum(np.abs(w_k) - _slowed(robot_config.max_angular_accel, after), 0.0)
    if then == "brake":
        v_k = np.sign(v_k) * np.maximum(np.abs(v_k) - _slowed(robot_config.max_linear_accel, after), 0.0)
    first = times <= dt + 1e-9  # the samples of the first step turn by w dt at once, as the simulator does
    turn = np.where(first[None], 0.0, w_k * steps[None])
    headings = heading + w[:, None] * dt + np.cumsum(turn, axis=1)  # (C, K)
    moves = (v_k * steps[None])[..., None] * np.stack([np.cos(headings), np.sin(headings)], -1)
    return position + np.cumsum(moves, axis=1)


def reachable_commands(robot, robot_config: RobotConfig, dt: float, config: SafetyConfig) -> tuple[np.ndarray, ...]:
    """The (v, w) ranges a unicycle can command for the next step: ((v_lo, v_hi), (w_lo, w_hi)).

    From the robot's current (v, w) within its speed, turn-rate and acceleration limits; an unlimited turn rate is
    taken as ``max_turn`` per step.
    """
    v_min = -robot_config.v_pref if robot_config.allow_reverse else 0.0
    w_max = min(robot_config.max_angular_speed, config.max_turn / dt)
    dv, dw = robot_config.max_linear_accel * dt, robot_config.max_angular_accel * dt
    v_lo, v_hi = max(v_min, robot.v - dv), min(robot_config.v_pref, robot.v + dv)
    w_lo, w_hi = max(-w_max, robot.w - dw), min(w_max, robot.w + dw)
    return np.array([min(v_lo, v_hi), v_hi]), np.array([min(w_lo, w_hi), w_hi])


def _static_points(observation, people: np.ndarray, people_radius: float) -> np.ndarray:
    robot, scan = observation.robot, observation.scan
    ok = valid_returns(scan.ranges, scan.range_min, scan.range_max) & (scan.ranges < 3.0)  # REP 117 returns
    angles = scan.angles[ok] + robot.heading
    points = robot.position + scan.ranges[ok][:, None] * np.stack([np.cos(angles), np.sin(angles)], 1)
    if len(points) and len(people):  # returns on tracked people are handled through their (moving) tracks
        on_person = (np.linalg.norm(points[:, None] - people[None], axis=-1) < people_radius + 0.1).any(axis=1)
        points = points[~on_person]
    return points


def _pick(gaps: np.ndarray, cost: np.ndarray, margin: float) -> int | None:
    """The candidate to take when the command (index 0) is not admissible; the last entry is standing still."""
    admissible = gaps[:-1] >= margin
    if admissible.any():
        return int(np.flatnonzero(admissible)[np.argmin(cost[admissible])])
    if gaps[:-1].max() > gaps[-1] + 1e-9:
        return int(np.argmax(gaps[:-1]))
    return None


def _holonomic(command: ActionXY, robot, around: _Surroundings, config: SafetyConfig) -> SafetyReport:
    desired = np.array([command.vx, command.vy])
    turns = np.linspace(-config.max_turn, config.max_turn, 2 * config.turn_steps + 1)
    turns = turns[np.argsort(np.abs(turns), kind="stable")]
    c, s = np.cos(turns), np.sin(turns)
    rotated = np.stack([c * desired[0] - s * desired[1], s * desired[0] + c * desired[1]], -1)  # (T, 2)
    scales = np.asarray(config.scales)
    candidates = (rotated[None] * scales[:, None, None]).reshape(-1, 2)
    if config.escape:
        speed = float(np.hypot(*desired))
        base = desired / speed if speed > 1e-6 else np.array([np.cos(robot.heading), np.sin(robot.heading)])
        fast = robot.v_pref * np.stack([c * base[0] - s * base[1], s * base[0] + c * base[1]], -1)
        candidates = np.concatenate([candidates, fast])
    everything = np.concatenate([candidates, np.zeros((1, 2))])
    gaps = min_gaps(robot.position, everything, robot.radius, around.people, around.velocities, around.radius,
                    np.zeros((0, 2)), config.horizon, config.samples, config.uncertainty)
    if len(around.points):
        # Static returns count against the people's margin only as much as their own, shorter look-ahead allows.
        static = min_gaps(robot.position, everything, robot.radius, np.zeros((0, 2)), np.zeros((0, 2)),
                          around.radius, around.points, config.static_horizon, max(2, config.samples // 3))
        gaps = np.minimum(gaps, static - config.static_margin + config.margin)
    own = gaps[0]
    if config.trigger is not None and config.trigger < config.horizon:
        samples = max(1, round(config.samples * config.trigger / config.horizon))
        own = min_gaps(robot.position, desired[None], robot.radius, around.people, around.velocities,
                       around.radius, np.zeros((0, 2)), config.trigger, samples, config.uncertainty)[0]
        if len(around.points):
            own = min(own, static[0] - config.static_margin + config.margin)
    if own >= config.margin:
        return SafetyReport(command, "clear", float(own))
    best = _pick(gaps, np.linalg.norm(candidates - desired, axis=1), config.margin)
    if best is None:
        return SafetyReport(ActionXY(0.0, 0.0), "stop", float(gaps[-1]))
    return SafetyReport(ActionXY(float(candidates[best, 0]), float(candidates[best, 1])), "adjusted",
                        float(gaps[best]))


def _unicycle_gaps(robot, v: np.ndarray, w: np.ndarray, brake: int, around: _Surroundings, dt: float,
                   config: SafetyConfig, limits: RobotConfig) -> np.ndarray:
    """Each candidate's smallest gap (C,), its static gap counted as in the holonomic case; ``brake`` marks the
    candidate rolled out as braking to a stop (standing still, for a unicycle)."""
    nothing = np.zeros((0, 2))
    horizon, samples = config.unicycle_horizon, config.unicycle_samples
    times = np.linspace(horizon / samples, horizon, samples)
    modes = ("arc", "straighten") if config.unicycle_rollout == "best" else (config.unicycle_rollout,)
    speeds = np.hypot(around.velocities[:, 0], around.velocities[:, 1])
    uncertainty = config.uncertainty + config.unicycle_uncertainty * speeds  # (N,)
    gaps = np.full(len(v), -np.inf)
    for mode in modes:
        paths = unicycle_paths(robot.position, robot.heading, v, w, dt, times, mode, limits)
        paths[brake] = unicycle_paths(robot.position, robot.heading, v[brake:brake + 1], w[brake:brake + 1], dt,
                                      times, "brake", limits)[0]
        gaps = np.maximum(gaps, path_gaps(paths, times, robot.radius, around.people, around.velocities,
                                          around.radius, nothing, uncertainty))
    if len(around.points):
        stop_time = limits.v_pref / limits.max_linear_accel if math.isfinite(limits.max_linear_accel) else 0.0
        spacing = config.static_horizon / max(2, config.samples // 3)
        count = max(2, int(math.ceil((config.static_horizon + stop_time) / spacing - 1e-9)))
        times = spacing * np.arange(1, count + 1)
        paths = unicycle_paths(robot.position, robot.heading, v, w, dt, times, "brake", limits,
                               hold=config.static_horizon)
        paths[brake] = unicycle_paths(robot.position, robot.heading, v[brake:brake + 1], w[brake:brake + 1], dt,
                                      times, "brake", limits, hold=dt)[0]
        static = path_gaps(paths, times, robot.radius, nothing, nothing, around.radius, around.points)
        gaps = np.minimum(gaps, static - config.static_margin + config.margin)
    return gaps


def _closeness(command: ActionVW, v: np.ndarray, w: np.ndarray, robot, around: _Surroundings, dt: float,
               config: SafetyConfig) -> np.ndarray:
    """How far each candidate (v, w) is from what is wanted: its velocity after one step against the holonomic
    search's choice from here (``unicycle_follow``; ties, e.g. among turns on the spot, go to the heading nearest
    that choice's direction, so a robot that cannot drive on turns toward free space), or against the command's."""
    headings = robot.heading + w * dt
    velocity = v[:, None] * np.stack([np.cos(headings), np.sin(headings)], -1)
    if not config.unicycle_follow:
        return np.linalg.norm(velocity - velocity[0], axis=1) + 1e-3 * np.abs(w - w[0])
    heading = robot.heading + command.w * dt
    ahead = replace(config, horizon=config.unicycle_horizon, samples=config.unicycle_samples)  # the unicycle's look
    wanted = _holonomic(ActionXY(command.v * math.cos(heading), command.v * math.sin(heading)), robot, around,
                        ahead).command
    cost = np.linalg.norm(velocity - np.asarray(wanted), axis=1)
    if math.hypot(*wanted) > 1e-9:
        turn = (headings - math.atan2(wanted[1], wanted[0]) + math.pi) % (2 * math.pi) - math.pi
        cost = cost + 1e-3 * np.abs(turn)
    return cost


def _unicycle(command: ActionVW, robot, around: _Surroundings, dt: float, config: SafetyConfig,
              limits: RobotConfig) -> SafetyReport:
    (v_lo, v_hi), (w_lo, w_hi) = reachable_commands(robot, limits, dt, config)
    own = (min(max(command.v, v_lo), v_hi), min(max(command.w, w_lo), w_hi))  # the command as it will be executed
    grid_v, grid_w = np.meshgrid(np.linspace(v_lo, v_hi, config.unicycle_speed_steps),
                                 np.linspace(w_lo, w_hi, config.unicycle_turn_rate_steps), indexing="ij")
    v = np.concatenate([[own[0]], grid_v.ravel(), [v_lo]])
    w = np.concatenate([[own[1]], grid_w.ravel(), [own[1]]])
    gaps = _unicycle_gaps(robot, v, w, len(v) - 1, around, dt, config, limits)
    if gaps[0] >= config.margin:
        return SafetyReport(command, "clear", float(gaps[0]))
    cost = _closeness(command, v, w, robot, around, dt, config)
    cost = cost + config.unicycle_buffer_weight * np.maximum(config.margin + config.unicycle_buffer - gaps, 0.0)
    best = _pick(gaps, cost[:-1], config.margin)
    if best is None:
        return SafetyReport(ActionVW(float(v_lo), float(own[1])), "stop", float(gaps[-1]))
    return SafetyReport(ActionVW(float(v[best]), float(w[best])), "adjusted", float(gaps[best]))


def safe_command(command, observation, dt: float, config: SafetyConfig | None = None,
                 people_radius: float = 0.3, robot_config: RobotConfig | None = None) -> SafetyReport:
    """The command, an admissible adjustment of it, or a stop (see the module docstring).

    ``robot_config``: the robot's limits (the episode's ``EpisodeInfo.robot``); without it a unicycle is taken to
    have none but its speed v_pref and a turn of at most ``max_turn`` per step.
    """
    config = config or SafetyConfig()
    if not config.enabled:
        return SafetyReport(command, "off", float("nan"))
    robot = observation.robot
    people = np.asarray(observation.people.positions, float).reshape(-1, 2)
    people_v = np.asarray(observation.people.velocities, float).reshape(-1, 2)
    around = _Surroundings(people, people_v, people_radius, _static_points(observation, people, people_radius))
    if isinstance(command, ActionXY):
        return _holonomic(command, robot, around, config)
    limits = robot_config or RobotConfig(radius=robot.radius, v_pref=robot.v_pref, kinematics="unicycle")
    return _unicycle(command, robot, around, dt, config, limits)
