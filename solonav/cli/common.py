"""What several command modules share: the case splits, the world from --config and overrides, X,Y points.

Kept apart from ``solonav.cli.main`` so that the command modules (demos, ros) need not import the entry point that
imports them.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

from solonav.utils.validation import ConfigError

SPLITS = ("val", "test", "train")


def add_world_args(p: argparse.ArgumentParser) -> None:
    """The options :func:`world_config` reads (and the scenario's --humans), for every command that builds a world;
    each command adds its own --split and how the robot's visibility is chosen."""
    from solonav.sim.humans import HUMAN_POLICIES
    from solonav.sim.scenarios import SCENARIOS

    p.add_argument("--scenario", default="circle_crossing", choices=sorted(SCENARIOS))
    p.add_argument("--humans", type=int, default=None, help="number of people (scenario default otherwise)")
    p.add_argument("--kinematics", choices=("holonomic", "unicycle"), default="holonomic")
    p.add_argument("--human-policy", choices=sorted(HUMAN_POLICIES), default=None)
    p.add_argument("--config", default=None, help="YAML file of WorldConfig fields")
    p.add_argument("--time-limit", type=float, default=None,
                   help="episode time limit (s); default CrowdNav's 25 s, longer for long crossings (the hall: 55 s)")


def world_config(args: argparse.Namespace):
    """A WorldConfig from --config (YAML) and the command-line overrides, as the scenario needs it: its crowd model
    (unless --human-policy) and, unless --time-limit or the config file sets one, a time limit long enough for its
    crossing (the 20 m hall gets 55 s)."""
    from solonav.sim.robot import RobotConfig
    from solonav.sim.world import WorldConfig, scenario_world_config
    from solonav.utils.validation import config_from_dict

    config, data = WorldConfig(), {}
    if getattr(args, "config", None):
        import yaml

        path = Path(args.config)
        if not path.is_file():
            raise ConfigError(f"--config: no such file {str(path)!r}")
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise ConfigError(f"--config: {path} is not valid YAML: {exc}") from None
        if not isinstance(data, dict):
            raise ConfigError(f"--config: {path} must hold a mapping of WorldConfig fields, got {type(data).__name__}")
        try:
            config = config_from_dict(WorldConfig, data)
        except ConfigError as exc:
            raise ConfigError(f"--config {path}: {exc}") from None
    robot = config.robot
    if args.kinematics == "unicycle" and robot.kinematics != "unicycle":
        robot = RobotConfig.fetch(robot.visible)
    if args.visible:
        robot = dataclasses.replace(robot, visible=True)
    time_limit = getattr(args, "time_limit", None)
    config = scenario_world_config(args.scenario, dataclasses.replace(config, robot=robot),
                                   time_limit=time_limit is None and "time_limit" not in data,
                                   human_policy=args.human_policy)
    return config if time_limit is None else dataclasses.replace(config, time_limit=time_limit)


def point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y (metres), got {text!r}") from None
    return x, y


def _check_workers(args: argparse.Namespace) -> None:
    """Every command's --workers (where it has one) is None for all cores or at least the command's minimum (1
    unless its parser sets ``workers_minimum``)."""
    workers = getattr(args, "workers", None)
    minimum = getattr(args, "workers_minimum", 1)
    if workers is not None and workers < minimum:
        raise ConfigError(f"--workers must be >= {minimum}, got {workers}")


def _silence_stdout() -> None:
    """Point stdout at /dev/null once its reader has gone, so that the flush at exit raises nothing more."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no file descriptor (captured output): no pipe to flush to
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def run_command(parser: argparse.ArgumentParser, argv: list[str]) -> int:
    """Parse ``argv`` and run its command; bad input (ConfigError, ScenarioError among them) is one line on stderr
    and exit code 2, and so is a reader that closed the output early (``solonav demos info DIR | head``)."""
    args = parser.parse_args(argv)
    try:
        _check_workers(args)
        code = args.func(args)
        sys.stdout.flush()  # a reader that has gone shows here, not as a traceback in the flush at exit
        return code
    except ConfigError as exc:
        print(f"solonav {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        _silence_stdout()
        print(f"solonav {args.command}: error: standard output was closed before the command finished "
              "(broken pipe)", file=sys.stderr)
        return 2
