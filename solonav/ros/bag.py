"""``solonav demos import-bag BAG``: a ROS 1 bag of a person driving a robot as a solonav demonstration.

Reads ``/scan``, ``/odom``, ``/people`` and ``/cmd_vel`` (and the goal on ``/move_base_simple/goal`` if present)
with ``rosbags`` (pure Python: no ROS install needed), resamples them every ``dt`` seconds (of the messages' header
stamps; the recording time for messages without one, such as Twist) and writes
one episode into a :class:`~solonav.sim.recording.DemoDataset`, which ``solonav train`` reads like any other:

- frame k at ``t0 + k dt`` takes the newest scan, odometry and people at or before it (``t0``: the first moment
  both a scan and odometry have arrived); the command of step k is the newest ``/cmd_vel`` (zero when none came
  in the last ``0.5`` s), in the simulator's convention (world-frame velocity for a holonomic robot, (v, w) for a
  unicycle);
- the goal is the last goal message, else where the robot ended;
- people are matched across messages by ``Person.name``; at frames where a person is not tracked (before they
  appear, after they leave) they are parked far outside every grid and tracker range (``PARK``), with their
  nearest tracked velocity, so they neither enter a feature map nor count as a sudden velocity change;
- scans are re-projected about the robot's centre into their own beam angles (``--laser-x/y/yaw``, REP 117).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solonav.ros.core import (
    PEOPLE_RADIUS,
    InputError,
    LaserMount,
    Odom,
    PeopleIds,
    command_from_twist,
    odom_from_fields,
    people_from_fields,
    scan_from_fields,
)
from solonav.ros.msgs import PEOPLE_MSGS, msg_text
from solonav.utils.validation import ConfigError, check_positive

PARK = 1.0e4  # m: where an untracked person waits (outside any grid or tracker range)
COMMAND_TIMEOUT = 0.5  # s: a /cmd_vel older than this means the operator let go (zero)


@dataclass(frozen=True)
class BagTopics:
    scan: str = "/scan"
    odom: str = "/odom"
    people: str = "/people"
    cmd_vel: str = "/cmd_vel"
    goal: str = "/move_base_simple/goal"


def typestore():
    """rosbags' ROS 1 Noetic types plus the standard people_msgs."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    for name in PEOPLE_MSGS:
        store.register(get_types_from_msg(msg_text(name), f"people_msgs/msg/{name}"))
    return store


def read_bag(path: str | Path, topics: BagTopics | None = None) -> dict[str, list[tuple[float, object]]]:
    """Every message of the wanted topics as (bag time s, message), per topic name."""
    from rosbags.rosbag1 import Reader

    path, topics = Path(path), topics or BagTopics()
    if not path.is_file():
        raise ConfigError(f"bag {str(path)!r} does not exist")
    store = typestore()
    wanted = {topics.scan, topics.odom, topics.people, topics.cmd_vel, topics.goal}
    out: dict[str, list[tuple[float, object]]] = {t: [] for t in wanted}
    try:
        with Reader(path) as reader:
            connections = [c for c in reader.connections if c.topic in wanted]
            for connection, stamp, raw in reader.messages(connections=connections):
                msg = store.deserialize_ros1(raw, connection.msgtype)
                out[connection.topic].append((_stamp(msg, stamp * 1e-9), msg))
    except Exception as exc:  # rosbags raises its own ReaderError / deserialisation errors
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"bag {str(path)!r} cannot be read: {type(exc).__name__}: {exc}") from None
    for messages in out.values():
        messages.sort(key=lambda item: item[0])
    for topic in (topics.scan, topics.odom):
        if not out[topic]:
            raise ConfigError(f"bag {str(path)!r} has no messages on {topic} (needed: a scan and odometry)")
    return out


def _stamp(msg, bag_time: float) -> float:
    """A message's header stamp (s), or the time the bag recorded it when it has none (Twist) or it is zero."""
    header = getattr(msg, "header", None)
    if header is None:
        return bag_time
    stamp = float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)
    return stamp if stamp > 0 else bag_time


