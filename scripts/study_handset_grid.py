"""A hand-set linear cost on any grid and any layers, with and without the safety check: what a grid can do.

    python scripts/study_handset_grid.py --rows 61 --cols 61 --behind 30 --resolution 0.1 \
        --weights '{"arrival_conflict": -8}' [--invisible] [--split val --episodes 100] [--workers 2]

The SoLo planner (exit objective) on ``reward = - sum_k w_k phi_k`` over the five layers (the paper's four and
``arrival_conflict``); the weights not given are goal_distance 1, unknown 1, occupied 0.5, the rest 0. Runs the
cases twice, without the check (with ``--audit-safety``'s count) and with it, and prints one Markdown row. No
model is trained or shipped: this measures the grid and the cost, for docs/planning.md's grid study.
"""

from __future__ import annotations

import argparse
import functools
import json

from solonav.eval.benchmark import world_config
from solonav.eval.metrics import aggregate
from solonav.eval.runner import EpisodeSpec, run_episodes
from solonav.eval.tables import fmt
from solonav.features import FeatureStack, LocalGrid
from solonav.features.layers import LAYERS
from solonav.planning.handset import handset_policy
from solonav.planning.local_planner import SoloPlanner

LAYER_NAMES = ("goal_distance", "obstacles", "predicted_trajectories", "social_distance", "arrival_conflict")
BASE_WEIGHTS = {"goal_distance": 1.0, "free": 0.0, "unknown": 1.0, "occupied": 0.5, "predicted_path": 0.0,
                "social_distance": 0.0, "arrival_conflict": 0.0}


def planner(weights: dict, grid: LocalGrid, safety: bool) -> SoloPlanner:
    """The SoLo planner on the hand-set cost ``weights`` (over BASE_WEIGHTS) of the five layers on ``grid``."""
    spec = FeatureStack(grid, [LAYERS[name]() for name in LAYER_NAMES]).spec
    return handset_policy({**BASE_WEIGHTS, **weights}, safety, spec=spec)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=3)
    parser.add_argument("--cols", type=int, default=None)
    parser.add_argument("--behind", type=int, default=0, help="rows of the grid behind the robot")
    parser.add_argument("--resolution", type=float, default=1.0)
    parser.add_argument("--weights", default="{}", help="JSON: cost weight by channel, over the base weights")
    parser.add_argument("--invisible", action="store_true", help="the robot invisible to the people")
    parser.add_argument("--split", default="val")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    grid = LocalGrid(args.rows, args.cols or args.rows, args.resolution, args.behind)
    weights = json.loads(args.weights)
    specs = [EpisodeSpec("circle_crossing", args.split, i) for i in range(args.episodes)]
    setting = "invisible" if args.invisible else "visible"
    runs = {}
    for safety in (False, True):
        results = run_episodes(functools.partial(planner, weights, grid, safety), specs, world_config(setting),
                               workers=args.workers, audit_safety=not safety)
        runs[safety] = aggregate([r.metrics for r in results])
    free, checked = runs[False], runs[True]
    print("| weights | grid | robot | check: success / time / invasion / SVCR / overrides | "
          "no check: success / time / audit |")
    print("|---|---|---|---|---|")
    print(f"| {json.dumps(weights)} | {grid.rows} x {grid.cols} of {grid.resolution:g} m, {grid.behind} rows behind "
          f"| {setting} | {fmt(checked['success_rate'], 2)} / {fmt(checked['nav_time'], 2)} s / "
          f"{fmt(checked['invasion_rate'])} / {fmt(checked['svcr'])} / {fmt(checked['safety_override_rate'], 2)} | "
          f"{fmt(free['success_rate'], 2)} / {fmt(free['nav_time'], 2)} s / {fmt(free['safety_audit_rate'], 2)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
