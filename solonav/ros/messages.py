"""ROS 1 message builders: solonav values (from :mod:`solonav.ros.core`) into rospy message objects.

Import this only after :func:`solonav.ros.rosenv.import_rospy` (the message packages come with ROS).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from sensor_msgs.msg import LaserScan
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from solonav.ros.core import GridMessage, Odom, quaternion_from_yaw
from solonav.ros.msgs import people_msgs


def header(frame: str, stamp) -> Header:
    return Header(stamp=stamp, frame_id=frame)


def pose(x: float, y: float, yaw: float = 0.0) -> Pose:
    return Pose(position=Point(float(x), float(y), 0.0), orientation=Quaternion(*quaternion_from_yaw(float(yaw))))


def grid_msg(grid: GridMessage, frame: str, stamp) -> OccupancyGrid:
    """An OccupancyGrid from a :class:`GridMessage` (reward map or static map)."""
    msg = OccupancyGrid(header=header(frame, stamp))
    msg.info.map_load_time = stamp
    msg.info.resolution = grid.resolution
    msg.info.width, msg.info.height = int(grid.width), int(grid.height)
    msg.info.origin = pose(grid.origin_x, grid.origin_y, grid.origin_yaw)
    msg.data = np.asarray(grid.data, dtype=np.int8).reshape(-1).tolist()
    return msg


def map_msg(occupancy_map, frame: str, stamp) -> OccupancyGrid:
    """A solonav OccupancyMap (row 0 at the bottom, as map_server publishes) as an OccupancyGrid."""
    height, width = occupancy_map.shape
    x, y, yaw = occupancy_map.origin
    return grid_msg(GridMessage(occupancy_map.grid, width, height, occupancy_map.resolution, x, y, yaw), frame, stamp)


def local_path_msg(points: np.ndarray, frame: str, stamp) -> Path:
    """A nav_msgs/Path through world points (K, 2), each pose facing the next point (the last as the one before)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    step = np.diff(points, axis=0)
    yaws = np.arctan2(step[:, 1], step[:, 0]).tolist()
    yaws.append(yaws[-1] if yaws else 0.0)
    msg = Path(header=header(frame, stamp))
    msg.poses = [PoseStamped(header=header(frame, stamp), pose=pose(x, y, yaw))
                 for (x, y), yaw in zip(points.tolist(), yaws, strict=True)]
    return msg


def social_circles_msg(people: np.ndarray, radii: np.ndarray, frame: str, stamp,
                       namespace: str = "social") -> MarkerArray:
    """Each person's resilient social distance as a flat translucent red cylinder (after a DELETEALL)."""
    markers = [Marker(header=header(frame, stamp), ns=namespace, action=Marker.DELETEALL)]
    for k, ((x, y), r) in enumerate(zip(np.asarray(people).reshape(-1, 2).tolist(), np.asarray(radii).tolist(),
                                        strict=True)):
        m = Marker(header=header(frame, stamp), ns=namespace, id=k, type=Marker.CYLINDER, action=Marker.ADD)
        m.pose = pose(x, y)
        m.scale.x = m.scale.y = 2.0 * float(r)
        m.scale.z = 0.05
        m.color = ColorRGBA(0.9, 0.1, 0.1, 0.35)
        markers.append(m)
    return MarkerArray(markers=markers)


def scan_msg(ranges: np.ndarray, angles: np.ndarray, range_min: float, range_max: float, frame: str,
             stamp, scan_time: float = 0.0) -> LaserScan:
    """A LaserScan of evenly spaced beams (+inf: no return, NaN: dropped, as REP 117)."""
    msg = LaserScan(header=header(frame, stamp))
    msg.angle_min = float(angles[0])
    msg.angle_increment = float(angles[1] - angles[0]) if len(angles) > 1 else 0.0
    msg.angle_max = float(angles[-1])
    msg.range_min, msg.range_max = float(range_min), float(range_max)
    msg.scan_time = float(scan_time)
    msg.ranges = np.asarray(ranges, dtype=np.float32).tolist()
    return msg


def odom_msg(odom: Odom, frame: str, child: str, stamp) -> Odometry:
    msg = Odometry(header=header(frame, stamp), child_frame_id=child)
    msg.pose.pose = pose(odom.x, odom.y, odom.yaw)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = odom.vx, odom.vy, odom.wz
    return msg


def tf_msg(odom: Odom, frame: str, child: str, stamp):
    """tf2_msgs/TFMessage with the transform ``frame`` -> ``child`` of the robot's pose."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    t = TransformStamped(header=header(frame, stamp), child_frame_id=child)
    t.transform.translation.x, t.transform.translation.y = odom.x, odom.y
    t.transform.rotation = Quaternion(*quaternion_from_yaw(odom.yaw))
    return TFMessage(transforms=[t])


def people_msg(names, positions: np.ndarray, velocities: np.ndarray, frame: str, stamp):
    """people_msgs/People of tracked people (world frame), reliability 1."""
    msgs = people_msgs()
    out = msgs.People(header=header(frame, stamp))
    out.people = [msgs.Person(name=str(n), position=Point(float(p[0]), float(p[1]), 0.0),
                              velocity=Point(float(v[0]), float(v[1]), 0.0), reliability=1.0, tagnames=[], tags=[])
                  for n, p, v in zip(names, np.asarray(positions).reshape(-1, 2), np.asarray(velocities).reshape(-1, 2),
                                     strict=True)]
    return out
