"""A hand-set linear cost on any grid and any layers, with and without the safety check: what a grid can do.

    python scripts/study_handset_grid.py --rows 61 --cols 61 --behind 30 --resolution 0.1 \
        --weights '{"arrival_conflict": -8}' [--planner '{"lookahead": 1.2, "diagonals": true}'] [--kp 4] \
        [--invisible] [--split val --episodes 100] [--workers 2]

The SoLo planner (exit objective) on ``reward = - sum_k w_k phi_k`` over the five layers (the paper's four and
``arrival_conflict``); the weights not given are goal_distance 1, unknown 1, occupied 0.5, the rest 0. Runs the
cases twice, without the check (with ``--audit-safety``'s count) and with it, and prints one Markdown row. No
model is trained or shipped: this measures the grid and the cost, for docs/planning.md's grid study.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json

from solonav.eval.benchmark import world_config
from solonav.eval.metrics import aggregate
from solonav.eval.runner import EpisodeSpec, run_episodes
from solonav.eval.tables import fmt
from solonav.features import FeatureStack, LocalGrid
from solonav.features.layers import LAYERS
from solonav.planning.controller import ControllerConfig, PIDGains
from solonav.planning.handset import handset_policy
from solonav.planning.local_planner import LocalPlannerConfig, SoloPlanner

LAYER_NAMES = ("goal_distance", "obstacles", "predicted_trajectories", "social_distance", "arrival_conflict")
CONFLICT = -0.5  # arrival_conflict is -1 on a conflict and 0 where there is none: below this, a conflict cell
BASE_WEIGHTS = {"goal_distance": 1.0, "free": 0.0, "unknown": 1.0, "occupied": 0.5, "predicted_path": 0.0,
                "social_distance": 0.0, "arrival_conflict": 0.0}


def planner(weights: dict, grid: LocalGrid, safety: bool, config: LocalPlannerConfig | None = None) -> SoloPlanner:
    """The SoLo planner (``config``, default the shipped one's) on the hand-set cost ``weights`` (over BASE_WEIGHTS)
    of the five layers on ``grid``."""
    spec = FeatureStack(grid, [LAYERS[name]() for name in LAYER_NAMES]).spec
    return handset_policy({**BASE_WEIGHTS, **weights}, safety, spec=spec, config=config)


def add_planner_arguments(parser: argparse.ArgumentParser) -> None:
    """The grid, the cost's weights and the planner's settings (for this script and study_plan_following.py)."""
    parser.add_argument("--rows", type=int, default=3)
    parser.add_argument("--cols", type=int, default=None)
    parser.add_argument("--behind", type=int, default=0, help="rows of the grid behind the robot")
    parser.add_argument("--resolution", type=float, default=1.0)
    parser.add_argument("--weights", default="{}", help="JSON: cost weight by channel, over the base weights")
    parser.add_argument("--planner", default="{}", help="JSON: LocalPlannerConfig fields, e.g. '{\"lookahead\": 1}'")
    parser.add_argument("--kp", type=float, default=None, help="the position controller's proportional gain")


def planner_from_args(args: argparse.Namespace) -> tuple[dict, LocalGrid, LocalPlannerConfig]:
    """The weights, grid and planner settings :func:`add_planner_arguments` read (a bad setting exits naming it)."""
    grid = LocalGrid(args.rows, args.cols or args.rows, args.resolution, args.behind)
    try:
        config = LocalPlannerConfig(**json.loads(args.planner))
    except TypeError as error:  # an unknown field
        raise SystemExit(f"--planner {args.planner}: {error}") from None
    if args.kp is not None:
        config = dataclasses.replace(config, controller=ControllerConfig(position=PIDGains(args.kp, 0.0, 0.1)))
    return json.loads(args.weights), grid, config


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_planner_arguments(parser)
    parser.add_argument("--invisible", action="store_true", help="the robot invisible to the people")
    parser.add_argument("--split", default="val")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    weights, grid, config = planner_from_args(args)
    specs = [EpisodeSpec("circle_crossing", args.split, i) for i in range(args.episodes)]
    setting = "invisible" if args.invisible else "visible"
    runs = {}
    for safety in (False, True):
        results = run_episodes(functools.partial(planner, weights, grid, safety, config), specs, world_config(setting),
                               workers=args.workers, audit_safety=not safety)
        runs[safety] = aggregate([r.metrics for r in results])
    free, checked = runs[False], runs[True]
    print("| weights | grid | robot | check: success / time / invasion / SVCR / overrides | "
          "no check: success / time / audit |")
    print("|---|---|---|---|---|")
    settings = "".join(f", {key} {value}" for key, value in json.loads(args.planner).items())
    settings += f", kp {args.kp:g}" if args.kp is not None else ""
    print(f"| {json.dumps(weights)} | {grid.rows} x {grid.cols} of {grid.resolution:g} m, {grid.behind} rows behind"
          f"{settings} | {setting} | {fmt(checked['success_rate'], 2)} / {fmt(checked['nav_time'], 2)} s / "
          f"{fmt(checked['invasion_rate'])} / {fmt(checked['svcr'])} / {fmt(checked['safety_override_rate'], 2)} | "
          f"{fmt(free['success_rate'], 2)} / {fmt(free['nav_time'], 2)} s / {fmt(free['safety_audit_rate'], 2)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
