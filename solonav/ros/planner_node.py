"""``solonav ros planner``: the SoLo local planner as a ROS 1 node (rospy around :class:`PlannerCore`).

Subscribes ``/scan`` (LaserScan), ``/odom`` (Odometry), ``/people`` (people_msgs/People),
``/move_base_simple/goal`` (PoseStamped) and ``/plan`` (Path); publishes ``/cmd_vel`` (Twist, base frame),
``~cmd_vel_stamped`` (TwistStamped: the same command stamped with the scan it was planned on), ``~reward_map``
(OccupancyGrid), ``~local_path`` (Path), ``~social_circles`` (MarkerArray) and ``~status`` (String, one JSON
object: state idle | moving | goal_reached | blocked | stale | error, and a detail).

A cycle runs when a new scan arrives with odometry stamped with it; a watchdog at ``~rate`` sends zero velocity
whenever /scan or /odom is older than ``~stale_timeout``, the model did not load or there is no goal, and
otherwise repeats the last command, so a base with a cmd_vel timeout keeps moving. Zero velocity on shutdown.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from solonav.ros.core import (
    InputError,
    LaserMount,
    PeopleIds,
    RobotBody,
    odom_from_fields,
    people_from_fields,
    reward_grid,
    scan_from_fields,
    stamp_seconds,
)
from solonav.ros.planner_core import ZERO, Decision, PlannerCore, PlannerParams
from solonav.ros.rosenv import import_rospy
from solonav.utils.validation import ConfigError

PARAMETERS = {  # name: (default, meaning), documented in the README's table
    "model": ("", "reward model file (default: the shipped SoLo T-DIRL model)"),
    "policy": ("solo", "solo (T-DIRL) or solo-dirl: which shipped model when ~model is empty"),
    "kinematics": ("holonomic", "holonomic (cmd_vel linear.x/y) or unicycle (linear.x, angular.z)"),
    "rate": (10.0, "Hz: control period and watchdog rate"),
    "stale_timeout": (0.5, "s: zero velocity when /scan or /odom is older"),
    "max_speed": (1.0, "m/s: the robot's preferred and largest speed"),
    "max_angular_speed": (1.7, "rad/s (unicycle)"),
    "robot_radius": (0.3, "m"),
    "wall_margin": (0.1, "m: no motion toward a scan return closer than robot_radius + this"),
    "goal_tolerance": (0.0, "m: goal reached within this (0: robot_radius)"),
    "global_frame": ("odom", "frame of /odom's pose; goals, plans and people must be in it"),
    "base_frame": ("base_link", "robot frame (people may also come in it)"),
    "laser_x": (0.0, "m: the laser's offset from the base, forward"),
    "laser_y": (0.0, "m: ... to the left"),
    "laser_yaw": (0.0, "rad: the laser's yaw on the base"),
    "sync_tolerance": (0.05, "s: odometry may be this much older than the scan planned on"),
    "wait_for_people": (False, "a cycle also waits for /people stamped with the scan (lock-step simulation)"),
    "learned_prediction": (False, "feed the prediction layer with the shipped trajectory predictor"),
}


def read_params(rospy) -> dict:
    """The node's private parameters with their defaults."""
    return {name: rospy.get_param(f"~{name}", default) for name, (default, _) in PARAMETERS.items()}


def planner_params(values: dict) -> PlannerParams:
    """:class:`PlannerParams` from the rosparam values (ConfigError naming a bad one)."""
    from solonav.utils.validation import check_in, check_positive

    kinematics = check_in("~kinematics", values["kinematics"], ("holonomic", "unicycle"))
    body = RobotBody(kinematics, check_positive("~robot_radius", values["robot_radius"]),
                     check_positive("~max_speed", values["max_speed"]),
                     check_positive("~max_angular_speed", values["max_angular_speed"]))
    try:
        mount = LaserMount(float(values["laser_x"]), float(values["laser_y"]), float(values["laser_yaw"]))
    except (InputError, TypeError, ValueError) as exc:
        raise ConfigError(f"~laser_x/~laser_y/~laser_yaw: {exc}") from None
    tolerance = float(values["goal_tolerance"]) or None
    return PlannerParams(body, float(values["rate"]), float(values["stale_timeout"]), float(values["wall_margin"]),
                         tolerance, float(values["sync_tolerance"]), bool(values["wait_for_people"]), mount)


def load_policy(values: dict):
    """The SoLo policy named by the parameters, or (None, the reason) when the model does not load."""
    from solonav.planning.local_planner import SoloPlanner, TrackPredictor

    name = values["policy"] if values["policy"] in ("solo", "solo-dirl") else "solo"
    model = values["model"] or None
    try:
        predictor = TrackPredictor() if values["learned_prediction"] else None
        return SoloPlanner.from_file(model, name=name, predictor=predictor), ""
    except (ConfigError, OSError, RuntimeError, KeyError, ValueError) as exc:
        return None, f"~model {model or '(shipped ' + name + ')'!r} does not load: {exc}"


