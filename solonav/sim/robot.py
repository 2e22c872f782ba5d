"""Robot commands and kinematics: holonomic (CrowdNav's default) or unicycle / differential drive.

A holonomic robot takes :class:`ActionXY` (world-frame velocity, m/s). A unicycle robot takes
:class:`ActionVW` (forward speed m/s, turn rate rad/s); as in CrowdNav's ``ActionRot`` the heading turns by
``w * dt`` first and the robot then moves ``v * dt`` along the new heading. Speeds and accelerations are clipped
to the robot's limits, as a real base does; a NaN or infinite command is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from solonav.utils.validation import ConfigError, check_in, check_positive

KINEMATICS = ("holonomic", "unicycle")


class ActionXY(NamedTuple):
    """Holonomic command: velocity in the world frame (m/s)."""

    vx: float
    vy: float


class ActionVW(NamedTuple):
    """Unicycle command: forward speed (m/s) and turn rate (rad/s, counter-clockwise positive)."""

    v: float
    w: float


Command = ActionXY | ActionVW


@dataclass(frozen=True)
class RobotConfig:
    """The robot's body and limits; speed is capped at v_pref, other limits default to none (CrowdNav)."""

    radius: float = 0.3
    v_pref: float = 1.0
    kinematics: str = "holonomic"
    visible: bool = False
    max_angular_speed: float = math.inf
    max_linear_accel: float = math.inf
    max_angular_accel: float = math.inf
    allow_reverse: bool = False

    def __post_init__(self) -> None:
        check_positive("robot.radius", self.radius)
        check_positive("robot.v_pref", self.v_pref)
        check_in("robot.kinematics", self.kinematics, KINEMATICS)
        for name in ("max_angular_speed", "max_linear_accel", "max_angular_accel"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value > 0) or math.isnan(value):
                raise ConfigError(f"robot.{name} must be > 0 (inf for no limit), got {value!r}")
        if not isinstance(self.visible, bool):
            raise ConfigError(f"robot.visible must be true or false, got {self.visible!r}")

    @staticmethod
    def fetch(visible: bool = False) -> RobotConfig:
        """A Fetch-like differential-drive base: 1.0 m/s, 1.7 rad/s, 1.0 m/s^2 and 3.0 rad/s^2."""
        return RobotConfig(radius=0.3, v_pref=1.0, kinematics="unicycle", visible=visible,
                           max_angular_speed=1.7, max_linear_accel=1.0, max_angular_accel=3.0)


def validate_command(command: object, kinematics: str) -> Command:
    """Check a command's type for the kinematics and that it is finite; return it as the right tuple."""
    expected = ActionXY if kinematics == "holonomic" else ActionVW
    if isinstance(command, ActionXY | ActionVW) and not isinstance(command, expected):
        raise ConfigError(f"a {kinematics} robot takes {expected.__name__}, got {type(command).__name__}")
    try:
        values = [float(c) for c in command]  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ConfigError(f"command must be a pair of numbers ({expected.__name__}), got {command!r}") from None
    if len(values) != 2:
        raise ConfigError(f"command must have 2 components ({expected.__name__}), got {command!r}")
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"command must be finite, got {command!r}")
    return expected(*values)


@dataclass
class RobotMotion:
    """The outcome of one command over one time step."""

    velocity: np.ndarray  # world-frame velocity during the step (2,)
    heading: float  # heading at the end of the step
    v: float  # forward speed (unicycle) or speed (holonomic)
    w: float  # turn rate during the step

    @staticmethod
    def at_rest(heading: float) -> RobotMotion:
        return RobotMotion(np.zeros(2), heading, 0.0, 0.0)


def clip_acceleration(config: RobotConfig, velocity: np.ndarray, prev_velocity: np.ndarray, dt: float) -> np.ndarray:
    """A holonomic velocity whose change from the previous step's is at most max_linear_accel * dt (if finite)."""
    if not math.isfinite(config.max_linear_accel):
        return velocity
    delta = velocity - prev_velocity
    limit = config.max_linear_accel * dt
    norm = math.hypot(delta[0], delta[1])
    return prev_velocity + delta * (limit / norm) if norm > limit else velocity


def clip_unicycle(config: RobotConfig, v: float, w: float, prev_v: float, prev_w: float,
                  dt: float) -> tuple[float, float]:
    """A unicycle's (v, w) within its speed (no reverse unless allowed) and turn-rate limits, and at most the
    acceleration limits times ``dt`` from the previous step's (v, w): what the robot executes."""
    v_min = -config.v_pref if config.allow_reverse else 0.0
    v = min(max(v, v_min), config.v_pref)
    w = min(max(w, -config.max_angular_speed), config.max_angular_speed)
    if math.isfinite(config.max_linear_accel):
        limit = config.max_linear_accel * dt
        v = min(max(v, prev_v - limit), prev_v + limit)
    if math.isfinite(config.max_angular_accel):
        limit = config.max_angular_accel * dt
        w = min(max(w, prev_w - limit), prev_w + limit)
    return v, w


def apply_command(config: RobotConfig, command: Command, heading: float, prev: RobotMotion,
                  dt: float) -> RobotMotion:
    """Clip a validated command to the robot's limits and integrate its heading over one step."""
    if isinstance(command, ActionXY):
        vel = np.array([command.vx, command.vy], dtype=float)
        speed = math.hypot(vel[0], vel[1])
        # Leave commands within float32 rounding of v_pref untouched (CrowdNav reproduction is bit-exact).
        if speed > config.v_pref * (1 + 1e-6):
            vel *= config.v_pref / speed
        vel = clip_acceleration(config, vel, prev.velocity, dt)
        speed = math.hypot(vel[0], vel[1])
        new_heading = math.atan2(vel[1], vel[0]) if speed > 1e-9 else heading
        return RobotMotion(vel, new_heading, speed, 0.0)
    v, w = clip_unicycle(config, command.v, command.w, prev.v, prev.w, dt)
    new_heading = (heading + w * dt + math.pi) % (2 * math.pi) - math.pi
    vel = np.array([v * math.cos(new_heading), v * math.sin(new_heading)])
    return RobotMotion(vel, new_heading, v, w)
