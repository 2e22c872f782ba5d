"""Study: the safety check's settings (``SafetyConfig`` fields) in closed loop, never on the test cases.

    .venv/bin/python scripts/study_safety.py --variants '[{}, {"trigger": 1.0}]' [--model M] [--objective O]
        [--split val] [--start 0] [--episodes 100] [--kinematics unicycle] [--invisible] [--workers 2]
        [--json out.jsonl]

Each variant is a dict of ``SafetyConfig`` fields over the defaults ({} is the default check). It runs the solo
policy on the cases and prints success, collisions, timeouts, time, overrides, invasions per m and SVCR
(docs/studies/safety_check.md). ``--split test`` is refused: settings are chosen on validation and training cases.
"""

from __future__ import annotations

import argparse
import functools
import json
from dataclasses import replace

from solonav.eval.metrics import aggregate
from solonav.eval.runner import EpisodeSpec, run_episodes
from solonav.planning.local_planner import LocalPlannerConfig, solo_policy
from solonav.sim.robot import RobotConfig
from solonav.sim.world import WorldConfig

KEYS = ("success_rate", "collision_rate", "timeout_rate", "nav_time", "invasion_rate", "svcr",
        "safety_override_rate")


def figures(variant: dict, args: argparse.Namespace) -> dict:
    """Aggregate figures of the solo policy with the check's fields ``variant`` on the chosen cases."""
    base = LocalPlannerConfig(objective=args.objective, **json.loads(args.planner))
    config = replace(base, safety=replace(base.safety, **variant))
    policy = functools.partial(solo_policy, args.model, config=config)
    specs = [EpisodeSpec("circle_crossing", args.split, i) for i in range(args.start, args.start + args.episodes)]
    visible = not args.invisible
    robot = RobotConfig.fetch(visible) if args.kinematics == "unicycle" else RobotConfig(visible=visible)
    results = run_episodes(policy, specs, WorldConfig(robot=robot), workers=args.workers)
    summary = aggregate([r.metrics for r in results])
    return {k: summary[k] for k in KEYS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", default="[{}]", help="JSON list of dicts of SafetyConfig fields")
    parser.add_argument("--planner", default="{}", help="JSON dict of LocalPlannerConfig fields (not safety)")
    parser.add_argument("--model", default=None)
    parser.add_argument("--objective", default="exit")
    parser.add_argument("--split", choices=("val", "train"), default="val")
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--kinematics", choices=("holonomic", "unicycle"), default="holonomic")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--invisible", action="store_true")
    parser.add_argument("--json", default=None, help="append one JSON line per variant here")
    args = parser.parse_args()
    for variant in json.loads(args.variants):
        row = figures(variant, args)
        row.update(variant=variant, planner=json.loads(args.planner), model=args.model, objective=args.objective,
                   split=args.split, start=args.start, episodes=args.episodes, kinematics=args.kinematics,
                   visible=not args.invisible)
        print(" ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()), flush=True)
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
