"""``solonav ros map-server MAP.yaml`` and ``solonav ros global-planner``: the first two layers of the stack.

The map server publishes a ROS ``map_server`` map (YAML + image) latched on ``/map`` (OccupancyGrid) and
``/map_metadata``, as map_server does. The global planner takes ``/map``, the robot's ``/odom`` and a goal
(``/move_base_simple/goal``, PoseStamped) or several (``/goals``, PoseArray, visited in the order of least
planned travel, as ``solonav navigate`` orders them), and publishes the Voronoi path of each leg on ``/plan``
(nav_msgs/Path, latched) and its progress on ``~status`` (JSON); it moves to the next leg when the robot is within
``~goal_tolerance`` of the current goal.
"""

from __future__ import annotations

import json
import threading

import numpy as np

from solonav.ros.core import odom_from_fields
from solonav.ros.rosenv import import_rospy
from solonav.utils.validation import ConfigError


def occupancy_map_from_msg(msg):
    """A solonav OccupancyMap from a nav_msgs/OccupancyGrid (row 0 at the bottom in both)."""
    from solonav.planning.maps import OccupancyMap
    from solonav.ros.core import yaw_from_quaternion

    info = msg.info
    if info.width * info.height != len(msg.data) or not info.width or not info.height:
        raise ConfigError(f"/map: {len(msg.data)} cells do not fill {info.width} x {info.height}")
    o = info.origin
    yaw = yaw_from_quaternion(o.orientation.x, o.orientation.y, o.orientation.z, o.orientation.w)
    grid = np.asarray(msg.data, dtype=np.int16).reshape(info.height, info.width)
    return OccupancyMap(grid, float(info.resolution), (float(o.position.x), float(o.position.y), yaw))


def run_map_server(args) -> int:
    """Publish ``args.map`` latched on /map and /map_metadata until shutdown."""
    from solonav.planning.map_files import load_map

    occupancy_map = load_map(args.map)  # MapError (a ConfigError) names the file and field
    rospy = import_rospy()
    from nav_msgs.msg import MapMetaData, OccupancyGrid

    from solonav.ros.messages import map_msg

    rospy.init_node("solonav_map_server")
    msg = map_msg(occupancy_map, args.frame, rospy.Time.now())
    rospy.Publisher("/map_metadata", MapMetaData, queue_size=1, latch=True).publish(msg.info)
    rospy.Publisher("/map", OccupancyGrid, queue_size=1, latch=True).publish(msg)
    rospy.loginfo(f"solonav map server: {args.map} ({occupancy_map.width} x {occupancy_map.height} cells of "
                  f"{occupancy_map.resolution} m) on /map in frame {args.frame!r}")
    rospy.spin()
    return 0


