#!/usr/bin/python3
"""A robot standing at a start on the map (odometry in frame map) that sends goals on /goals and prints the
global planner's first /plan and status."""

import json
import sys
import time

import rospy
from geometry_msgs.msg import Pose, PoseArray
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import String

rospy.init_node("goals_probe", anonymous=True)
start = [float(v) for v in sys.argv[1].split(",")]
goals = [[float(v) for v in g.split(",")] for g in sys.argv[2:]]
plans, statuses = [], []
rospy.Subscriber("/plan", Path, plans.append)
rospy.Subscriber("/solonav_global_planner/status", String, lambda m: statuses.append(json.loads(m.data)))
odom = rospy.Publisher("/odom", Odometry, queue_size=1)
pub = rospy.Publisher("/goals", PoseArray, queue_size=1, latch=True)
o = Odometry()
o.header.frame_id = "map"
o.pose.pose.position.x, o.pose.pose.position.y = start
o.pose.pose.orientation.w = 1.0
deadline = time.time() + 60
while time.time() < deadline and not (odom.get_num_connections() and pub.get_num_connections()):
    time.sleep(0.1)
for _ in range(20):  # the planner needs /map (latched) and a pose before the goals
    o.header.stamp = rospy.Time.now()
    odom.publish(o)
    time.sleep(0.1)
msg = PoseArray()
msg.header.frame_id = "map"
for x, y in goals:
    p = Pose()
    p.position.x, p.position.y = x, y
    p.orientation.w = 1.0
    msg.poses.append(p)
pub.publish(msg)
while time.time() < deadline and not (plans and statuses):
    o.header.stamp = rospy.Time.now()
    odom.publish(o)
    time.sleep(0.1)
if not plans:
    raise SystemExit("no /plan")
path = [[p.pose.position.x, p.pose.position.y] for p in plans[0].poses]
print(json.dumps({"frame": plans[0].header.frame_id, "first": path[0], "last": path[-1], "points": len(path),
                  "status": statuses[-1]}))
