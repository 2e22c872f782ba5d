#!/usr/bin/python3
"""Bad input, one kind after another, each after a stretch of good input: prints, per kind, the commands the
planner sent while it lasted and whether it answered at all."""

import json
import math
import sys
import time

import rospy
from common import BEAMS, Probe
from people_probe import people_message  # people_msgs without solonav

probe = Probe(*sys.argv[1:])
probe.goal(4.0, 0.0)
results = {}


def stretch(name, **scan):
    probe.drive(1.0)  # good input first: the robot moves
    t0 = probe.drive(1.5, **scan)
    cmds = probe.between(t0 + 0.3, time.time())
    results[name] = {"cmds": [list(c[1:]) for c in cmds], "states": sorted(set(
        json.loads(s)["state"] for s in probe.states_between(t0 + 0.3, time.time())))}


stretch("nan_ranges", ranges=[float("nan")] * BEAMS)
stretch("empty_scan", ranges=[])
stretch("length_mismatch", ranges=[float("inf")] * (BEAMS // 2))
stretch("out_of_range", ranges=[1e6] * BEAMS)

# people with NaN fields
pub = rospy.Publisher("/people", people_message(), queue_size=1)
time.sleep(0.5)
probe.drive(1.0)
t0 = time.time()
while time.time() - t0 < 1.5:
    s = probe.scan()
    probe.odom_pub.publish(probe.odom(s.header.stamp))
    pub.publish(people_message(s.header.stamp, [("ghost", (math.nan, 1.0), (0.0, 0.0))]))
    probe.scan_pub.publish(s)
    time.sleep(0.1)
results["nan_person"] = {"cmds": [list(c[1:]) for c in probe.between(t0 + 0.3, time.time())]}
people_ok = time.time()
while time.time() - people_ok < 1.0:  # a clean people message ends the hold
    s = probe.scan()
    probe.odom_pub.publish(probe.odom(s.header.stamp))
    pub.publish(people_message(s.header.stamp, []))
    probe.scan_pub.publish(s)
    time.sleep(0.1)

# a goal in a frame the planner does not know
probe.drive(1.0)
probe.goal(4.0, 0.0, frame="elsewhere")
t0 = probe.drive(1.5)
results["unknown_frame_goal"] = {"cmds": [list(c[1:]) for c in probe.between(t0 + 0.3, time.time())]}
probe.goal(4.0, 0.0)
t0 = probe.drive(1.5)
results["recovered"] = {"cmds": [list(c[1:]) for c in probe.between(t0 + 0.5, time.time())], "states": sorted(set(
    json.loads(s)["state"] + " " + json.loads(s)["detail"] for s in probe.states_between(t0 + 0.5, time.time())))}
print(json.dumps(results))
