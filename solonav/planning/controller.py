"""PID controllers that turn a local target into velocity commands within the robot's limits.

Holonomic: a PID on the world-frame position error gives the velocity (capped at v_pref). Unicycle: a PID on the
heading error gives the turn rate; the forward speed is a PID on the distance, scaled by cos(heading error) so the
robot turns before it drives (and never drives backwards unless allowed).

Either way the command is clipped to the robot's limits as the simulator applies them (solonav.sim.robot): speed,
turn rate, and, where the RobotConfig has them, the linear and angular accelerations from the robot's current
velocity (RobotState v, w, velocity) over one step; so the command the simulator executes is the one the
controller and the safety check assumed.

Default gains (documented in docs/planning.md): holonomic kp 1.5, ki 0, kd 0.1 — with the target one to two cells
ahead this saturates at v_pref in free space and brakes smoothly onto the goal; unicycle heading kp 2.5 rad/s per
rad, ki 0, kd 0.1, distance kp 1.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solonav.sim.robot import ActionVW, ActionXY, RobotConfig, clip_acceleration, clip_unicycle
from solonav.utils.validation import check_positive


@dataclass(frozen=True)
class PIDGains:
    kp: float = 1.5
    ki: float = 0.0
    kd: float = 0.1
    integral_limit: float = 1.0

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "integral_limit"):
            check_positive(f"pid.{name}", getattr(self, name), allow_zero=name != "integral_limit")


class PID:
    """A textbook PID on a vector error, with a clamped integral; ``reset`` at each episode."""

    def __init__(self, gains: PIDGains, dim: int = 2) -> None:
        self.gains = gains
        self.dim = dim
        self.reset()

    def reset(self) -> None:
        self.integral = np.zeros(self.dim)
        self.previous: np.ndarray | None = None

    def __call__(self, error: np.ndarray, dt: float) -> np.ndarray:
        error = np.asarray(error, dtype=float).reshape(self.dim)
        g = self.gains
        self.integral = np.clip(self.integral + error * dt, -g.integral_limit, g.integral_limit)
        derivative = np.zeros(self.dim) if self.previous is None else (error - self.previous) / dt
        self.previous = error
        return g.kp * error + g.ki * self.integral + g.kd * derivative


@dataclass(frozen=True)
class ControllerConfig:
    position: PIDGains = PIDGains(1.5, 0.0, 0.1)
    heading: PIDGains = PIDGains(2.5, 0.0, 0.1)


class Controller:
    """Local target -> command, for the robot's kinematics and limits."""

    def __init__(self, config: ControllerConfig | None = None) -> None:
        self.config = config or ControllerConfig()
        self.position_pid = PID(self.config.position, 2)
        self.distance_pid = PID(self.config.position, 1)
        self.heading_pid = PID(self.config.heading, 1)

    def reset(self) -> None:
        for pid in (self.position_pid, self.distance_pid, self.heading_pid):
            pid.reset()

    def command(self, robot, target: np.ndarray, robot_config: RobotConfig, dt: float):
        """The command that drives ``robot`` (a RobotState) toward ``target`` (world x, y), within its limits."""
        error = np.asarray(target, dtype=float) - robot.position
        if robot.kinematics == "holonomic":
            velocity = self.position_pid(error, dt)
            speed = float(np.hypot(*velocity))
            if speed > robot.v_pref:
                velocity *= robot.v_pref / speed
            return limit_holonomic(ActionXY(float(velocity[0]), float(velocity[1])), robot, robot_config, dt)
        distance = float(np.hypot(*error))
        heading_error = 0.0
        if distance > 1e-6:
            heading_error = (math.atan2(error[1], error[0]) - robot.heading + math.pi) % (2 * math.pi) - math.pi
        w = float(self.heading_pid(np.array([heading_error]), dt)[0])
        v = float(self.distance_pid(np.array([distance]), dt)[0]) * max(math.cos(heading_error), 0.0)
        return limit_unicycle(ActionVW(max(0.0, v), w), robot, robot_config, dt)


def limit_holonomic(command: ActionXY, robot, robot_config: RobotConfig, dt: float) -> ActionXY:
    """A holonomic command as the simulator will execute it (:func:`solonav.sim.robot.clip_acceleration`: its change
    from the robot's velocity at most max_linear_accel * dt)."""
    if not math.isfinite(robot_config.max_linear_accel):
        return command
    velocity = clip_acceleration(robot_config, np.array([command.vx, command.vy]),
                                 np.asarray(robot.velocity, dtype=float), dt)
    return ActionXY(float(velocity[0]), float(velocity[1]))


def limit_unicycle(command: ActionVW, robot, robot_config: RobotConfig, dt: float) -> ActionVW:
    """A unicycle command as the simulator will execute it (:func:`solonav.sim.robot.clip_unicycle`: speed,
    turn-rate and acceleration limits from the robot's current (v, w)), its speed also within the robot's v_pref."""
    v, w = clip_unicycle(robot_config, min(command.v, robot.v_pref), command.w, robot.v, robot.w, dt)
    return ActionVW(float(v), float(w))
