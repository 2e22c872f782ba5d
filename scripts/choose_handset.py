"""Choose the hand-set cost's weights (solonav.planning.handset) on the CrowdNav validation cases only.

    .venv/bin/python scripts/choose_handset.py [--episodes 100] [--workers 2] [--passes 2] [--json out.json]
    .venv/bin/python scripts/choose_handset.py --weights '{"unknown": 1, ...}' [--invisible]   (one candidate)

A coordinate search from a starting point: ``goal_distance`` is fixed at 1 and ``free`` at 0 (the planner
normalises each reward map by its spread, and free + unknown + occupied = 1 on every cell, so neither carries
information); each of the other weights in turn takes each value of its list, the others held, and the best
candidate so far is kept. Every candidate runs the first ``--episodes`` visible validation cases (circle
crossing) twice, with the safety check and without it. Criterion, lexicographic: success with the check (highest),
then collisions without the check (fewest), then time with the check (rounded to 0.1 s, lowest), then invasions
per metre with the check (lowest). Prints every candidate's figures and the choice; docs/studies/handset_cost.md.
"""

from __future__ import annotations

import argparse
import functools
import json
import time

from solonav.eval.metrics import aggregate
from solonav.eval.runner import EpisodeSpec, run_episodes
from solonav.planning.handset import handset_policy, handset_spec
from solonav.sim.robot import RobotConfig
from solonav.sim.world import WorldConfig

START = {"goal_distance": 1.0, "free": 0.0, "unknown": 0.5, "occupied": 2.0, "predicted_path": -1.0,
         "social_distance": -4.0}
GRID = {  # the values each searched weight takes, in search order
    "social_distance": [0.0, -2.0, -4.0, -8.0, -16.0],
    "predicted_path": [0.0, -0.5, -1.0, -2.0, -4.0],
    "occupied": [0.5, 1.0, 2.0, 4.0, 8.0],
    "unknown": [0.0, 0.5, 1.0, 2.0],
}
KEYS = ("success_rate", "collision_rate", "timeout_rate", "nav_time", "invasion_rate", "safety_override_rate")


def evaluate(weights: dict[str, float], episodes: int, workers: int, visible: bool = True,
             objective: str | None = None) -> dict[str, dict]:
    """The aggregate figures of one candidate on the validation cases, with the safety check ("on") and without,
    under the planner's default objective or ``objective``."""
    channels = handset_spec().channels
    w = tuple(weights[c] for c in channels)
    specs = [EpisodeSpec("circle_crossing", "val", i) for i in range(episodes)]
    config = WorldConfig(robot=RobotConfig(visible=visible))
    figures = {}
    for label, safety in (("on", True), ("off", False)):
        policy = functools.partial(handset_policy, w, safety, objective=objective)
        results = run_episodes(policy, specs, config, workers=workers)
        summary = aggregate([r.metrics for r in results])
        figures[label] = {k: summary[k] for k in KEYS}
    return figures


def criterion(figures: dict[str, dict]) -> tuple:
    """Lower is better: -success (check on), collisions (check off), time (on, 0.1 s), invasions per m (on)."""
    on, off = figures["on"], figures["off"]
    nav = on["nav_time"] if on["nav_time"] is not None else float("inf")
    return (-on["success_rate"], off["collision_rate"], round(nav, 1), on["invasion_rate"])


def _line(weights: dict[str, float], figures: dict[str, dict]) -> str:
    def fmt(v):
        return "-" if v is None else f"{v:.3f}"

    w = " ".join(f"{k}={v:g}" for k, v in weights.items() if k in GRID)
    on, off = figures["on"], figures["off"]
    return (f"{w:<70} on: succ {fmt(on['success_rate'])} coll {fmt(on['collision_rate'])} time "
            f"{fmt(on['nav_time'])} inv {fmt(on['invasion_rate'])} override {fmt(on['safety_override_rate'])} | "
            f"off: succ {fmt(off['success_rate'])} coll {fmt(off['collision_rate'])} time {fmt(off['nav_time'])} "
            f"inv {fmt(off['invasion_rate'])}")


def search(episodes: int, workers: int, passes: int) -> tuple[dict[str, float], list[dict]]:
    """Coordinate search from START over GRID; returns the best weights and every candidate evaluated."""
    seen: dict[tuple, dict] = {}
    best = dict(START)

    def run(weights: dict[str, float]) -> dict:
        key = tuple(sorted(weights.items()))
        if key not in seen:
            t0 = time.time()
            seen[key] = {"weights": dict(weights), "figures": evaluate(weights, episodes, workers)}
            print(_line(weights, seen[key]["figures"]), f"({time.time() - t0:.0f} s)", flush=True)
        return seen[key]

    for _ in range(passes):
        before = dict(best)
        for name, values in GRID.items():
            for value in values:
                candidate = run({**best, name: value})
                if criterion(candidate["figures"]) < criterion(run(best)["figures"]):
                    best = dict(candidate["weights"])
        if best == before:
            break
    return best, list(seen.values())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=100, help="validation cases 0..N-1 (at most 100)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--passes", type=int, default=2, help="coordinate passes at most (stops when one changes nothing)")
    p.add_argument("--json", default=None, help="write every candidate and the choice here")
    p.add_argument("--weights", default=None, help="no search: evaluate these weights (JSON, by channel; the rest "
                   "from the search's start)")
    p.add_argument("--invisible", action="store_true", help="with --weights: the robot invisible to the people")
    p.add_argument("--objective", default=None, choices=("exit", "horizon", "space_time"),
                   help="with --weights: the planning objective (default: the planner's, exit)")
    args = p.parse_args()
    if args.weights is not None:
        weights = {**START, **json.loads(args.weights)}
        figures = evaluate(weights, args.episodes, args.workers, visible=not args.invisible, objective=args.objective)
        print(_line(weights, figures), "invisible" if args.invisible else "visible", args.objective or "exit")
        return
    best, candidates = search(args.episodes, args.workers, args.passes)
    chosen = next(c for c in candidates if c["weights"] == best)
    print("chosen:", json.dumps(best))
    print(_line(best, chosen["figures"]))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"chosen": best, "candidates": candidates, "episodes": args.episodes}, f, indent=1)


if __name__ == "__main__":
    main()
