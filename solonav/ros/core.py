"""The ROS-agnostic core of solonav's ROS nodes: message fields in, solonav types out, and back.

Nothing here imports ROS. The rospy nodes (:mod:`solonav.ros.planner_node`, :mod:`solonav.ros.sim_node`) and the
bag importer (:mod:`solonav.ros.bag`) only copy message fields into these functions and the results back into
messages, so a ROS 2 (rclpy) wrapper reuses this module unchanged: its message classes carry the same fields
(``LaserScan.ranges``, ``Odometry.pose.pose``, ``people_msgs/Person.position``), only the clock differs.

Frames: the planner plans in one *global* frame, the frame of ``/odom``'s pose (``odom``, or ``map`` behind a
localiser); goals, global plans and people must come in that frame (people may also come in the robot's base
frame). Commands go out in the robot's base frame (REP 103: x forward, y left).

Scans follow REP 117: ``+inf`` is no return within range, ``-inf`` an object too close to measure (kept, at
``range_min``, so the robot stays careful), NaN and readings outside ``[range_min, range_max]`` are invalid and
dropped (NaN in the :class:`~solonav.sim.sensors.LidarScan`, as the simulator marks a dropped beam).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from solonav.sim.robot import ActionVW, ActionXY, Command, RobotConfig
from solonav.sim.sensors import LidarScan, PeopleTracks
from solonav.sim.world import EpisodeInfo, HumanStates, RobotState

PEOPLE_RADIUS = 0.3  # m: the disc a tracked person is given (CrowdNav's human radius)
GUARD_LOOKAHEAD = 0.2  # s: the wall guard stops a slide that would bring any near return closer within this


class InputError(ValueError):
    """A message that cannot be used as it is; the node logs the message and keeps the robot still."""


# --- geometry ------------------------------------------------------------------------------------------------------
def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """The rotation about z of a quaternion (the planar robot's heading); refuses a non-finite or zero one."""
    q = np.array([x, y, z, w], dtype=float)
    if not np.all(np.isfinite(q)) or float(q @ q) < 1e-12:
        raise InputError(f"orientation quaternion must be finite and non-zero, got {tuple(q.tolist())}")
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def rotate(vectors: np.ndarray, angle: float) -> np.ndarray:
    """Rotate (..., 2) vectors by ``angle`` (rad, counter-clockwise)."""
    c, s = math.cos(angle), math.sin(angle)
    v = np.asarray(vectors, dtype=float)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


@dataclass(frozen=True)
class LaserMount:
    """Where the laser sits on the robot: its offset (m) and yaw (rad) in the base frame."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f"laser mount {name} must be finite, got {getattr(self, name)!r}")

    @property
    def is_identity(self) -> bool:
        return self.x == 0.0 and self.y == 0.0 and self.yaw == 0.0


# --- LaserScan ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ScanReport:
    """A converted scan and what was wrong with it (counts of readings REP 117 calls invalid)."""

    scan: LidarScan
    nan: int = 0
    too_close: int = 0
    out_of_range: int = 0

    def warnings(self) -> list[str]:
        notes = []
        if self.nan:
            notes.append(f"{self.nan} NaN ranges dropped")
        if self.out_of_range:
            notes.append(f"{self.out_of_range} ranges outside [range_min, range_max] dropped")
        if self.too_close:
            notes.append(f"{self.too_close} -inf ranges (too close to measure) kept at range_min")
        return notes


def scan_from_fields(ranges, angle_min: float, angle_increment: float, range_min: float, range_max: float,
                     angle_max: float | None = None, mount: LaserMount = LaserMount()) -> ScanReport:
    """A LaserScan's fields as a :class:`LidarScan` about the robot's centre, in its base frame (REP 117)."""
    ranges = np.asarray(ranges, dtype=float).reshape(-1)
    if len(ranges) == 0:
        raise InputError("scan has no ranges")
    for name, value in (("angle_min", angle_min), ("angle_increment", angle_increment), ("range_min", range_min),
                        ("range_max", range_max)):
        if not math.isfinite(value):
            raise InputError(f"scan {name} must be finite, got {value!r}")
    if angle_increment == 0.0 and len(ranges) > 1:
        raise InputError(f"scan angle_increment is 0 with {len(ranges)} ranges")
    if not 0.0 <= range_min < range_max:
        raise InputError(f"scan range_min ({range_min}) and range_max ({range_max}) must satisfy 0 <= min < max")
    if angle_max is not None and len(ranges) > 1:
        if not math.isfinite(angle_max):
            raise InputError(f"scan angle_max must be finite, got {angle_max!r}")
        expected = int(round((angle_max - angle_min) / angle_increment)) + 1
        if abs(expected - len(ranges)) > 1:  # drivers differ by one on whether angle_max is a beam
            raise InputError(f"scan has {len(ranges)} ranges but its angles (angle_min {angle_min:.4f}, angle_max "
                             f"{angle_max:.4f}, angle_increment {angle_increment:.6f}) give {expected} beams")
    angles = angle_min + angle_increment * np.arange(len(ranges))
    usable = np.isposinf(ranges) | np.isneginf(ranges) | ((ranges >= range_min) & (ranges <= range_max))
    if not usable.any():
        raise InputError(f"none of the scan's {len(ranges)} ranges is usable (NaN or outside [range_min {range_min}, "
                         f"range_max {range_max}])")
    nan = np.isnan(ranges)
    too_close = np.isneginf(ranges)
    finite = np.isfinite(ranges)
    out = finite & ((ranges < range_min) | (ranges > range_max))
    clean = np.where(nan | out, np.nan, np.where(too_close, range_min, ranges))
    if not mount.is_identity:
        hit = np.isfinite(clean)
        with np.errstate(invalid="ignore"):  # NaN and inf beams are replaced below
            points = rotate(np.stack([clean * np.cos(angles), clean * np.sin(angles)], -1), mount.yaw)
        points = points + np.array([mount.x, mount.y])
        beam = angles + mount.yaw
        angles = np.where(hit, np.arctan2(points[:, 1], points[:, 0]), beam)
        clean = np.where(hit, np.hypot(points[:, 0], points[:, 1]), clean)
    angles = (angles + math.pi) % (2 * math.pi) - math.pi
    scan = LidarScan(clean, angles, float(range_min), float(range_max))
    return ScanReport(scan, int(nan.sum()), int(too_close.sum()), int(out.sum()))


# --- Odometry -----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Odom:
    """The robot's pose in the global frame and its velocity in its base frame (as nav_msgs/Odometry)."""

    x: float
    y: float
    yaw: float
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw", "vx", "vy", "wz"):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f"odometry {name} must be finite, got {getattr(self, name)!r}")

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y])

    @property
    def world_velocity(self) -> np.ndarray:
        return rotate(np.array([self.vx, self.vy]), self.yaw)


