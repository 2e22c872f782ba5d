"""Benchmark: the ROS planner node's latency, scan in to cmd_vel out, through a real roscore at 10 Hz.

A roscore on a free port and ``solonav ros planner`` (its own process, default parameters) on the shipped 3 x 3
model and on a 31 x 31 grid of 0.1 m (an untrained reward net of that layout: the latency does not depend on the
weights). This process plays the robot: /odom, /people (20 tracked people of a crowded CrowdNav scene) and
/scan (360 beams) at 10 Hz, and times each scan's publication to the arrival of the command stamped with it
(``~cmd_vel_stamped``, published together with /cmd_vel). Reference in the same run: the same observations
through the policy's ``act`` in this process, without ROS. Target: p99 < 20 ms at 3 x 3.

    .venv/bin/python benchmarks/bench_ros.py [--scans 200] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import xmlrpc.client
from pathlib import Path

import numpy as np


def crowd_observations(count: int):
    """A crowded scene: 20 people, tracker range 20 m; ``count`` successive observations."""
    from solonav.sim import ActionXY, TrackerConfig, World, WorldConfig, make_scene

    world = World(WorldConfig(tracker=TrackerConfig(range=20.0), time_limit=1e6))
    obs = world.reset(make_scene("circle_crossing", "test", 0, human_num=20, circle_radius=6.0))
    out = []
    for _ in range(count):
        out.append(obs)
        obs = world.step(ActionXY(0.0, 0.0)).observation  # the robot stands; the people walk past it
    return out


def grid_model(path: Path, rows: int, resolution: float) -> Path:
    """An untrained reward model of ``rows`` x ``rows`` cells (the shipped layers), saved as the trainer saves."""
    import torch

    from solonav.features import FeatureStack, LocalGrid
    from solonav.irl.model import save_reward_model
    from solonav.irl.reward_net import RewardNet, RewardNetConfig

    torch.manual_seed(0)
    spec = FeatureStack(LocalGrid(rows, rows, resolution)).spec
    net = RewardNet(RewardNetConfig(len(spec.channels)))
    save_reward_model(path, net, spec, command="benchmarks/bench_ros.py (untrained, for latency only)")
    return path


def percentile(values, q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


def in_process(model: Path | None, observations) -> list[float]:
    """The same cycles through ``policy.act`` directly (ms)."""
    from solonav.planning.local_planner import SoloPlanner
    from solonav.ros.core import RobotBody, episode_info

    policy = SoloPlanner.from_file(model)
    policy.reset(episode_info(0.1, RobotBody()))
    times = []
    for obs in observations:
        t0 = time.perf_counter()
        policy.act(obs)
        times.append(1000 * (time.perf_counter() - t0))
    return times


def through_ros(rospy, env: dict, name: str, model: Path | None, observations, logs: Path) -> list[float]:
    """Latency (ms) from publishing each scan to receiving the command stamped with it."""
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    from solonav.ros.core import Odom
    from solonav.ros.messages import header, odom_msg, people_msg, pose, scan_msg
    from solonav.ros.msgs import people_msgs

    args = [sys.executable, "-m", "solonav.cli.main", "ros", "planner", f"__name:={name}",
            f"/cmd_vel:=/{name}/cmd_vel_plain"] + ([f"_model:={model}"] if model else [])
    log = open(logs / f"{name}.log", "w")  # noqa: SIM115 - closed below
    node = subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    arrived: dict[float, float] = {}
    lock = threading.Lock()

    def on_cmd(msg):
        now = time.perf_counter()
        with lock:
            arrived.setdefault(msg.header.stamp.to_sec(), now)

    sub = rospy.Subscriber(f"/{name}/cmd_vel_stamped", TwistStamped, on_cmd, queue_size=100, tcp_nodelay=True)
    scan_pub = rospy.Publisher("/scan", LaserScan, queue_size=10, tcp_nodelay=True)
    odom_pub = rospy.Publisher("/odom", Odometry, queue_size=10, tcp_nodelay=True)
    people_pub = rospy.Publisher("/people", people_msgs().People, queue_size=10, tcp_nodelay=True)
    goal_pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (sub.get_num_connections() and scan_pub.get_num_connections()):
        time.sleep(0.1)
    time.sleep(1.0)
    published: dict[float, float] = {}
    try:
        for k, obs in enumerate(observations):
            stamp = rospy.Time.now()
            robot = obs.robot
            if k == 0:
                goal_pub.publish(PoseStamped(header=header("odom", stamp), pose=pose(*robot.goal)))
                time.sleep(0.5)
                stamp = rospy.Time.now()
            odom_pub.publish(odom_msg(Odom(*robot.position, robot.heading), "odom", "base_link", stamp))
            people = obs.people
            people_pub.publish(people_msg([str(i) for i in people.ids], people.positions, people.velocities, "odom",
                                          stamp))
            scan = obs.scan
            message = scan_msg(scan.ranges, scan.angles, scan.range_min, scan.range_max, "base_link", stamp)
            published[stamp.to_sec()] = time.perf_counter()
            scan_pub.publish(message)
            time.sleep(0.1)
        time.sleep(0.5)
    finally:
        os.killpg(node.pid, signal.SIGINT)
        node.wait(20)
        log.close()
        sub.unregister()
        for pub in (scan_pub, odom_pub, people_pub, goal_pub):
            pub.unregister()
    with lock:
        latencies = [1000 * (arrived[s] - t) for s, t in published.items() if s in arrived]
    missing = len(published) - len(latencies)
    if missing > len(published) // 10:
        raise RuntimeError(f"{name}: {missing} of {len(published)} scans got no command; see {logs / name}.log")
    return latencies[5:]  # the first cycles warm the node up


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scans", type=int, default=200)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if shutil.which("roscore") is None:
        raise SystemExit("roscore is not installed: bash scripts/install_ros.sh")
    from solonav.ros.rosenv import import_rospy

    workdir = Path(tempfile.mkdtemp(prefix="bench_ros_"))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    uri = f"http://127.0.0.1:{port}"
    env = dict(os.environ, ROS_MASTER_URI=uri, ROS_HOSTNAME="127.0.0.1", ROS_HOME=str(workdir))
    os.environ.update(ROS_MASTER_URI=uri, ROS_HOSTNAME="127.0.0.1", ROS_HOME=str(workdir))
    core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    rows = []
    try:
        master = xmlrpc.client.ServerProxy(uri)
        for _ in range(150):
            try:
                master.getSystemState("/bench")
                break
            except OSError:
                time.sleep(0.2)
        rospy = import_rospy()
        rospy.init_node("bench_ros", disable_signals=True)
        observations = crowd_observations(args.scans)
        for label, model in (("3 x 3 (shipped, 1 m)", None),
                             ("31 x 31 (0.1 m)", grid_model(workdir / "grid31.pt", 31, 0.1))):
            name = "planner_" + label.split()[0]
            ros = through_ros(rospy, env, name, model, observations, workdir)
            direct = in_process(model, observations)[5:]
            rows.append({"grid": label, "scans": len(ros), "ros_median_ms": statistics.median(ros),
                         "ros_p99_ms": percentile(ros, 99), "act_median_ms": statistics.median(direct),
                         "act_p99_ms": percentile(direct, 99),
                         "ros_overhead_median_ms": statistics.median(ros) - statistics.median(direct)})
    finally:
        os.killpg(core.pid, signal.SIGINT)
        core.wait(20)
        shutil.rmtree(workdir, ignore_errors=True)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"ROS planner node, scan in -> cmd_vel out at 10 Hz, 20 tracked people, 360 beams "
              f"({args.scans} scans each); reference: policy.act in this process")
        print(f"{'grid':<22}{'median ms':>11}{'p99 ms':>9}{'act median':>12}{'act p99':>9}{'overhead':>10}")
        for r in rows:
            print(f"{r['grid']:<22}{r['ros_median_ms']:>11.2f}{r['ros_p99_ms']:>9.2f}{r['act_median_ms']:>12.2f}"
                  f"{r['act_p99_ms']:>9.2f}{r['ros_overhead_median_ms']:>10.2f}")
        verdict = "meets" if rows[0]["ros_p99_ms"] < 20.0 else "MISSES"
        print(f"target p99 < 20 ms at 3 x 3: {verdict} ({rows[0]['ros_p99_ms']:.2f} ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
