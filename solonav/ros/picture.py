"""``solonav ros picture``: what RViz would show, drawn from the published topics (for docs and headless checks).

Listens to ``/map``, ``/plan``, ``/odom``, ``/scan``, ``/people`` and the planner's ``~reward_map``,
``~local_path`` and ``~social_circles`` for at most ``--wait`` seconds (until each has arrived once after the
robot's odometry), then draws them top-down in the odometry's frame: map, global path, local path, reward map
(dark = high reward), the scan's returns, the people with their social circles, and the robot.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np

from solonav.ros.core import rotate, yaw_from_quaternion
from solonav.ros.rosenv import import_rospy
from solonav.utils.validation import ConfigError

REQUIRED = ("odom", "scan")


def _grid_image(msg):
    """An OccupancyGrid as (values (H, W) with NaN for unknown, extent corners in the world, yaw)."""
    info = msg.info
    data = np.asarray(msg.data, dtype=float).reshape(info.height, info.width)
    data[data < 0] = np.nan
    o = info.origin
    yaw = yaw_from_quaternion(o.orientation.x, o.orientation.y, o.orientation.z, o.orientation.w)
    return data, (o.position.x, o.position.y), yaw, info.resolution


def draw(messages: dict, out: str, title: str = "") -> str:
    """The picture of ``messages`` (topic key -> latest message) written to ``out``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon
    from matplotlib.transforms import Affine2D

    from solonav.utils.io import save_figure

    fig = Figure(figsize=(10, 7), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    if "map" in messages:
        data, (x0, y0), yaw, res = _grid_image(messages["map"])
        h, w = data.shape
        image = ax.imshow(np.where(np.isnan(data), 0.6, 1.0 - data / 100.0), origin="lower", cmap="gray", vmin=0,
                          vmax=1, extent=(0, w * res, 0, h * res))
        image.set_transform(Affine2D().rotate(yaw).translate(x0, y0) + ax.transData)
    if "reward" in messages:
        data, (x0, y0), yaw, res = _grid_image(messages["reward"])
        h, w = data.shape
        image = ax.imshow(data, origin="lower", cmap="viridis_r", alpha=0.75, vmin=0, vmax=100,
                          extent=(0, w * res, 0, h * res))
        image.set_transform(Affine2D().rotate(yaw).translate(x0, y0) + ax.transData)
        corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float) * res
        ax.add_patch(Polygon(rotate(corners, yaw) + [x0, y0], fill=False, ec="tab:purple", lw=1,
                             label="local grid (reward map)"))
    for key, color, label in (("plan", "orange", "global path"), ("local_path", "green", "local path")):
        if key in messages and messages[key].poses:
            pts = np.array([[p.pose.position.x, p.pose.position.y] for p in messages[key].poses])
            ax.plot(pts[:, 0], pts[:, 1], "-o" if key == "local_path" else "--", color=color, ms=3, lw=2,
                    label=label)
    odom = messages["odom"].pose.pose
    x, y = odom.position.x, odom.position.y
    heading = yaw_from_quaternion(odom.orientation.x, odom.orientation.y, odom.orientation.z, odom.orientation.w)
    scan = messages["scan"]
    ranges = np.asarray(scan.ranges, dtype=float)
    angles = scan.angle_min + scan.angle_increment * np.arange(len(ranges))
    hit = np.isfinite(ranges)
    points = rotate(np.stack([ranges[hit] * np.cos(angles[hit]), ranges[hit] * np.sin(angles[hit])], -1), heading)
    ax.scatter(points[:, 0] + x, points[:, 1] + y, s=3, color="gold", label="scan", zorder=3)
    if "circles" in messages:
        first = True
        for m in messages["circles"].markers:
            if m.action == 0 and m.type == 3:  # ADD, CYLINDER
                ax.add_patch(Circle((m.pose.position.x, m.pose.position.y), m.scale.x / 2, color="red", alpha=0.25,
                                    label="social distance" if first else None))
                first = False
    if "people" in messages:
        people = np.array([[p.position.x, p.position.y] for p in messages["people"].people]).reshape(-1, 2)
        ax.scatter(people[:, 0], people[:, 1], s=60, color="tab:blue", label="people", zorder=4)
    ax.add_patch(Circle((x, y), 0.3, color="green", zorder=5, label="robot"))
    ax.arrow(x, y, 0.5 * math.cos(heading), 0.5 * math.sin(heading), width=0.05, color="black", zorder=6)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or "solonav on ROS: topics as published")
    ax.legend(loc="upper left", fontsize=8, framealpha=0.8)
    return str(save_figure(fig, out, "--out"))


def run(args) -> int:
    """Listen for up to ``args.wait`` s, then draw."""
    from solonav.utils.io import picture_format

    picture_format(args.out, "--out")
    rospy = import_rospy()
    from nav_msgs.msg import OccupancyGrid, Odometry, Path
    from sensor_msgs.msg import LaserScan
    from visualization_msgs.msg import MarkerArray

    from solonav.ros.msgs import people_msgs

    rospy.init_node("solonav_picture", anonymous=True)
    messages: dict = {}
    lock = threading.Lock()

    def keep(key):
        def callback(msg):
            with lock:
                messages[key] = msg
        return callback

    planner = args.planner.rstrip("/")
    topics = {"map": ("/map", OccupancyGrid), "plan": ("/plan", Path), "odom": ("/odom", Odometry),
              "scan": ("/scan", LaserScan), "people": ("/people", people_msgs().People),
              "reward": (f"{planner}/reward_map", OccupancyGrid), "local_path": (f"{planner}/local_path", Path),
              "circles": (f"{planner}/social_circles", MarkerArray)}
    for key, (topic, cls) in topics.items():
        rospy.Subscriber(topic, cls, keep(key), queue_size=1)
    deadline = time.monotonic() + args.wait
    while time.monotonic() < deadline and not rospy.is_shutdown():
        with lock:
            if len(messages) == len(topics):
                break
        time.sleep(0.1)
    with lock:
        got = dict(messages)
    missing = [topics[k][0] for k in REQUIRED if k not in got]
    if missing:
        raise ConfigError(f"no message on {missing} within --wait {args.wait} s")
    out = draw(got, args.out, f"solonav on ROS: {len(got)} of {len(topics)} topics, as published")
    print(f"wrote {out} ({len(got)} of {len(topics)} topics; missing: "
          f"{sorted(topics[k][0] for k in topics if k not in got) or 'none'})")
    return 0