def odom_from_fields(position, orientation, linear, angular_z: float) -> Odom:
    """An Odometry's ``pose.pose.position`` (x, y, ...), ``orientation`` (x, y, z, w), ``twist.twist.linear`` (x, y)
    and ``angular.z`` as an :class:`Odom`."""
    return Odom(float(position[0]), float(position[1]), yaw_from_quaternion(*orientation), float(linear[0]),
                float(linear[1]), float(angular_z))


# --- People -------------------------------------------------------------------------------------------------------
class PeopleIds:
    """Stable integer ids for the people's names (people_msgs/Person.name), kept across messages."""

    def __init__(self) -> None:
        self._ids: dict[str, int] = {}

    def __call__(self, name: str) -> int:
        return self._ids.setdefault(str(name), len(self._ids))

    def __len__(self) -> int:
        return len(self._ids)


def no_people() -> PeopleTracks:
    """Nobody tracked."""
    return PeopleTracks(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2)))


def people_from_fields(names, positions, velocities, ids: PeopleIds, *, in_base_frame: bool = False,
                       odom: Odom | None = None) -> tuple[PeopleTracks, list[str]]:
    """people_msgs/People's people (names, positions (N, 2+), velocities (N, 2+)) as :class:`PeopleTracks` in the
    global frame; people with non-finite fields are left out, named in the returned notes."""
    names = [str(n) for n in names]
    if not names:
        return no_people(), []
    pos = np.asarray(positions, dtype=float).reshape(len(names), -1)[:, :2]
    vel = np.asarray(velocities, dtype=float).reshape(len(names), -1)[:, :2]
    ok = np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1)
    notes = [f"person {names[i]!r} has non-finite position or velocity {pos[i].tolist()} {vel[i].tolist()}, ignored"
             for i in np.flatnonzero(~ok)]
    pos, vel = pos[ok], vel[ok]
    kept = [n for n, keep in zip(names, ok, strict=True) if keep]
    if in_base_frame:
        if odom is None:
            raise InputError("people in the base frame need the robot's odometry first")
        pos = rotate(pos, odom.yaw) + odom.position
        vel = rotate(vel, odom.yaw) + odom.world_velocity
    track_ids = np.array([ids(n) for n in kept], dtype=np.int64)
    return PeopleTracks(track_ids, pos.reshape(-1, 2), vel.reshape(-1, 2)), notes


