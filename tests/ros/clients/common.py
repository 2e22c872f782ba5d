"""Shared bits of the plain rospy test clients (Debian's rospy and standard messages only; no solonav)."""

import math
import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

BEAMS = 360


class Probe:
    """Publishes scans, odometry and goals like a robot and records the planner's /cmd_vel and status."""

    def __init__(self, cmd_topic="/cmd_vel", status_topic="/solonav_planner/status"):
        rospy.init_node("plain_probe", anonymous=True, disable_signals=True)
        self.lock = threading.Lock()
        self.cmds = []  # (wall time, linear.x, linear.y, angular.z)
        self.statuses = []
        self.cmd_sub = rospy.Subscriber(cmd_topic, Twist, self._cmd, queue_size=50)
        rospy.Subscriber(status_topic, String, self._status, queue_size=50)
        self.scan_pub = rospy.Publisher("/scan", LaserScan, queue_size=1)
        self.odom_pub = rospy.Publisher("/odom", Odometry, queue_size=1)
        self.goal_pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
        deadline = time.time() + 60
        while time.time() < deadline and not (self.cmd_sub.get_num_connections()
                                               and self.scan_pub.get_num_connections()):
            time.sleep(0.1)
        if not self.cmd_sub.get_num_connections():
            raise SystemExit("no planner publishing " + cmd_topic)
        time.sleep(0.5)

    def _cmd(self, m):
        with self.lock:
            self.cmds.append((time.time(), m.linear.x, m.linear.y, m.angular.z))

    def _status(self, m):
        with self.lock:
            self.statuses.append((time.time(), m.data))

    def goal(self, x, y, frame="odom"):
        g = PoseStamped()
        g.header.frame_id = frame
        g.header.stamp = rospy.Time.now()
        g.pose.position.x, g.pose.position.y = x, y
        g.pose.orientation.w = 1.0
        self.goal_pub.publish(g)
        time.sleep(0.3)

    def scan(self, wall=None, ranges=None, angle_max=None):
        s = LaserScan()
        s.header.stamp = rospy.Time.now()
        s.header.frame_id = "base_link"
        s.angle_min, s.angle_increment = -math.pi, 2 * math.pi / BEAMS
        s.angle_max = angle_max if angle_max is not None else -math.pi + (BEAMS - 1) * s.angle_increment
        s.range_min, s.range_max = 0.05, 10.0
        if ranges is None:
            ranges = [float("inf")] * BEAMS
            if wall is not None:  # a straight wall across the way, `wall` metres ahead
                for i in range(BEAMS):
                    c = math.cos(s.angle_min + i * s.angle_increment)
                    if c > 1e-6 and wall / c < s.range_max:
                        ranges[i] = wall / c
        s.ranges = ranges
        return s

    def odom(self, stamp):
        o = Odometry()
        o.header.stamp = stamp
        o.header.frame_id = "odom"
        o.child_frame_id = "base_link"
        o.pose.pose.orientation.w = 1.0
        return o

    def drive(self, seconds, rate=10.0, **scan):
        """Publish odometry (the robot at the origin) and scans at ``rate`` for ``seconds``; return start time."""
        start = time.time()
        while time.time() - start < seconds:
            s = self.scan(**scan)
            self.odom_pub.publish(self.odom(s.header.stamp))
            self.scan_pub.publish(s)
            time.sleep(1.0 / rate)
        return start

    def odom_only(self, seconds, rate=10.0):
        start = time.time()
        while time.time() - start < seconds:
            self.odom_pub.publish(self.odom(rospy.Time.now()))
            time.sleep(1.0 / rate)
        return start

    def between(self, t0, t1):
        with self.lock:
            return [c for c in self.cmds if t0 <= c[0] <= t1]

    def states_between(self, t0, t1):
        with self.lock:
            return [s for t, s in self.statuses if t0 <= t <= t1]