def _latest(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the newest message at or before each time (-1 when none)."""
    return np.searchsorted(times, at, side="right") - 1


def _frame_times(path: str | Path, scans: list, odoms: list, dt: float) -> np.ndarray:
    """The frame times every ``dt`` from the first moment both a scan and odometry have arrived."""
    t0 = max(scans[0][0], odoms[0][0])
    t_end = max(scans[-1][0], odoms[-1][0])
    times = t0 + dt * np.arange(int(np.floor((t_end - t0) / dt + 1e-9)) + 1)
    if len(times) < 2:
        raise ConfigError(f"bag {str(path)!r} spans {t_end - t0:.2f} s of scans and odometry: too short for one "
                          f"step of --dt {dt}")
    return times


def _odometry(odoms: list) -> tuple[np.ndarray, list[Odom]]:
    """The odometry messages' times and their poses."""
    poses = []
    for _, msg in odoms:
        p, tw = msg.pose.pose, msg.twist.twist
        poses.append(odom_from_fields((p.position.x, p.position.y),
                                      (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w),
                                      (tw.linear.x, tw.linear.y), tw.angular.z))
    return np.array([t for t, _ in odoms]), poses


def _frame_scans(path: str | Path, scans: list, times: np.ndarray, mount: LaserMount) -> tuple[np.ndarray,
                                                                                                np.ndarray]:
    """Each frame's newest scan re-projected about the robot's centre into the first scan's beam angles:
    (ranges [T, B], angles [B])."""
    first = scans[0][1]
    beams = len(first.ranges)
    angles = first.angle_min + first.angle_increment * np.arange(beams)
    scan_times = np.array([t for t, _ in scans])
    ranges = []
    for i in _latest(scan_times, times):
        msg = scans[i][1]
        if len(msg.ranges) != beams:
            raise ConfigError(f"bag {str(path)!r}: scans change from {beams} to {len(msg.ranges)} beams")
        try:
            report = scan_from_fields(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max,
                                      msg.angle_max, mount)
        except InputError as exc:
            raise ConfigError(f"bag {str(path)!r}: scan at {scans[i][0]:.3f} s refused: {exc}") from None
        ranges.append(reproject(report.scan.ranges, report.scan.angles, angles))
    return np.array(ranges), angles


def _frame_people(people: list, times: np.ndarray, odom_times: np.ndarray,
                  poses: list[Odom]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each person's position, velocity and goal at every frame (T, N, 2), matched by name across messages;
    untracked frames parked at ``PARK`` with the nearest tracked velocity."""
    ids = PeopleIds()
    people_times = np.array([t for t, _ in people])
    tracked = []
    for t, msg in people:
        names = [p.name or str(k) for k, p in enumerate(msg.people)]
        pos = [(p.position.x, p.position.y) for p in msg.people]
        vel = [(p.velocity.x, p.velocity.y) for p in msg.people]
        in_base = msg.header.frame_id.lstrip("/") in ("base_link", "base_footprint")
        odom = poses[max(_latest(odom_times, np.array([t]))[0], 0)]
        tracked.append(people_from_fields(names, pos, vel, ids, in_base_frame=in_base, odom=odom)[0])
    n = len(ids)
    human_pos = np.full((len(times), n, 2), np.nan)
    human_vel = np.full((len(times), n, 2), np.nan)
    for k, i in enumerate(_latest(people_times, times)):
        if i >= 0 and times[k] - people_times[i] <= COMMAND_TIMEOUT:
            human_pos[k, tracked[i].ids] = tracked[i].positions
            human_vel[k, tracked[i].ids] = tracked[i].velocities
    human_goal = np.empty_like(human_pos)
    for j in range(n):
        seen = np.flatnonzero(np.isfinite(human_pos[:, j, 0]))
        if not len(seen):
            human_pos[:, j], human_vel[:, j] = PARK, 0.0
            human_goal[:, j] = PARK
            continue
        nearest = seen[np.abs(np.arange(len(times))[:, None] - seen[None]).argmin(axis=1)]
        unseen = ~np.isfinite(human_pos[:, j, 0])
        human_vel[unseen, j] = human_vel[nearest[unseen], j]
        human_pos[unseen, j] = PARK
        human_goal[:, j] = human_pos[seen[-1], j]
    return human_pos, human_vel, human_goal


def _step_commands(cmds: list, times: np.ndarray, frame_odom: list[Odom], kinematics: str) -> np.ndarray:
    """The command of each step (T - 1, 2): the newest /cmd_vel, zero when none came in ``COMMAND_TIMEOUT``."""
    cmd_times = np.array([t for t, _ in cmds])
    commands = []
    for k, i in enumerate(_latest(cmd_times, times[:-1])):
        twist = (0.0, 0.0, 0.0)
        if i >= 0 and times[k] - cmd_times[i] <= COMMAND_TIMEOUT:
            lin, ang = cmds[i][1].linear, cmds[i][1].angular
            twist = (lin.x, lin.y, ang.z)
        commands.append(tuple(command_from_twist(*twist, frame_odom[k].yaw, kinematics)))
    return np.array(commands, dtype=float).reshape(-1, 2)


def bag_episode(path: str | Path, *, dt: float = 0.25, kinematics: str = "holonomic", radius: float = 0.3,
                mount: LaserMount | None = None, topics: BagTopics | None = None, demonstrator: str = "teleop"):
    """The bag as one :class:`~solonav.sim.recording.EpisodeRecord` (see the module docstring)."""
    from solonav import __version__
    from solonav.sim.recording import EpisodeRecord

    dt = check_positive("--dt", dt)
    mount, topics = mount or LaserMount(), topics or BagTopics()
    messages = read_bag(path, topics)
    scans, odoms = messages[topics.scan], messages[topics.odom]
    times = _frame_times(path, scans, odoms, dt)
    odom_times, poses = _odometry(odoms)
    frame_odom: list[Odom] = [poses[i] for i in _latest(odom_times, times)]
    ranges, angles = _frame_scans(path, scans, times, mount)
    human_pos, human_vel, human_goal = _frame_people(messages[topics.people], times, odom_times, poses)
    commands = _step_commands(messages[topics.cmd_vel], times, frame_odom, kinematics)

    goals = messages[topics.goal]
    robot_pos = np.array([o.position for o in frame_odom])
    goal = (np.array([goals[-1][1].pose.position.x, goals[-1][1].pose.position.y]) if goals else robot_pos[-1])
    reached = float(np.hypot(*(robot_pos[-1] - goal))) < radius
    events = np.array(["nothing"] * (len(times) - 2) + ["success" if reached else "nothing"], dtype="U16")
    data = Path(path).read_bytes()
    episode_id = f"bag-{Path(path).stem}-{hashlib.sha256(data).hexdigest()[:10]}"
    range_max = float(scans[0][1].range_max)
    meta = {"episode_id": episode_id, "demonstrator": {"name": demonstrator, "source": "rosbag",
                                                       "bag": Path(path).name},
            "scenario": "rosbag", "outcome": "success" if reached else "unfinished", "solonav_version": __version__,
            "world": {"time_step": dt, "robot": {"radius": radius, "kinematics": kinematics},
                      "tracker": {"range": 8.0}, "lidar": {"range_max": range_max}}}
    return EpisodeRecord(meta, times - times[0], robot_pos, np.array([o.world_velocity for o in frame_odom]),
                         np.array([o.yaw for o in frame_odom]), goal, float(radius), human_pos, human_vel, human_goal,
                         np.full(human_pos.shape[1], PEOPLE_RADIUS), commands, events, ranges, angles, range_max)


def reproject(ranges: np.ndarray, angles: np.ndarray, beams: np.ndarray) -> np.ndarray:
    """Returns at arbitrary ``angles`` binned into the evenly spaced ``beams`` (nearest return per beam; +inf where
    none, NaN where the beam itself was invalid and no return fell in it)."""
    beams = np.asarray(beams, dtype=float)
    if len(beams) == len(angles) and np.allclose((angles - beams + np.pi) % (2 * np.pi) - np.pi, 0.0, atol=1e-9):
        return np.asarray(ranges, dtype=float)
    step = beams[1] - beams[0] if len(beams) > 1 else 2 * np.pi
    out = np.full(len(beams), np.inf)
    hit = np.isfinite(ranges)
    bins = np.rint(((angles[hit] - beams[0]) % (2 * np.pi)) / step).astype(np.int64) % len(beams)
    np.minimum.at(out, bins, ranges[hit])
    return out


def import_bag(path: str | Path, out: str | Path, *, split: str = "train", **options) -> tuple[str, object]:
    """Import ``path`` into the dataset folder ``out`` (created if needed); returns the episode id and record."""
    from solonav.sim.recording import DemoDataset

    record = bag_episode(path, **options)
    record.meta["dataset_split"] = split
    DemoDataset.open(out, create=True).add(record, split)
    return record.episode_id, record
