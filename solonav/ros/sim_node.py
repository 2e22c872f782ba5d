"""``solonav ros sim``: the crowd simulator as a ROS robot, for any scenario and case.

Publishes ``/clock`` (sim time), ``/scan``, ``/odom``, ``/people`` and the case's goal on
``/move_base_simple/goal``; takes ``/cmd_vel``. The robot is a :class:`RosRobot` policy of the simulator: each
step it publishes what the robot senses and waits for the command, so :func:`solonav.eval.runner.run_episode`
runs and measures it exactly as ``solonav eval`` runs any policy.

Lock-step (the default): the world waits, for each step, for the planner's command stamped with that step's scan
(``/solonav_planner/cmd_vel_stamped``, TwistStamped), so results do not depend on the machine's speed. ``--speed S``
paces it to at most S simulated seconds per wall second (for watching in RViz). With
``--realtime`` the world steps every ``time_step / --speed`` wall seconds with the latest ``/cmd_vel`` (zero when
none came for 0.5 s), as a real robot would. Each episode's outcome goes to ``~outcome`` (String, JSON, latched)
and stdout as one JSON line; with several episodes a last line aggregates them as ``solonav eval --json`` does.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np

from solonav.ros.core import Odom, command_from_twist, rotate, stamp_seconds
from solonav.ros.rosenv import import_rospy
from solonav.sim.world import EpisodeInfo, Observation
from solonav.utils.validation import ConfigError

CLOCK_START = 1.0  # s: sim time starts here (ROS treats time 0 as "no clock yet")
EPISODE_GAP = 1.0  # s of sim time between episodes


class RosRobot:
    """A robot policy whose decisions come from ROS: ``act`` publishes the observation and returns the command."""

    name = "ros"

    def __init__(self, rospy, *, frame: str = "odom", base_frame: str = "base_link", lockstep: bool = True,
                 command_topic: str = "/solonav_planner/cmd_vel_stamped", speed: float | None = None,
                 retry: float = 0.5, command_timeout: float = 20.0, publish_goal: bool = True) -> None:
        from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan

        from solonav.ros.msgs import people_msgs

        self.rospy, self.frame, self.base_frame = rospy, frame, base_frame
        self.lockstep, self.speed, self.retry, self.command_timeout = lockstep, speed, retry, command_timeout
        self.publish_goal = publish_goal
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.scan_pub = rospy.Publisher("/scan", LaserScan, queue_size=5)
        self.odom_pub = rospy.Publisher("/odom", Odometry, queue_size=5)
        self.people_pub = rospy.Publisher("/people", people_msgs().People, queue_size=5)
        self.goal_pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
        try:  # python3-tf2-msgs: the robot's pose on /tf too, so RViz can draw the base-frame scan
            from tf2_msgs.msg import TFMessage

            self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=5)
        except ImportError:
            self.tf_pub = None
        self.answer = threading.Event()
        self.lock = threading.Lock()
        self.expected: float | None = None
        self.twist: tuple[float, float, float] | None = None
        self.twist_time = -np.inf
        self.acked = threading.Event()
        self.any_goal = threading.Event()  # the planner has acknowledged some goal (map mode starts on it)
        from std_msgs.msg import String

        status_topic = command_topic.rsplit("/", 1)[0] + "/status"
        self.status_sub = rospy.Subscriber(status_topic, String, self.on_status, queue_size=10)
        if lockstep:
            self.sub = rospy.Subscriber(command_topic, TwistStamped, self.on_stamped, queue_size=5)
        else:
            self.sub = rospy.Subscriber("/cmd_vel", Twist, self.on_twist, queue_size=1)
        self.offset = CLOCK_START
        self.episode = 0
        self.info: EpisodeInfo | None = None
        self.goal: np.ndarray | None = None
        self.next_step = 0.0

    # --- commands in --------------------------------------------------------------------------------------------
    def on_stamped(self, msg) -> None:
        with self.lock:
            if self.expected is not None and abs(stamp_seconds(msg.header.stamp) - self.expected) < 1e-6:
                t = msg.twist
                self.twist = (t.linear.x, t.linear.y, t.angular.z)
                self.answer.set()

    def on_status(self, msg) -> None:
        try:
            goal = json.loads(msg.data).get("goal")
        except (ValueError, AttributeError):
            return
        if goal is None:
            return
        self.any_goal.set()
        if self.goal is not None and np.allclose(goal, self.goal, atol=1e-6):
            self.acked.set()

    def on_twist(self, msg) -> None:
        with self.lock:
            self.twist = (msg.linear.x, msg.linear.y, msg.angular.z)
            self.twist_time = time.monotonic()

    def wait_for_planner(self, timeout: float, subscribers: int = 1) -> None:
        """Block until ``subscribers`` nodes (a planner, a recorder) take /scan, /odom and /people and (lock-step)
        a planner publishes stamped commands."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not self.rospy.is_shutdown():
            takers = min(p.get_num_connections() for p in (self.scan_pub, self.odom_pub, self.people_pub))
            if takers >= subscribers and (not self.lockstep or self.sub.get_num_connections()):
                return
            time.sleep(0.05)
        raise ConfigError(f"fewer than {subscribers} subscribers to /scan, /odom and /people"
                          f"{' or no stamped commands' if self.lockstep else ''} within {timeout} s (start "
                          "`solonav ros planner`)")

    # --- the policy protocol ------------------------------------------------------------------------------------
    def reset(self, info: EpisodeInfo) -> None:
        self.info = info
        self.goal = None
        self.episode += 1

    def publish(self, observation: Observation, stamp) -> None:
        from solonav.ros.messages import odom_msg, people_msg, scan_msg

        robot = observation.robot
        self._tick(stamp)
        body = rotate(robot.velocity, -robot.heading)
        odom = Odom(float(robot.position[0]), float(robot.position[1]), float(robot.heading), float(body[0]),
                    float(body[1]), float(robot.w) if robot.kinematics == "unicycle" else 0.0)
        self.odom_pub.publish(odom_msg(odom, self.frame, self.base_frame, stamp))
        if self.tf_pub is not None:
            from solonav.ros.messages import tf_msg

            self.tf_pub.publish(tf_msg(odom, self.frame, self.base_frame, stamp))
        people = observation.people
        names = [f"{self.episode}:{i}" for i in people.ids]
        self.people_pub.publish(people_msg(names, people.positions, people.velocities, self.frame, stamp))
        scan = observation.scan
        self.scan_pub.publish(scan_msg(scan.ranges, scan.angles, scan.range_min, scan.range_max, self.base_frame,
                                       stamp, self.info.time_step))

    def act(self, observation: Observation):
        from geometry_msgs.msg import PoseStamped

        from solonav.ros.messages import header, pose

        rospy = self.rospy
        stamp = rospy.Time.from_sec(self.offset + observation.time) if self.lockstep else rospy.Time.now()
        if self.publish_goal and (self.goal is None or not np.array_equal(self.goal, observation.robot.goal)):
            self.goal = observation.robot.goal.copy()
            self._tick(stamp)
            self.acked.clear()
            self.goal_pub.publish(PoseStamped(header=header(self.frame, stamp), pose=pose(*self.goal)))
            if self.lockstep and not self.acked.wait(self.command_timeout):  # the planner has it before any scan
                raise ConfigError(f"the planner did not acknowledge the goal {self.goal.tolist()} within "
                                  f"{self.command_timeout} s (see its ~status: a frame it refused?)")
        elif not self.publish_goal and self.lockstep and not self.any_goal.is_set():
            self._hold(observation, stamp)
        if self.lockstep:
            twist = self._await(observation, stamp)
            if self.speed:
                self._pace()
        else:
            self.publish(observation, stamp)
            self._pace()
            twist = self._latest()
        return command_from_twist(*twist, observation.robot.heading, self.info.robot.kinematics)

    def _hold(self, observation: Observation, stamp) -> None:
        """Map mode, lock-step: the world waits, showing the robot where it stands, until the planner has a goal
        (from the global planner or RViz), so how long a plan takes never changes the episode."""
        while not self.any_goal.wait(self.retry) and not self.rospy.is_shutdown():
            self.publish(observation, stamp)

    def _tick(self, stamp) -> None:
        """Publish sim time (lock-step only: with --realtime every node keeps its wall clock)."""
        from rosgraph_msgs.msg import Clock

        if self.lockstep:
            self.clock_pub.publish(Clock(clock=stamp))

    def _await(self, observation: Observation, stamp) -> tuple[float, float, float]:
        """Publish the step and wait for the planner's command stamped with it, re-sending it every ``retry``."""
        with self.lock:
            self.expected = stamp.to_sec()
            self.answer.clear()
        deadline = time.monotonic() + self.command_timeout
        while not self.rospy.is_shutdown():
            self.publish(observation, stamp)
            if self.answer.wait(self.retry):
                with self.lock:
                    return self.twist
            if time.monotonic() > deadline:
                raise ConfigError(f"no command stamped {stamp.to_sec():.3f} from the planner within "
                                  f"{self.command_timeout} s")
        raise ConfigError("ROS shut down during the episode")

    def _pace(self) -> None:
        """Sleep so that the world runs at most ``speed`` simulated seconds per wall second."""
        period = self.info.time_step / (self.speed or 1.0)
        now = time.monotonic()
        self.next_step = max(self.next_step + period, now) if self.next_step else now + period
        time.sleep(max(0.0, self.next_step - now))

    def _latest(self) -> tuple[float, float, float]:
        with self.lock:
            fresh = self.twist is not None and time.monotonic() - self.twist_time < 0.5
            return self.twist if fresh else (0.0, 0.0, 0.0)

    def show_end(self, observation: Observation) -> None:
        """Publish the episode's end state, as a robot's sensors would show it (a bag records where it stopped).
        Lock-step waits for the planner's answer to it too, so it cannot reach the planner after the next
        episode's goal (and move its controller's state)."""
        if not self.lockstep:
            self.publish(observation, self.rospy.Time.now())
            return
        self._await(observation, self.rospy.Time.from_sec(self.offset + observation.time))

    def end_episode(self, observation_time: float) -> None:
        self.offset += observation_time + EPISODE_GAP


