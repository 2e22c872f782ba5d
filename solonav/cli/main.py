"""``solonav``: evaluate robot policies in the crowd simulator, render episodes, run the default demo."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from solonav.cli.common import SPLITS, add_world_args, run_command
from solonav.cli.common import point as _point
from solonav.cli.common import world_config as _world_config  # the name the commands and tests use
from solonav.utils.validation import ConfigError


def _policy_options(args: argparse.Namespace) -> dict:
    """The --policy's constructor options from the command line, as the policy declares them (solonav.policies)."""
    from solonav.policies import policy_options

    model = getattr(args, "model", None)
    if model is not None and not Path(model).is_file():
        raise ConfigError(f"--model: no such file {model!r}")
    given = {"lookahead": getattr(args, "lookahead", None), "safety_space": getattr(args, "safety_space", None),
             "model": model, "safety": False if getattr(args, "no_safety", False) else None,
             "objective": getattr(args, "objective", None)}
    return policy_options(args.policy, given, setting={"visible": bool(getattr(args, "visible", False))})


PLANNER_OBJECTIVES = ("exit", "horizon", "space_time")
"""--objective's choices: solonav.planning.local_planner.OBJECTIVES, here without importing the planner (torch)."""
SOLO_POLICIES = ("solo", "solo-dirl", "solo-handset")  # the policies --objective and --no-safety apply to
MAX_EPISODES = 100_000  # every episode's result stays in memory until the summary


def _case_range(split: str, start: int, episodes: int, scenario: str | None = None) -> range:
    """The cases --start .. --start + --episodes - 1 of the split (of ``scenario``, which may have its own split
    sizes), refused before any episode runs if they leave it or number more than MAX_EPISODES."""
    from solonav.sim.scenarios import case_range

    cases = case_range(split, start, episodes, names=("--start", "--episodes"), scenario=scenario)
    if episodes > MAX_EPISODES:
        raise ConfigError(f"--episodes must be at most {MAX_EPISODES} (each result is kept for the summary), "
                          f"got {episodes}")
    return cases


def _specs(args: argparse.Namespace):
    """The episodes --start .. of --split; the first scene is built at once, so options it cannot meet (more
    --humans than fit) are refused before any episode runs."""
    from solonav.eval.runner import EpisodeSpec
    from solonav.sim.scenarios import make_scene

    options = (("human_num", args.humans),) if args.humans is not None else ()
    episodes = args.episodes
    if episodes is None:  # the rest of the split from --start, at most the command's default
        from solonav.sim.scenarios import split_size

        episodes = max(1, min(args.default_episodes, split_size(args.split, args.scenario) - args.start))
    cases = _case_range(args.split, args.start, episodes, args.scenario)
    make_scene(args.scenario, args.split, args.start, **dict(options))
    return [EpisodeSpec(args.scenario, args.split, i, options) for i in cases]


def _add_episode_args(p: argparse.ArgumentParser, *, episodes: int) -> None:
    from solonav.policies import POLICIES

    p.add_argument("--policy", default="orca", choices=sorted(POLICIES), help="robot policy")
    add_world_args(p)
    p.add_argument("--split", default="test", choices=SPLITS, help="CrowdNav seeds: val 0+i, test 1000+i, train 2000+i")
    p.add_argument("--episodes", type=int, default=None,
                   help=f"number of cases, from --start (at most {MAX_EPISODES}; default {episodes}, or the rest "
                        "of the split where it has fewer: CrowdNav's val has 100, test 500, each recorded scene's "
                        "100)")
    p.set_defaults(default_episodes=episodes)
    p.add_argument("--start", type=int, default=0, help="first case index")
    p.add_argument("--visible", action="store_true", help="the robot is visible to the humans")
    p.add_argument("--safety-space", type=float, default=None, help="ORCA robot safety space (m)")
    p.add_argument("--model", default=None,
                   help="reward model (solo policies) or value network (sarl, lstm-rl, cadrl; default: shipped)")
    p.add_argument("--lookahead", choices=("cv", "oracle", "env"), default=None,
                   help="value networks: humans at constant velocity (default), CrowdNav's simulator oracle, or env "
                        "(the oracle and the simulator's own step reward: CrowdNav's query_env exactly)")
    p.add_argument("--no-safety", action="store_true",
                   help="solo policies: switch the safety check off (what the learned reward does on its own)")
    p.add_argument("--objective", choices=PLANNER_OBJECTIVES, default=None,
                   help="solo policies: the planning objective (default: the model's, exit unless it was learned "
                        "with --space-time; space_time plans through the people's predicted positions, "
                        "docs/planning.md)")