# --- Commands -----------------------------------------------------------------------------------------------------
def twist_from_command(command: Command, heading: float) -> tuple[float, float, float]:
    """A solonav command as a base-frame twist (vx, vy, wz): ActionXY is world-frame, ActionVW is (v, w)."""
    if isinstance(command, ActionVW):
        return float(command.v), 0.0, float(command.w)
    vx, vy = rotate(np.array([command.vx, command.vy]), -heading)
    return float(vx), float(vy), 0.0


def command_from_twist(vx: float, vy: float, wz: float, heading: float, kinematics: str) -> Command:
    """A base-frame twist as the simulator's command for a robot with ``kinematics`` at ``heading``."""
    values = (vx, vy, wz)
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"cmd_vel must be finite, got linear ({vx}, {vy}) angular {wz}")
    if kinematics == "unicycle":
        return ActionVW(float(vx), float(wz))
    wx, wy = rotate(np.array([vx, vy]), heading)
    return ActionXY(float(wx), float(wy))


def limit_speed(twist: tuple[float, float, float], max_speed: float) -> tuple[float, float, float]:
    """The twist with its linear speed capped at ``max_speed``."""
    vx, vy, wz = twist
    speed = math.hypot(vx, vy)
    if speed > max_speed > 0:
        vx, vy = vx * max_speed / speed, vy * max_speed / speed
    return vx, vy, wz


def guard_twist(twist: tuple[float, float, float], points: np.ndarray, radius: float, margin: float,
                kinematics: str) -> tuple[tuple[float, float, float], bool]:
    """The twist with no motion toward any return (base frame, (K, 2)) closer than ``radius + margin``.

    Holonomic: the velocity component toward the closest return is removed, so the robot may slide along a wall
    but not close in on it; it stops where the slide would still bring a near return closer within
    ``GUARD_LOOKAHEAD`` (a corner).
    Unicycle: no forward speed while such a return lies ahead; turning stays allowed. Returns the guarded twist
    and whether it was changed.
    """
    vx, vy, wz = twist
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    distance = np.hypot(points[:, 0], points[:, 1])
    near = points[distance < radius + margin]
    if not len(near) or (vx == 0.0 and vy == 0.0):
        return twist, False
    if kinematics == "unicycle":
        ahead = (near[:, 0] > 0.0) & (np.abs(near[:, 1]) < radius + margin)
        if vx > 0.0 and ahead.any():
            return (0.0, 0.0, wz), True
        return twist, False
    units = near / np.maximum(np.hypot(near[:, 0], near[:, 1]), 1e-9)[:, None]
    v = np.array([vx, vy])
    if not (units @ v > 1e-9).any():
        return twist, False
    nearest = points[int(np.argmin(distance))] / max(float(distance.min()), 1e-9)
    v = v - max(float(nearest @ v), 0.0) * nearest  # slide along the wall the closest return lies on
    ahead = near - v * GUARD_LOOKAHEAD  # the near returns as seen after a moment of the slide
    if np.hypot(ahead[:, 0], ahead[:, 1]).min() < distance.min() - 1e-3:  # it still closes in: a corner
        v = np.zeros(2)
    return (float(v[0]), float(v[1]), wz), True


# --- The planner's observation ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotBody:
    """The robot as the planner node knows it from its parameters."""

    kinematics: str = "holonomic"
    radius: float = 0.3
    max_speed: float = 1.0
    max_angular_speed: float = math.inf

    def config(self) -> RobotConfig:
        if self.kinematics == "unicycle":
            fetch = RobotConfig.fetch()
            return RobotConfig(radius=self.radius, v_pref=self.max_speed, kinematics="unicycle",
                               max_angular_speed=min(self.max_angular_speed, fetch.max_angular_speed))
        return RobotConfig(radius=self.radius, v_pref=self.max_speed, kinematics=self.kinematics,
                           max_angular_speed=self.max_angular_speed)