MAP_GOAL = np.array([1.0e6, 1.0e6])  # map mode: the world's own goal is never reached; goals come through ROS


def map_scene(args):
    """A world on a map_server map (``--map``): its occupied cells as obstacles, ``--humans`` social-force people
    walking between free points (as ``solonav navigate``), the robot at ``--start``."""
    from solonav.planning.map_files import load_map
    from solonav.planning.navigate import free_points, map_obstacles
    from solonav.sim.scenarios import GoalRegion, Scene

    occupancy_map = load_map(args.map)
    start = np.asarray(args.start, dtype=float)
    humans = 6 if args.humans is None else args.humans
    rng = np.random.default_rng(args.index)
    spots = free_points(occupancy_map, max(humans, 1) * 4, 0.5, rng, avoid=start[None], spacing=0.8)
    return Scene("map", args.index, start, MAP_GOAL, 0.0, spots[:humans], spots[humans:2 * humans], 0.3, 1.0,
                 obstacles=map_obstacles(occupancy_map), bounds=occupancy_map.bounds,
                 goal_region=GoalRegion("points", tuple(map(tuple, spots.tolist()))))


def run_map(args, rospy, robot: RosRobot) -> int:
    """Map mode: one long episode in the map until a collision, the time limit, or shutdown."""
    import dataclasses

    from solonav.sim.world import HumanConfig, World

    config = dataclasses.replace(args.world_config, time_limit=args.time_limit or 3600.0,
                                 humans=HumanConfig(policy="social_force", new_goal_on_arrival=True))
    world = World(config)
    observation = world.reset(map_scene(args))
    robot.reset(world.episode_info())
    while not world.done and not rospy.is_shutdown():
        observation = world.step(robot.act(observation)).observation
    traj = world.trajectory()
    print(json.dumps({"map": str(args.map), "outcome": traj.events[-1].value if traj.events else "stopped",
                      "time": float(world.time)}), flush=True)
    return 0


