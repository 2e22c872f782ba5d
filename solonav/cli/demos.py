"""``solonav demos``: collect scripted demonstrations, list the demonstrators, describe a dataset, teleoperate.

``register(subparsers)`` adds the ``demos`` command (with its own subcommands) to the main parser's subparsers.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from solonav.utils.validation import ConfigError

CASE_SPLITS = ("train", "val", "test")


def _add_world_args(p: argparse.ArgumentParser) -> None:
    from solonav.cli.common import add_world_args

    add_world_args(p)
    p.add_argument("--split", default="train", choices=CASE_SPLITS,
                   help="which CrowdNav cases (seeds val 0+i, test 1000+i, train 2000+i)")
    p.add_argument("--invisible", action="store_true",
                   help="the people do not see the robot (then they never react to it: no disturbance signal)")
    p.add_argument("--split-seed", type=int, default=0, help="seed of the dataset's train/val/test assignment")


def _world(args: argparse.Namespace):
    """The WorldConfig of the main command line's options, with the robot visible unless --invisible, and a time
    limit from --time-limit, the config file, or long enough for the scenario's crossing."""
    from solonav.cli.common import world_config as _world_config

    ns = argparse.Namespace(**vars(args))
    ns.visible = not args.invisible
    return _world_config(ns)


def _parse_overrides(items: list[str] | None) -> dict:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--param must be NAME=VALUE, got {item!r}")
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip()] = value
    return out


def cmd_collect(args: argparse.Namespace) -> int:
    from solonav.demos.collect import collect, dataset_info

    if args.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {args.episodes}")
    ids = collect(args.demonstrator, args.scenario, args.episodes, args.out, split=args.split, start=args.start,
                  world_config=_world(args), seed=args.seed, humans=args.humans, workers=args.workers,
                  progress=not args.quiet and sys.stderr.isatty(), visible=not args.invisible,
                  split_seed=args.split_seed, overrides=_parse_overrides(args.param), known_map=not args.unknown_map)
    info = dataset_info(args.out)
    summary = info["summary"].get(args.demonstrator, {})
    print(f"wrote {len(ids)} episodes of {args.demonstrator} on {args.scenario} to {args.out} "
          f"({info['episodes']} in the dataset, digest {info['digest'][:12]})")
    if summary:
        print(_table({args.demonstrator: summary}))
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    from solonav.demos.presets import describe_demonstrators

    descriptions = describe_demonstrators()
    width = max(len(n) for n in descriptions)
    for name, text in descriptions.items():
        print(f"{name:<{width}}  {text}")
    return 0


def _fmt(value) -> str:
    if value is None:
        return "-"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def _table(summary: dict[str, dict]) -> str:
    columns = [("episodes", "episodes"), ("success_rate", "success"), ("collisions", "collisions"),
               ("timeout_rate", "timeout"), ("mean_time", "time_s"), ("mean_min_separation", "min_sep_m"),
               ("sudden_per_step", "sudden/step"), ("nearby_dv", "nearby_dv")]
    if any("robot_caused_per_m" in row for row in summary.values()):
        columns.append(("robot_caused_per_m", "caused/m"))
    width = max([len("demonstrator")] + [len(n) for n in summary])
    lines = [f"{'demonstrator':<{width}}  " + "  ".join(f"{title:>11}" for _, title in columns)]
    for name, row in summary.items():
        lines.append(f"{name:<{width}}  " + "  ".join(f"{_fmt(row.get(key)):>11}" for key, _ in columns))
    return "\n".join(lines)


def cmd_info(args: argparse.Namespace) -> int:
    from solonav.demos.collect import dataset_info

    info = dataset_info(args.dir, robot_caused=args.robot_caused)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"{info['root']}: {info['episodes']} episodes, digest {info['digest']}")
    for key in ("splits", "demonstrators", "outcomes"):
        print(f"  {key}: " + ", ".join(f"{k} {v}" for k, v in info[key].items()))
    if info["summary"]:
        print(_table(info["summary"]))
    if info["problems"]:
        print(f"{len(info['problems'])} file(s) refused:")
        for problem in info["problems"]:
            print(f"  {problem}")
    return 1 if info["problems"] and args.strict else 0


