"""What several command modules share: the case splits, the world from --config and overrides, X,Y points.

Kept apart from ``solonav.cli.main`` so that the command modules (demos, ros) need not import the entry point that
imports them.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from solonav.utils.validation import ConfigError

SPLITS = ("val", "test", "train")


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