def run(args) -> int:
    """Run ``args.episodes`` cases from ``args.index`` through ROS and print their outcomes."""
    from solonav.eval.metrics import aggregate
    from solonav.eval.runner import EpisodeSpec, run_episode
    from solonav.sim.world import World

    rospy = import_rospy()
    from std_msgs.msg import String

    if not args.realtime:
        rospy.set_param("/use_sim_time", True)
    rospy.init_node("solonav_sim", disable_signals=False)
    outcome_pub = rospy.Publisher("~outcome", String, queue_size=10, latch=True)
    robot = RosRobot(rospy, frame=args.frame, base_frame=args.base_frame, lockstep=not args.realtime,
                     speed=args.speed, command_timeout=args.command_timeout, publish_goal=not args.map)
    robot.wait_for_planner(args.startup_timeout, args.subscribers)
    if args.map:
        return run_map(args, rospy, robot)
    world = World(args.world_config)
    options = (("human_num", args.humans),) if args.humans is not None else ()
    results = []
    for k in range(args.episodes):
        spec = EpisodeSpec(args.scenario, args.split, args.index + k, options)
        result = run_episode(world, robot, spec)
        robot.show_end(world.observe())
        robot.end_episode(world.time)
        line = json.dumps({"scenario": spec.scenario, "split": spec.split, "index": spec.index,
                           **result.metrics.to_dict()})
        outcome_pub.publish(String(data=line))
        print(line, flush=True)
        results.append(result)
    if len(results) > 1:
        summary = aggregate([r.metrics for r in results])
        summary.update(policy="ros", scenario=args.scenario, split=args.split, visible=world.robot_config.visible)
        print(json.dumps(summary), flush=True)
    robot._tick(rospy.Time.from_sec(robot.offset))
    time.sleep(0.2)  # let the latched outcome and the last clock go out
    return 0