class GlobalPlannerNode:
    """/map + /odom + goals -> /plan, one leg at a time."""

    def __init__(self, rospy, robot_radius: float, goal_tolerance: float, frame: str,
                 initial_goals: list | None = None) -> None:
        from geometry_msgs.msg import PoseArray, PoseStamped
        from nav_msgs.msg import OccupancyGrid, Odometry, Path
        from std_msgs.msg import String

        from solonav.planning.roadmap import RoadmapCache

        self.rospy, self.radius, self.tolerance, self.frame = rospy, robot_radius, goal_tolerance, frame
        self.lock = threading.Lock()
        self.planner = None
        self.roadmaps = RoadmapCache(size=2)  # a /map sent again (a new latched publisher) is not rebuilt
        self.position: np.ndarray | None = None
        self.legs: list[np.ndarray] = []
        self.leg = 0
        self.order: list[int] = []
        self.initial = [np.asarray(g, dtype=float) for g in initial_goals or []]
        self.plan_pub = rospy.Publisher("/plan", Path, queue_size=1, latch=True)
        self.status_pub = rospy.Publisher("~status", String, queue_size=10, latch=True)
        rospy.Subscriber("/map", OccupancyGrid, self.on_map, queue_size=1)
        rospy.Subscriber("/odom", Odometry, self.on_odom, queue_size=1)
        rospy.Subscriber("/move_base_simple/goal", PoseStamped, self.on_goal, queue_size=1)
        rospy.Subscriber("/goals", PoseArray, self.on_goals, queue_size=1)

    def status(self, state: str, **extra) -> None:
        from std_msgs.msg import String

        self.status_pub.publish(String(data=json.dumps({"state": state, **extra}, sort_keys=True)))

    def on_map(self, msg) -> None:
        from solonav.planning.global_planner import VoronoiPlanner

        try:
            planner = VoronoiPlanner(occupancy_map_from_msg(msg), self.radius, cache=self.roadmaps)
        except ConfigError as exc:
            self.rospy.logerr(f"solonav global planner: /map refused: {exc}")
            return
        with self.lock:
            self.planner = planner
        self.rospy.loginfo(f"solonav global planner: roadmap built on a {msg.info.width} x {msg.info.height} map")

    def on_odom(self, msg) -> None:
        p = msg.pose.pose
        try:
            odom = odom_from_fields((p.position.x, p.position.y),
                                    (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w), (0, 0), 0)
        except ValueError:
            return
        with self.lock:
            self.position = odom.position
            initial, self.initial = (self.initial, []) if self.planner is not None else ([], self.initial)
            reached = self.legs and self.leg < len(self.legs) and \
                np.hypot(*(self.legs[self.leg] - self.position)) < self.tolerance
        if initial:
            self.start(initial, order=True)
        elif reached:
            self.next_leg()

    def _frame_ok(self, header, what: str) -> bool:
        if header.frame_id and header.frame_id.lstrip("/") != self.frame.lstrip("/"):
            self.rospy.logerr(f"solonav global planner: {what} in unknown frame {header.frame_id!r} refused "
                              f"(the map's frame is {self.frame!r})")
            return False
        return True

    def on_goal(self, msg) -> None:
        if self._frame_ok(msg.header, "goal"):
            self.start([np.array([msg.pose.position.x, msg.pose.position.y])], order=False)

    def on_goals(self, msg) -> None:
        if self._frame_ok(msg.header, "/goals"):
            self.start([np.array([p.position.x, p.position.y]) for p in msg.poses], order=True)

    def start(self, goals: list[np.ndarray], order: bool) -> None:
        with self.lock:
            planner, position = self.planner, self.position
        if planner is None or position is None:
            self.rospy.logwarn("solonav global planner: goal before /map and /odom; ignored")
            self.status("error", detail="goal received before /map and /odom")
            return
        sequence = list(range(len(goals)))
        if order and len(goals) > 1:
            try:
                sequence, _ = planner.order_goals(position, goals)
            except (ConfigError, RuntimeError) as exc:
                self.rospy.logerr(f"solonav global planner: cannot order the goals: {exc}")
                self.status("error", detail=str(exc))
                return
        with self.lock:
            self.legs, self.leg, self.order = [goals[i] for i in sequence], -1, list(sequence)
        self.next_leg()

    def next_leg(self) -> None:
        from solonav.ros.messages import local_path_msg

        with self.lock:
            self.leg += 1
            if self.leg >= len(self.legs):
                self.legs = []
                done = True
            else:
                done, goal, start = False, self.legs[self.leg], self.position
        if done:
            self.status("done", order=self.order)
            return
        try:
            path = self.planner.plan(start, goal)
        except (ConfigError, RuntimeError) as exc:
            self.rospy.logerr(f"solonav global planner: no path to ({goal[0]:.2f}, {goal[1]:.2f}): {exc}")
            self.status("error", detail=str(exc), leg=self.leg)
            return
        self.plan_pub.publish(local_path_msg(path.waypoints, self.frame, self.rospy.Time.now()))
        self.status("leg", leg=self.leg, legs=len(self.legs), order=self.order, goal=goal.round(3).tolist(),
                    length=round(float(path.length), 3))


def run_global_planner(args) -> int:
    rospy = import_rospy()
    rospy.init_node("solonav_global_planner")
    radius = float(rospy.get_param("~robot_radius", args.robot_radius))
    tolerance = float(rospy.get_param("~goal_tolerance", args.goal_tolerance))
    frame = str(rospy.get_param("~frame", args.frame))
    GlobalPlannerNode(rospy, radius, tolerance, frame, list(args.goals))
    rospy.spin()
    return 0


__all__ = ["GlobalPlannerNode", "occupancy_map_from_msg", "run_global_planner", "run_map_server"]