class PlannerNode:
    """The rospy wiring: messages -> :class:`PlannerCore` -> messages."""

    def __init__(self, rospy, core: PlannerCore, values: dict) -> None:
        from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
        from nav_msgs.msg import OccupancyGrid, Odometry, Path
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import String
        from visualization_msgs.msg import MarkerArray

        from solonav.ros.msgs import people_msgs

        self.rospy, self.core, self.values = rospy, core, values
        self.global_frame, self.base_frame = str(values["global_frame"]), str(values["base_frame"])
        self.lock = threading.Lock()
        self.ids = PeopleIds()
        self.warned: dict[str, float] = {}
        self.cmd = rospy.Publisher("/cmd_vel", Twist, queue_size=1)
        self.cmd_stamped = rospy.Publisher("~cmd_vel_stamped", TwistStamped, queue_size=1)
        self.reward_pub = rospy.Publisher("~reward_map", OccupancyGrid, queue_size=1)
        self.path_pub = rospy.Publisher("~local_path", Path, queue_size=1)
        self.circles_pub = rospy.Publisher("~social_circles", MarkerArray, queue_size=1)
        self.status_pub = rospy.Publisher("~status", String, queue_size=10)
        self.last_status = ""
        rospy.Subscriber("/scan", LaserScan, self.on_scan, queue_size=1)
        rospy.Subscriber("/odom", Odometry, self.on_odom, queue_size=1)
        rospy.Subscriber("/people", people_msgs().People, self.on_people, queue_size=1)
        rospy.Subscriber("/move_base_simple/goal", PoseStamped, self.on_goal, queue_size=1)
        rospy.Subscriber("/plan", Path, self.on_plan, queue_size=1)
        self.timer = rospy.Timer(rospy.Duration(1.0 / core.params.rate), self.on_timer)
        rospy.on_shutdown(self.stop)

    # --- helpers ------------------------------------------------------------------------------------------------
    def now(self) -> float:
        return self.rospy.get_rostime().to_sec()

    def warn(self, key: str, text: str, error: bool = False) -> None:
        """Log ``text`` at most once every 5 s per ``key`` (bad input repeats at the sensor's rate)."""
        now = self.now()
        if now - self.warned.get(key, -math.inf) >= 5.0 or now < self.warned.get(key, 0.0):
            self.warned[key] = now
            (self.rospy.logerr if error else self.rospy.logwarn)(f"solonav planner: {text}")

    def refuse(self, source: str, reason: str) -> None:
        """Log a refused message and hold the robot still (zero now, and from the watchdog until a good one)."""
        self.warn(f"{source}:{reason[:24]}", f"{source} {reason}; zero velocity until a usable one", error=True)
        with self.lock:
            self.core.refuse(source, reason)
            held = self.core.watchdog(self.now())
        self.publish(held)

    def stamp_of(self, header) -> float:
        stamp = stamp_seconds(header.stamp)
        return stamp if stamp > 0 else self.now()

    # --- callbacks ----------------------------------------------------------------------------------------------
    def on_scan(self, msg) -> None:
        try:
            report = scan_from_fields(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max,
                                      msg.angle_max, self.core.params.mount)
        except InputError as exc:
            self.refuse("/scan", f"refused: {exc}")
            return
        for note in report.warnings():
            self.warn("scan-" + note.split()[1], f"/scan: {note}")
        with self.lock:
            self.core.set_scan(report.scan, self.stamp_of(msg.header), self.now())
            again = self.core.repeat()
        if again is not None:
            self.publish(again)
            return
        self.cycle()

    def on_odom(self, msg) -> None:
        pose, twist = msg.pose.pose, msg.twist.twist
        try:
            odom = odom_from_fields((pose.position.x, pose.position.y),
                                    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
                                     pose.orientation.w), (twist.linear.x, twist.linear.y), twist.angular.z)
        except InputError as exc:
            self.refuse("/odom", f"refused: {exc}")
            return
        if msg.header.frame_id and msg.header.frame_id.lstrip("/") != self.global_frame.lstrip("/"):
            self.warn("odom-frame", f"/odom is in frame {msg.header.frame_id!r}, not ~global_frame "
                                    f"{self.global_frame!r}; goals and plans are taken in {self.global_frame!r}")
        with self.lock:
            self.core.set_odom(odom, self.stamp_of(msg.header), self.now())
        self.cycle()

    def on_people(self, msg) -> None:
        frame = msg.header.frame_id.lstrip("/")
        in_base = frame == self.base_frame.lstrip("/")
        if frame and not in_base and frame != self.global_frame.lstrip("/"):
            self.refuse("/people", f"in unknown frame {msg.header.frame_id!r} (expected {self.global_frame!r} or "
                                   f"{self.base_frame!r})")
            return
        people = msg.people
        names = [p.name or str(i) for i, p in enumerate(people)]
        positions = [(p.position.x, p.position.y) for p in people]
        velocities = [(p.velocity.x, p.velocity.y) for p in people]
        with self.lock:
            odom = self.core.odom.value if self.core.odom is not None else None
            try:
                tracks, notes = people_from_fields(names, positions, velocities, self.ids, in_base_frame=in_base,
                                                   odom=odom)
            except InputError as exc:
                reason = f"refused: {exc}"
            else:
                reason = "; ".join(notes)
                if not reason:
                    self.core.set_people(tracks, self.stamp_of(msg.header), self.now())
        if reason:
            self.refuse("/people", reason)
            return
        self.cycle()

    def _global_point(self, header, x: float, y: float, what: str) -> np.ndarray | None:
        frame = header.frame_id.lstrip("/")
        point = np.array([x, y], dtype=float)
        if frame and frame != self.global_frame.lstrip("/"):
            self.refuse("goal", f"({what}) in unknown frame {header.frame_id!r} refused: give it in ~global_frame "
                                f"{self.global_frame!r}")
            return None
        if not np.all(np.isfinite(point)):
            self.refuse("goal", f"({what}) refused: non-finite position {point.tolist()}")
            return None
        return point

    def on_goal(self, msg) -> None:
        goal = self._global_point(msg.header, msg.pose.position.x, msg.pose.position.y, "goal")
        if goal is not None:
            with self.lock:
                self.core.set_goal(goal)
            self.acknowledge(goal)
            self.rospy.loginfo(f"solonav planner: new goal ({goal[0]:.2f}, {goal[1]:.2f}) in {self.global_frame}")

    def on_plan(self, msg) -> None:
        if not msg.poses:
            return
        points = [self._global_point(msg.header, p.pose.position.x, p.pose.position.y, "/plan") for p in msg.poses]
        if any(p is None for p in points):
            return
        with self.lock:
            self.core.set_plan(np.array(points))
        self.acknowledge(points[-1])

    def acknowledge(self, goal: np.ndarray) -> None:
        """``~status`` says which goal the planner now drives to (a lock-step simulator waits for it)."""
        from std_msgs.msg import String

        from solonav.ros.core import Status

        text = Status("goal_received", "", {"goal": [float(goal[0]), float(goal[1])]}).to_json()
        self.status_pub.publish(String(data=text))
        self.last_status = text

    def on_timer(self, _event) -> None:
        with self.lock:
            now = self.now()
            held = self.core.watchdog(now)
            last = self.core.last
        if held is not None:
            if held.status.state == "error":
                self.warn("error", held.status.detail, error=True)
            self.publish(held)
        elif last is not None:
            self.publish_twist(last.twist)

    def cycle(self) -> None:
        with self.lock:
            if not self.core.ready():
                return
            decision = self.core.plan(self.now())
        self.publish(decision)
        if decision.plan is not None:
            self.publish_visuals(decision)

    # --- outputs ------------------------------------------------------------------------------------------------
    def publish_twist(self, twist, stamp: float | None = None) -> None:
        from geometry_msgs.msg import Twist, TwistStamped

        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = twist
        self.cmd.publish(msg)
        if stamp is not None:
            stamped = TwistStamped()
            stamped.header.stamp = self.rospy.Time.from_sec(stamp)
            stamped.header.frame_id = self.base_frame
            stamped.twist = msg
            self.cmd_stamped.publish(stamped)

    def publish(self, decision: Decision) -> None:
        from std_msgs.msg import String

        self.publish_twist(decision.twist, decision.stamp)
        text = decision.status.to_json()
        if decision.stamp is not None or text != self.last_status:
            self.status_pub.publish(String(data=text))
            self.last_status = text

    def publish_visuals(self, decision: Decision) -> None:
        from solonav.ros.messages import grid_msg, local_path_msg, social_circles_msg

        step, stamp = decision.plan, self.rospy.Time.from_sec(decision.stamp)
        grid = self.core.policy.grid
        if self.reward_pub.get_num_connections():
            self.reward_pub.publish(grid_msg(reward_grid(step.reward, grid.resolution, step.inputs.pose),
                                             self.global_frame, stamp))
        if self.path_pub.get_num_connections():
            cells = np.array(step.plan.path)
            points = grid.cell_to_world(cells, step.inputs.pose)
            self.path_pub.publish(local_path_msg(points, self.global_frame, stamp))
        if self.circles_pub.get_num_connections():
            people = step.inputs.people
            radii = self.core.policy.social_distances(step.inputs)
            self.circles_pub.publish(social_circles_msg(people, radii, self.global_frame, stamp))

    def stop(self) -> None:
        """Zero velocity on shutdown."""
        try:
            self.publish_twist(ZERO)
        except Exception:  # noqa: BLE001 - shutting down: the connection may already be gone
            pass


def run(argv_node_name: str = "solonav_planner") -> int:
    """Start the node and spin until shutdown."""
    rospy = import_rospy()
    rospy.init_node(argv_node_name)
    values = read_params(rospy)
    try:
        params = planner_params(values)
    except ConfigError as exc:
        rospy.logfatal(f"solonav planner: {exc}")
        return 2
    policy, error = load_policy(values)
    if policy is None:
        rospy.logerr(f"solonav planner: {error}; publishing zero velocity")
    core = PlannerCore(policy, params, error)
    PlannerNode(rospy, core, values)
    rospy.loginfo(f"solonav planner: {'model loaded' if policy else 'no model'}, kinematics "
                  f"{params.body.kinematics}, {params.rate} Hz, global frame {values['global_frame']}")
    rospy.spin()
    return 0