def cmd_eval(args: argparse.Namespace) -> int:
    from solonav.eval.metrics import aggregate
    from solonav.eval.runner import iter_episodes
    from solonav.policies import policy_factory

    config = _world_config(args)
    factory = policy_factory(args.policy, **_policy_options(args))
    specs = _specs(args)
    t0 = time.perf_counter()
    results = []
    episodes = iter_episodes(factory, specs, config, workers=args.workers, audit_safety=args.audit_safety)
    for result in _progress(episodes, len(specs), args):
        results.append(result)
    wall = time.perf_counter() - t0
    summary = aggregate([r.metrics for r in results])
    summary.update(policy=args.policy, scenario=args.scenario, split=args.split, visible=config.robot.visible,
                   plan_time_ms=1000 * sum(r.plan_time for r in results) / len(results), wall_time_s=wall)
    if args.safety_space is not None:
        summary["safety_space"] = args.safety_space
    if args.no_safety:
        summary["safety"] = False
    objective = args.objective
    if objective is None and args.policy in SOLO_POLICIES:  # the one the model's record chose
        objective = getattr(getattr(factory(), "config", None), "objective", None)
    if objective is not None:
        summary["objective"] = objective
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_summary(summary)
    return 0


def _progress(iterable, total: int, args: argparse.Namespace):
    if args.json or not sys.stderr.isatty():
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc="episodes", unit="ep")


def _print_summary(summary: dict) -> None:
    def fmt(value) -> str:
        if value is None:
            return "-"
        return f"{value:.4f}" if isinstance(value, float) else str(value)

    width = max(len(k) for k in summary)
    for key, value in summary.items():
        print(f"{key:<{width}}  {fmt(value)}")


