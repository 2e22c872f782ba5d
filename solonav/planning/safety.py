"""The last check on every command: no motion into an imminent collision with a person or an obstacle.

Each candidate command is simulated for ``horizon`` (3) seconds against the people (moving at their tracked
velocities), and for ``static_horizon`` seconds against the LiDAR returns (static: the robot can always stop
before them, so only the near future matters, with ``static_margin``). A candidate is admissible when its
smallest gap stays above ``margin``.
The planner's command is kept if admissible; otherwise, for a holonomic robot, the admissible candidate closest to
it (the command turned by up to ``max_turn`` and/or slowed by ``scales``, and with ``escape`` every such turn at
full speed ``v_pref``) is taken; if none is admissible, the
candidate that keeps the largest gap, when it beats standing still (escaping someone who walks at the robot);
otherwise the robot stops.
For a unicycle the candidates are the command slowed down. ``SafetyConfig(enabled=False)`` switches it off, for
ablations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solonav.sim.robot import ActionVW, ActionXY
from solonav.sim.sensors import valid_returns
from solonav.utils.validation import check_positive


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

    def __post_init__(self) -> None:
        check_positive("safety.horizon", self.horizon)
        check_positive("safety.margin", self.margin, allow_zero=True)


@dataclass
class SafetyReport:
    command: ActionXY | ActionVW
    reason: str  # "clear", "adjusted", "stop", "off"
    gap: float  # the predicted smallest gap of the chosen command (m)


def _velocities(command, heading: float, dt: float) -> np.ndarray:
    if isinstance(command, ActionXY):
        return np.array([command.vx, command.vy])
    new_heading = heading + command.w * dt
    return command.v * np.array([np.cos(new_heading), np.sin(new_heading)])


def min_gaps(position: np.ndarray, velocities: np.ndarray, radius: float, people: np.ndarray,
             people_velocities: np.ndarray, people_radius: float, points: np.ndarray, horizon: float,
             samples: int, uncertainty: float = 0.0) -> np.ndarray:
    """Smallest gap (m) over (0, horizon] for each candidate robot velocity (C, 2) -> (C,).

    People move at their velocities and their discs grow by ``uncertainty`` m per second (they may turn).
    """
    times = np.linspace(horizon / samples, horizon, samples)
    robot = position + velocities[:, None, :] * times[None, :, None]  # (C, K, 2)
    gaps = np.full(len(velocities), np.inf)
    if len(people):
        future = people[None] + people_velocities[None] * times[:, None, None]  # (K, N, 2)
        d = np.sqrt(((robot[:, :, None] - future[None]) ** 2).sum(-1)) - people_radius - radius
        d = d - uncertainty * times[None, :, None]
        gaps = np.minimum(gaps, d.min(axis=(1, 2)))
    if len(points):
        d = np.sqrt(((robot[:, :, None] - points[None, None]) ** 2).sum(-1)) - radius
        gaps = np.minimum(gaps, d.min(axis=(1, 2)))
    return gaps


def _static_points(observation, people: np.ndarray, people_radius: float) -> np.ndarray:
    robot, scan = observation.robot, observation.scan
    ok = valid_returns(scan.ranges, scan.range_min, scan.range_max) & (scan.ranges < 3.0)  # REP 117 returns
    angles = scan.angles[ok] + robot.heading
    points = robot.position + scan.ranges[ok][:, None] * np.stack([np.cos(angles), np.sin(angles)], 1)
    if len(points) and len(people):  # returns on tracked people are handled through their (moving) tracks
        on_person = (np.linalg.norm(points[:, None] - people[None], axis=-1) < people_radius + 0.1).any(axis=1)
        points = points[~on_person]
    return points


def safe_command(command, observation, dt: float, config: SafetyConfig | None = None,
                 people_radius: float = 0.3) -> SafetyReport:
    """The command, an admissible adjustment of it, or a stop (see the module docstring)."""
    config = config or SafetyConfig()
    if not config.enabled:
        return SafetyReport(command, "off", float("nan"))
    robot = observation.robot
    people = np.asarray(observation.people.positions, float).reshape(-1, 2)
    people_v = np.asarray(observation.people.velocities, float).reshape(-1, 2)
    points = _static_points(observation, people, people_radius)
    holonomic = isinstance(command, ActionXY)
    desired = _velocities(command, robot.heading, dt)
    if holonomic:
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
    else:
        candidates = np.stack([_velocities(ActionVW(command.v * k, command.w), robot.heading, dt)
                               for k in config.scales])
    everything = np.concatenate([candidates, np.zeros((1, 2))])
    gaps = min_gaps(robot.position, everything, robot.radius, people, people_v, people_radius, np.zeros((0, 2)),
                    config.horizon, config.samples, config.uncertainty)
    if len(points):
        # Static returns count against the people's margin only as much as their own, shorter look-ahead allows.
        static = min_gaps(robot.position, everything, robot.radius, np.zeros((0, 2)), np.zeros((0, 2)),
                          people_radius, points, config.static_horizon, max(2, config.samples // 3))
        gaps = np.minimum(gaps, static - config.static_margin + config.margin)
    still = gaps[-1]
    admissible = gaps[:-1] >= config.margin
    if admissible[0]:
        return SafetyReport(command, "clear", float(gaps[0]))
    best = None
    if admissible.any():
        cost = np.linalg.norm(candidates - desired, axis=1)
        best = int(np.flatnonzero(admissible)[np.argmin(cost[admissible])])
    elif holonomic and gaps[:-1].max() > still + 1e-9:
        best = int(np.argmax(gaps[:-1]))
    if best is not None:
        if holonomic:
            return SafetyReport(ActionXY(float(candidates[best, 0]), float(candidates[best, 1])), "adjusted",
                                float(gaps[best]))
        return SafetyReport(ActionVW(command.v * config.scales[best], command.w), "adjusted", float(gaps[best]))
    stop = ActionXY(0.0, 0.0) if holonomic else ActionVW(0.0, command.w)
    return SafetyReport(stop, "stop", float(still))