def cmd_teleop(args: argparse.Namespace) -> int:
    from solonav.demos.teleop import (
        KeyboardConfig,
        KeyboardPolicy,
        TeleopSession,
        has_display,
        parse_key_script,
        run_key_script,
        run_window,
    )
    from solonav.sim.recording import DemoDataset, assign_split
    from solonav.sim.scenarios import make_scene
    from solonav.utils.validation import check_positive

    check_positive("--time-scale", args.time_scale)
    keys = parse_key_script(args.headless_keys) if args.headless_keys is not None else None
    if keys is None and not has_display():
        print("solonav demos teleop: error: no display is available for the teleoperation window (DISPLAY is "
              "not set). For a scripted run without a window pass the keys, one per step, e.g. "
              "--headless-keys \"up,up,left,.,.,space\" ('.' = no key, 'KEY*N' = N steps, '!KEY' = release).",
              file=sys.stderr)
        return 2
    options = {"human_num": args.humans} if args.humans is not None else {}
    scene = make_scene(args.scenario, args.split, args.index, **options)
    config = _world(args)
    config = dataclasses.replace(config, robot=dataclasses.replace(config.robot, visible=not args.invisible))
    policy = KeyboardPolicy(KeyboardConfig(mode=args.mode, speed_step=args.speed_step))
    meta = {"scenario_options": options, "robot_visible": not args.invisible,
            "input": "script" if keys is not None else "window"}
    session = TeleopSession(scene, config, policy, args.scenario, args.split, args.index,
                            episode_id=args.episode_id or "", meta=meta)
    outcome = run_key_script(session, keys) if keys is not None else run_window(session, time_scale=args.time_scale)
    if not session.done:
        print(f"episode {session.episode_id} {outcome}; nothing written")
        return 1
    record = session.record()
    dataset_split = assign_split(int(scene.seed), args.split_seed)
    record.meta["dataset_split"] = dataset_split
    DemoDataset.open(args.out, create=True).add(record, dataset_split)
    print(f"episode {record.episode_id}: {record.meta['outcome']} after {record.times[-1]:.2f} s, "
          f"{record.n_steps} steps; written to {args.out} ({dataset_split} split)")
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``demos`` and its subcommands to ``subparsers`` (the main parser's ``add_subparsers()``)."""
    from solonav.demos.presets import DEMONSTRATORS

    demos = subparsers.add_parser("demos", help="demonstrations: collect, list demonstrators, dataset info, teleop")
    sub = demos.add_subparsers(dest="demos_command", required=True)

    p = sub.add_parser("collect", help="record a scripted demonstrator's episodes into a dataset folder")
    p.add_argument("--demonstrator", required=True, choices=DEMONSTRATORS.names())
    p.add_argument("--episodes", type=int, required=True, help="number of cases, from --start")
    p.add_argument("--out", required=True, help="dataset folder (created; episodes of the same id are replaced)")
    p.add_argument("--start", type=int, default=0, help="first case index")
    p.add_argument("--seed", type=int, default=0, help="the demonstrator's noise seed")
    p.add_argument("--workers", type=int, default=1, help="worker processes (results do not depend on it)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="override a demonstrator parameter")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--unknown-map", action="store_true",
                   help="do not tell the demonstrator the static obstacles (it then heads straight for the goal)")
    _add_world_args(p)
    p.set_defaults(func=cmd_collect)

    p = sub.add_parser("list", help="the scripted demonstrators, one line each")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("info", help="episodes per split, demonstrator and outcome; refused files; behaviour")
    p.add_argument("dir", help="dataset folder")
    p.add_argument("--json", action="store_true")
    p.add_argument("--strict", action="store_true", help="exit with status 1 if any file is refused")
    p.add_argument("--robot-caused", action="store_true",
                   help="also the sudden changes each demonstrator's robot caused per metre (each case replayed "
                        "without the robot)")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("teleop", help="drive the robot with the arrow keys and record the episode")
    p.add_argument("--index", type=int, default=0, help="case index")
    p.add_argument("--out", required=True, help="dataset folder")
    p.add_argument("--mode", choices=("increment", "hold"), default="increment",
                   help="each arrow press adds speed (increment) or held arrows drive at full speed (hold)")
    p.add_argument("--speed-step", type=float, default=0.25, help="m/s per arrow press (increment mode)")
    p.add_argument("--time-scale", type=float, default=1.0, help="simulated seconds per second (1 = real time)")
    p.add_argument("--episode-id", default=None,
                   help="default keyboard-<scenario>-<split>-<index>-<take>, take: a digest of the commands driven")
    p.add_argument("--headless-keys", default=None, metavar="KEYS",
                   help="scripted keys, one per step, no window: e.g. \"up*4,.,left,space\"")
    _add_world_args(p)
    p.set_defaults(func=cmd_teleop)

    p = sub.add_parser("import-bag", help="a ROS 1 bag of a person driving a robot (/scan, /odom, /people, "
                                          "/cmd_vel) as a demonstration episode (needs rosbags, not ROS)")
    p.add_argument("bag", help="the .bag file")
    p.add_argument("--out", required=True, help="dataset folder (created if needed)")
    p.add_argument("--split", default="train", choices=CASE_SPLITS, help="the dataset split of the episode")
    p.add_argument("--dt", type=float, default=0.25, help="resampling step (s of bag time)")
    p.add_argument("--kinematics", choices=("holonomic", "unicycle"), default="holonomic")
    p.add_argument("--radius", type=float, default=0.3, help="robot radius (m)")
    p.add_argument("--demonstrator", default="teleop", help="name recorded as the episode's demonstrator")
    p.add_argument("--laser-x", type=float, default=0.0, help="the laser's offset on the base (m, forward)")
    p.add_argument("--laser-y", type=float, default=0.0)
    p.add_argument("--laser-yaw", type=float, default=0.0)
    p.set_defaults(func=cmd_import_bag)
    return demos


def cmd_import_bag(args: argparse.Namespace) -> int:
    """``solonav demos import-bag``: one bag -> one episode in a dataset folder."""
    try:
        from solonav.ros.bag import import_bag
        from solonav.ros.core import InputError, LaserMount
    except ImportError as exc:
        raise ConfigError(f"import-bag needs the rosbags package ({exc}): pip install -c constraints.txt "
                          "-e '.[ros]'") from None
    try:
        mount = LaserMount(args.laser_x, args.laser_y, args.laser_yaw)
    except InputError as exc:
        raise ConfigError(f"--laser-x/--laser-y/--laser-yaw: {exc}") from None
    if not args.radius > 0:
        raise ConfigError(f"--radius must be > 0, got {args.radius}")
    episode_id, record = import_bag(args.bag, args.out, split=args.split, dt=args.dt, kinematics=args.kinematics,
                                    radius=args.radius, mount=mount, demonstrator=args.demonstrator)
    print(f"episode {episode_id}: {record.n_steps} steps of {args.dt} s, {len(record.human_radius)} people, "
          f"outcome {record.meta['outcome']} -> {args.out} ({args.split})")
    return 0


__all__ = ["register"]