@dataclass
class SensedObservation:
    """What the planner senses through ROS, shaped as the simulator's Observation (what ``policy.act`` reads)."""

    time: float
    robot: RobotState
    scan: LidarScan
    people: PeopleTracks
    step_index: int = 0

    @property
    def humans(self) -> HumanStates:
        n = len(self.people)
        return HumanStates(self.people.ids, self.people.positions, self.people.velocities, np.full(n, PEOPLE_RADIUS))


def observation(time: float, odom: Odom, goal: np.ndarray, scan: LidarScan, people: PeopleTracks, body: RobotBody,
                step_index: int = 0) -> SensedObservation:
    """The planner's observation from the latest inputs: scan angles relative to the robot, people world-frame."""
    robot = RobotState(odom.position, odom.world_velocity, float(odom.yaw), np.asarray(goal, dtype=float),
                       body.radius, body.max_speed, body.kinematics, float(odom.vx), float(odom.wz))
    return SensedObservation(float(time), robot, scan, people, step_index)


# --- Outputs for RViz ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GridMessage:
    """An OccupancyGrid's content: ``data`` (height x width, row-major, 0-100), its cell size and origin pose."""

    data: np.ndarray
    width: int
    height: int
    resolution: float
    origin_x: float
    origin_y: float
    origin_yaw: float


def reward_grid(reward: np.ndarray, resolution: float, pose) -> GridMessage:
    """The local reward (H, W) as an OccupancyGrid: the grid's forward direction is the map's x axis, and 0 is the
    highest reward, 100 the lowest (so RViz's costmap colours read as cost).

    solonav's cell (i, j) has its centre at local (x, y) = ((H - 1 - i) res, (W // 2 - j) res); the OccupancyGrid
    cell (row h, column w) at ((w + 0.5) res, (h + 0.5) res) from its origin, so w = H - 1 - i and h = W - 1 - j.
    """
    reward = np.asarray(reward, dtype=float)
    rows, cols = reward.shape
    finite = np.isfinite(reward)
    lo, hi = (float(reward[finite].min()), float(reward[finite].max())) if finite.any() else (0.0, 0.0)
    span = hi - lo if hi > lo else 1.0
    cost = np.where(finite, np.rint(100.0 * (hi - reward) / span), 100).astype(np.int8)
    data = cost[::-1, ::-1].T  # (W, H): rows along the local y axis, columns along x
    corner = pose.to_world(np.array([-0.5 * resolution, (cols // 2 - (cols - 1) - 0.5) * resolution]))
    return GridMessage(np.ascontiguousarray(data), rows, cols, float(resolution), float(corner[0]), float(corner[1]),
                       float(pose.yaw))


@dataclass
class Status:
    """The planner's state, published on ``~status`` as one JSON line."""

    state: str  # idle | moving | goal_reached | blocked | stale | error
    detail: str = ""
    extra: dict = field(default_factory=dict)

    def to_json(self) -> str:
        return json.dumps({"state": self.state, "detail": self.detail, **self.extra}, sort_keys=True)


def episode_info(time_step: float, body: RobotBody) -> EpisodeInfo:
    """What the planner policy is told at each new goal: its control period and body."""
    return EpisodeInfo(float(time_step), body.config())


def stamp_seconds(stamp) -> float:
    """A ROS 1 (``secs``/``nsecs``) or ROS 2 (``sec``/``nanosec``) time as float seconds."""
    if hasattr(stamp, "secs"):
        return float(stamp.secs) + 1e-9 * float(stamp.nsecs)
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


__all__ = ["GridMessage", "InputError", "LaserMount", "Odom", "PeopleIds", "RobotBody", "ScanReport",
           "SensedObservation", "Status", "command_from_twist", "episode_info", "guard_twist", "limit_speed",
           "no_people", "observation", "odom_from_fields", "people_from_fields", "quaternion_from_yaw",
           "reward_grid", "rotate", "scan_from_fields", "stamp_seconds", "twist_from_command", "yaw_from_quaternion"]