def cmd_render(args: argparse.Namespace) -> int:
    from solonav.eval.plots import animate_episode, animation_suffix, plot_episode
    from solonav.eval.runner import EpisodeSpec, run_episode
    from solonav.policies import policy_factory
    from solonav.sim.scenarios import make_scene
    from solonav.sim.world import World
    from solonav.utils.io import check_writable, picture_format

    picture_format(args.out, "--out")
    if args.gif:
        animation_suffix(args.gif, "--gif")
        check_writable(args.gif, "--gif")
    config = _world_config(args)
    options = (("human_num", args.humans),) if args.humans is not None else ()
    spec = EpisodeSpec(args.scenario, args.split, args.index, options)
    result = run_episode(World(config), policy_factory(args.policy, **_policy_options(args))(), spec,
                         keep_trajectory=True)
    scene = make_scene(args.scenario, args.split, args.index, **dict(options))
    title = f"{args.policy} on {args.scenario} {args.split} case {args.index}: {result.metrics.outcome}"
    png = plot_episode(result.trajectory, scene, args.out, robot_radius=config.robot.radius, title=title)
    print(f"wrote {png}")
    if args.gif:
        gif = animate_episode(result.trajectory, scene, args.gif, robot_radius=config.robot.radius)
        print(f"wrote {gif}")
    print(json.dumps(result.metrics.to_dict()))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The README's main job: the shipped SoLo T-DIRL model beside the ORCA robot on CrowdNav's circle crossing."""
    from solonav.eval.metrics import aggregate
    from solonav.eval.runner import EpisodeSpec, run_episodes
    from solonav.policies import policy_factory
    from solonav.sim.robot import RobotConfig
    from solonav.sim.world import WorldConfig
    from solonav.utils.io import check_writable, picture_format

    specs = [EpisodeSpec("circle_crossing", "test", i) for i in _case_range("test", 0, args.episodes)]
    picture_format(Path(args.out_dir) / "demo.png", "--out-dir")
    check_writable(Path(args.out_dir) / "demo.gif", "--out-dir")
    runs = [("solo", {}, True), ("orca", {"safety_space": 0.15}, True), ("solo", {}, False),
            ("orca", {"safety_space": 0.0}, False)]
    rows = []
    for policy, options, visible in runs:
        config = WorldConfig(robot=RobotConfig(visible=visible))
        t0 = time.perf_counter()
        results = run_episodes(policy_factory(policy, **options), specs, config, workers=args.workers)
        summary = aggregate([r.metrics for r in results])
        summary.update(policy=policy + (f" ({options['safety_space']})" if options else ""), visible=visible,
                       plan_ms=1000 * sum(r.plan_time for r in results) / len(results),
                       wall_time_s=time.perf_counter() - t0)
        rows.append(summary)
    print(f"CrowdNav circle_crossing, {args.episodes} test cases (paper, SoLo T-DIRL: success 1.00, 10.41 s, "
          "0.0112 invasions/m; CrowdNav ORCA: invisible 0.43 / 10.86 s, visible 0.99 / 12.29 s)")
    header = ("policy", "visible", "success", "collision", "timeout", "time_s", "path_m", "discomfort",
              "invasion/m", "plan_ms")
    print("  ".join(f"{h:>11}" for h in header))
    for r in rows:
        cells = (r["policy"], r["visible"], r["success_rate"], r["collision_rate"], r["timeout_rate"], r["nav_time"],
                 r["path_length"], r["discomfort_freq"], r["invasion_rate"], r["plan_ms"])
        print("  ".join(f"{c:>11.3f}" if isinstance(c, float) else f"{c!s:>11}" for c in cells))
    render = argparse.Namespace(policy="solo", scenario="circle_crossing", split="test", index=args.index,
                                humans=None, visible=True, safety_space=None, model=None, kinematics="holonomic",
                                human_policy=None, config=None, out=str(Path(args.out_dir) / "demo.png"),
                                gif=str(Path(args.out_dir) / "demo.gif"))
    return cmd_render(render)


def cmd_features(args: argparse.Namespace) -> int:
    """Heatmaps of every feature layer and a reward map for one moment of a scenario episode."""
    from solonav.features import FeatureStack, LocalGrid, inputs_from_observation
    from solonav.features.viz import hand_reward, plot_feature_maps
    from solonav.mdp.planning import plan_on_grid
    from solonav.policies import policy_factory
    from solonav.sim.scenarios import make_scene
    from solonav.sim.world import World
    from solonav.utils.io import picture_format

    if args.time < 0:
        raise ConfigError(f"--time must be >= 0, got {args.time}")
    picture_format(args.out, "--out")
    config = _world_config(args)
    world = World(config)
    policy = policy_factory(args.policy, **_policy_options(args))()
    options = {"human_num": args.humans} if args.humans is not None else {}
    scene = make_scene(args.scenario, args.split, args.index, **options)
    obs = world.reset(scene)
    policy.reset(world.episode_info())
    while world.time < args.time - 1e-9 and not world.done:
        obs = world.step(policy.act(obs)).observation
    grid = LocalGrid(args.rows, args.cols or args.rows, args.resolution)
    stack = FeatureStack(grid)
    goal = obs.robot.goal - obs.robot.position
    yaw = float(np.arctan2(goal[1], goal[0])) if args.frame == "goal" else obs.robot.heading
    phi = stack.compute(inputs_from_observation(obs, yaw=yaw))
    reward = hand_reward(phi, stack.spec)
    plan = plan_on_grid(reward, grid.robot_cell).path
    title = (f"{args.scenario} {args.split} case {args.index} at t = {obs.time:.2f} s; "
             f"{grid.rows}x{grid.cols} cells of {grid.resolution} m")
    out = plot_feature_maps(phi, stack.spec, args.out, reward=reward, plan=plan, title=title,
                            reward_label="hand-weighted reward + path")
    print(f"wrote {out}")
    return 0


def cmd_navigate(args: argparse.Namespace) -> int:
    """The three-layer stack on a map: goal ordering, Voronoi global paths, the SoLo local planner."""
    from solonav.planning.map_files import load_map
    from solonav.planning.navigate import navigate, plot_navigation
    from solonav.planning.office import example_map_path
    from solonav.policies import policy_factory
    from solonav.utils.io import picture_format

    if args.humans < 0:
        raise ConfigError(f"--humans must be >= 0, got {args.humans}")
    if args.out:
        picture_format(args.out, "--out")
    occupancy_map = load_map(args.map or example_map_path())
    options = {"model": args.model} if args.model else {}
    policy = policy_factory(args.policy, **options)()
    snaps = 1 if len(args.goals) >= 3 else 2
    try:
        result = navigate(occupancy_map, args.start, args.goals, policy=policy, humans=args.humans, seed=args.seed,
                          snapshots_per_leg=snaps)
    except RuntimeError as exc:  # PlanningError: a goal in an obstacle or unreachable
        raise ConfigError(str(exc)) from None
    summary = result.summary()
    if args.out:
        summary["picture"] = str(plot_navigation(occupancy_map, result, args.out))
    print(json.dumps(summary, indent=2))
    return 0 if result.completed else 1


def build_parser() -> argparse.ArgumentParser:
    from solonav import __version__

    parser = argparse.ArgumentParser(prog="solonav", description=__doc__)
    parser.add_argument("--version", action="version", version=f"solonav {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("eval", help="evaluate a robot policy on scenario cases and print metrics")
    _add_episode_args(p, episodes=500)
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--audit-safety", action="store_true",
                   help="also count the steps whose command the SoLo safety check would change, leaving each "
                        "command as the policy gave it (safety_audit_rate; any policy, e.g. a baseline or solo "
                        "--no-safety)")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("render", help="run one episode and write its trajectory picture (PNG) and animation")
    _add_episode_args(p, episodes=1)
    p.add_argument("--index", type=int, default=0, help="case index")
    p.add_argument("--out", default="out/episode.png", help="PNG path")
    p.add_argument("--gif", default=None, help="GIF (or .mp4) path for an animation")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("features", help="heatmaps of the feature layers and a reward map at one moment")
    _add_episode_args(p, episodes=1)
    p.add_argument("--index", type=int, default=0, help="case index")
    p.add_argument("--time", type=float, default=3.0, help="simulated seconds before the snapshot (s)")
    p.add_argument("--rows", type=int, default=31)
    p.add_argument("--cols", type=int, default=None, help="default: same as --rows")
    p.add_argument("--resolution", type=float, default=0.1, help="cell size (m)")
    p.add_argument("--frame", choices=("goal", "heading"), default="goal",
                   help="grid faces the goal (holonomic robots) or the robot's heading")
    p.add_argument("--out", default="out/features.png")
    p.set_defaults(func=cmd_features)

    p = sub.add_parser("navigate", help="the full stack on a map: goal ordering, global paths, the SoLo planner")
    p.add_argument("--map", default=None, help="map_server YAML (default: the shipped office map)")
    p.add_argument("--start", type=_point, default=(2.0, 7.0), help="X,Y (m)")
    p.add_argument("--goals", type=_point, nargs="+", default=[(17.5, 5.0), (3.75, 11.35), (10.5, 1.0)],
                   help="X,Y X,Y ... (m), visited in the order of least travel")
    p.add_argument("--humans", type=int, default=6, help="social-force pedestrians walking around")
    p.add_argument("--policy", default="solo", choices=("solo", "solo-dirl"))
    p.add_argument("--model", default=None, help="reward model (default: the shipped one)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/navigate.png", help="picture (PNG); empty for none")
    p.set_defaults(func=cmd_navigate)

    p = sub.add_parser("demo", help="the default job: SoLo T-DIRL and ORCA on the circle crossing, with pictures")
    p.add_argument("--episodes", type=int, default=500)
    p.add_argument("--index", type=int, default=0, help="case drawn as PNG and GIF")
    p.add_argument("--out-dir", default="out")
    p.add_argument("--workers", type=int, default=None)
    p.set_defaults(func=cmd_demo)

    from solonav.cli import irl

    irl.register(sub)

    from solonav.cli import demos as demos_cli

    demos_cli.register(sub)

    from solonav.cli.baselines import register as register_baselines

    register_baselines(sub)

    from solonav.cli.benchmark import register as register_benchmark
    from solonav.cli.predict import register as register_predict

    register_benchmark(sub)

    register_predict(sub)

    from solonav.cli.ros import register as register_ros

    register_ros(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one ``solonav`` command (:func:`solonav.cli.common.run_command` says how errors end)."""
    from solonav.cli.ros import strip_remappings

    return run_command(build_parser(), strip_remappings(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
