"""Study: when the safety check steps in (``SafetyConfig.trigger``), on the CrowdNav validation cases only.

    .venv/bin/python scripts/study_safety_trigger.py --triggers 3 2 1.5 1 [--model M] [--objective O]
        [--episodes 100] [--workers 2] [--invisible] [--json out.jsonl]

The check keeps the planner's command unless its predicted gap falls below the margin within ``trigger`` s; the
replacement is still chosen over the whole 3 s horizon. Prints success, collisions, time, overrides, invasions
per m and SVCR for each trigger; docs/studies/safety_check.md.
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


def figures(trigger: float, model: str | None, objective: str, episodes: int, workers: int,
            visible: bool) -> dict:
    """Aggregate figures of the solo policy with ``trigger`` on the first ``episodes`` validation cases."""
    base = LocalPlannerConfig(objective=objective)
    config = replace(base, safety=replace(base.safety, trigger=trigger))
    policy = functools.partial(solo_policy, model, config=config)
    specs = [EpisodeSpec("circle_crossing", "val", i) for i in range(episodes)]
    results = run_episodes(policy, specs, WorldConfig(robot=RobotConfig(visible=visible)), workers=workers)
    summary = aggregate([r.metrics for r in results])
    return {k: summary[k] for k in KEYS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triggers", type=float, nargs="+", default=[3.0, 2.0, 1.5, 1.0])
    parser.add_argument("--model", default=None)
    parser.add_argument("--objective", default="exit")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--invisible", action="store_true")
    parser.add_argument("--json", default=None, help="append one JSON line per trigger here")
    args = parser.parse_args()
    for trigger in args.triggers:
        row = figures(trigger, args.model, args.objective, args.episodes, args.workers, not args.invisible)
        row.update(trigger=trigger, model=args.model, objective=args.objective, visible=not args.invisible)
        print(" ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()), flush=True)
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
