"""``solonav ros ...``: the ROS 1 nodes (planner, sim, global planner, map server) and a picture of the topics."""

from __future__ import annotations

import argparse

from solonav.utils.validation import ConfigError


def _sim(args: argparse.Namespace) -> int:
    from solonav.cli.common import world_config
    from solonav.ros.sim_node import run

    if args.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {args.episodes}")
    for name in ("speed", "command_timeout", "startup_timeout"):
        if getattr(args, name) is not None and not getattr(args, name) > 0:
            raise ConfigError(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)}")
    args.world_config = world_config(args)
    return run(args)


def _planner(args: argparse.Namespace) -> int:
    from solonav.ros.planner_node import run

    return run()


def _global_planner(args: argparse.Namespace) -> int:
    from solonav.ros.map_nodes import run_global_planner

    return run_global_planner(args)


def _map_server(args: argparse.Namespace) -> int:
    from solonav.ros.map_nodes import run_map_server

    return run_map_server(args)


def _launch(args: argparse.Namespace) -> int:
    from solonav.ros.launch import launch

    if ":=" in args.file:  # `solonav ros launch rviz:=true`: an argument, not a file
        args.launch_args, args.file = [args.file, *args.launch_args], "solonav.launch"
    return launch(args.file, args.launch_args)


def _picture(args: argparse.Namespace) -> int:
    from solonav.ros.picture import run

    return run(args)


def register(sub) -> None:
    """Add the ``ros`` command group to the ``solonav`` parser."""
    from solonav.cli.common import SPLITS, add_world_args, point

    ros = sub.add_parser("ros", help="ROS 1 nodes: the SoLo planner, the simulator, the global planner, a map server")
    group = ros.add_subparsers(dest="ros_command", required=True)

    p = group.add_parser("planner", help="the SoLo local planner node (parameters as ~private rosparams)")
    p.set_defaults(func=_planner)

    p = group.add_parser("sim", help="the crowd simulator as a ROS robot (/scan, /odom, /people, /clock; /cmd_vel)")
    add_world_args(p)
    p.add_argument("--split", default="test", choices=SPLITS)
    p.add_argument("--index", type=int, default=0, help="first case index")
    p.add_argument("--episodes", type=int, default=1, help="cases run one after another from --index")
    p.add_argument("--visible", action="store_true", help="the robot is visible to the humans")
    p.add_argument("--map", default=None,
                   help="map_server YAML: roam its map with --humans social-force people from --start; goals come "
                        "through ROS (the global planner, RViz) and the episode runs until a collision or shutdown")
    p.add_argument("--start", type=point, default=(2.0, 7.0), help="--map: the robot's start X,Y (m)")
    p.add_argument("--realtime", action="store_true",
                   help="step every time_step / --speed wall seconds with the latest /cmd_vel (default: lock-step "
                        "with the planner's stamped commands, on sim time)")
    p.add_argument("--speed", type=float, default=None,
                   help="simulated seconds per wall second (--realtime: default 1; lock-step: default as fast as "
                        "the planner answers)")
    p.add_argument("--frame", default="odom", help="global frame of /odom, /people and the goal")
    p.add_argument("--base-frame", default="base_link")
    p.add_argument("--command-timeout", type=float, default=20.0, help="lock-step: wall seconds to wait per step")
    p.add_argument("--startup-timeout", type=float, default=60.0, help="wall seconds to wait for a planner")
    p.add_argument("--subscribers", type=int, default=1,
                   help="start when this many nodes take /scan, /odom and /people (2: the planner and a bag recorder)")
    p.set_defaults(func=_sim)

    p = group.add_parser("global-planner", help="Voronoi global planner: /map + /odom + goal(s) -> /plan")
    p.add_argument("--robot-radius", type=float, default=0.3, help="default of ~robot_radius (m)")
    p.add_argument("--goal-tolerance", type=float, default=0.5, help="default of ~goal_tolerance (m): next leg")
    p.add_argument("--frame", default="map", help="default of ~frame: the map's frame")
    p.add_argument("--goals", type=point, nargs="*", default=[],
                   help="X,Y ... goals to visit (in the order of least travel) once /map and /odom arrive")
    p.set_defaults(func=_global_planner)

    p = group.add_parser("map-server", help="publish a map_server map (YAML + image) latched on /map")
    p.add_argument("map", help="map YAML (e.g. solonav/data/maps/office.yaml)")
    p.add_argument("--frame", default="map")
    p.set_defaults(func=_map_server)

    p = group.add_parser("launch", help="roslaunch a solonav launch file (default: the whole stack on the office map)")
    p.add_argument("file", nargs="?", default="solonav.launch",
                   help="a launch file of solonav's package (solonav/ros/package/launch) or a path")
    p.add_argument("launch_args", nargs=argparse.REMAINDER, help="roslaunch arguments, e.g. rviz:=true humans:=10")
    p.set_defaults(func=_launch)

    p = group.add_parser("picture", help="listen to the topics for a while and draw them (an RViz-like picture)")
    p.add_argument("--out", default="out/ros.png", help="PNG path")
    p.add_argument("--wait", type=float, default=10.0, help="wall seconds to listen at most")
    p.add_argument("--planner", default="/solonav_planner", help="the planner node's name (its ~topics)")
    p.set_defaults(func=_picture)


def strip_remappings(argv: list[str]) -> list[str]:
    """The command line without ROS remapping arguments (``name:=value``, added by roslaunch), which rospy reads
    from ``sys.argv`` itself; ``solonav ros launch`` keeps its own (they are roslaunch's arguments)."""
    if argv[:2] == ["ros", "launch"]:
        return argv
    return [a for a in argv if ":=" not in a]
