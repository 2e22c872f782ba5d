#!/usr/bin/python3
"""The issue's acceptance, seen by a plain rospy client: a goal 4 m ahead on a free scan, a wall 0.35 m ahead,
then /scan stops. Prints one JSON line of what /cmd_vel did."""

import json
import sys
import time

from common import Probe

probe = Probe(*sys.argv[1:])
probe.goal(4.0, 0.0)
t_free = probe.drive(2.0)
t_wall = probe.drive(2.0, wall=0.35)
t_stop = probe.odom_only(2.0)  # odometry goes on, scans stop
end = time.time()
free = probe.between(t_free + 0.5, t_wall)
wall = probe.between(t_wall + 0.15, t_stop)
after = probe.between(t_stop, end)
first_zero = next((c[0] - t_stop for c in after if c[1] == 0.0 and c[2] == 0.0 and c[3] == 0.0
                   and all(d[1:] == (0.0, 0.0, 0.0) for d in after if d[0] >= c[0])), None)
print(json.dumps({
    "free_vx": [c[1] for c in free], "free_vy": [c[2] for c in free],
    "wall_vx": [c[1] for c in wall], "wall_count": len(wall),
    "after_stop": [list(c[1:]) for c in after if c[0] > t_stop + 1.0], "zero_after_s": first_zero,
    "states": sorted(set(json.loads(s)["state"] for s in probe.states_between(t_free, end))),
}))
