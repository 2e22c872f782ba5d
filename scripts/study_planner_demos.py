"""Can the IRL recover a cost that is known? The hand-set planner as demonstrator, and MEDIRL's view of its paths.

    python scripts/study_planner_demos.py collect OUT --rows 31 --behind 15 --resolution 0.2 \
        --planner '{"lookahead": 1.2, "diagonals": true, "step_cost": 0.25}' --kp 4 \
        --variant 'a0={}' --variant 'a8={"arrival_conflict": -8}' --variant 'a8_free={"arrival_conflict": -8}:free' \
        [--episodes 60] [--invisible]
    solonav train --data OUT/demos --rows 31 --cols 31 --behind 15 --resolution 0.2 \
        --layers goal_distance,obstacles,predicted_trajectories,social_distance,arrival_conflict --out M.pt
    python scripts/study_planner_demos.py likelihood OUT --rows 31 --behind 15 --resolution 0.2 \
        --arrival 0,-2,-8,-32 --scale 1,3

``collect`` records each variant (a hand-set cost over study_handset_grid.py's base weights; ``:free`` without the
safety check; ``:committed`` without it and without replanning inside a grid, :class:`CommittedPlanner`) on the
first EPISODES training cases of circle crossing into OUT/demos, a dataset ``solonav train`` reads.
``likelihood`` prints, per variant, the share of conflict cells along its paths, and the mean log-likelihood of
its training samples under MEDIRL's model (the features at a grid's entry, the cell path to its exit, soft value
iteration over the path's own number of moves) for the hand-set reward ``scale * (goal 1, unknown 1, occupied
0.5, arrival A)``: the weight that explains the demonstrators' paths best is the one MEDIRL is drawn to.
For docs/planning.md, "What the learning sees".
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_handset_grid import BASE_WEIGHTS, CONFLICT, LAYER_NAMES, add_planner_arguments, planner, planner_from_args  # noqa: E402

from solonav.demos.collect import episode_id  # noqa: E402
from solonav.features import FeatureStack  # noqa: E402
from solonav.features.layers import LAYERS  # noqa: E402
from solonav.features.stack import inputs_from_observation  # noqa: E402
from solonav.irl.medirl import SampleBatch, path_log_likelihoods  # noqa: E402
from solonav.irl.samples import load_samples  # noqa: E402
from solonav.mdp import GridMDP  # noqa: E402
from solonav.planning.handset import LinearCost  # noqa: E402
from solonav.sim.recording import DemoDataset, assign_split, record_episode  # noqa: E402
from solonav.sim.scenarios import make_scene  # noqa: E402
from solonav.sim.world import World, scenario_world_config  # noqa: E402
from solonav.utils.workers import worker_pool  # noqa: E402

SCENARIO = "circle_crossing"
EARLY = 5  # path cells after the start counted as "the first second" (1 m at 0.2 m cells)


MODES = ("check", "free", "committed")


def parse_variant(text: str) -> tuple[str, dict, str]:
    """``NAME=WEIGHTS_JSON`` (the check on), ``NAME=WEIGHTS_JSON:free`` (off) or ``...:committed`` (off, and each
    plan followed to the grid's edge: :class:`CommittedPlanner`)."""
    name, _, rest = text.partition("=")
    body, _, mode = rest.rpartition(":") if rest.endswith((":free", ":committed")) else (rest, "", "check")
    weights = json.loads(body or "{}")
    if not name or not isinstance(weights, dict):
        raise SystemExit(f"--variant must be NAME=WEIGHTS_JSON[:free|:committed], got {text!r}")
    return name, weights, mode


class CommittedPlanner:
    """The hand-set planner without replanning: it plans once where it enters a grid (placed as the training cuts
    samples: at the robot, facing the goal) and follows that cell path until it leaves the grid. Its cell paths are
    what a time-free reward on one map can explain, so MEDIRL should recover its cost (a control for the study)."""

    FOLLOW = 2  # cells ahead of the nearest path cell that the controller steers at

    def __init__(self, weights: dict, grid, config) -> None:
        self.inner = planner(weights, grid, False, config)
        self.name, self.grid = "committed", grid
        self.plan_cells: np.ndarray | None = None  # this grid's plan, world points, and how far along it we are
        self.progress = 0
        self.pose = None

    def reset(self, info) -> None:
        self.inner.reset(info)
        self.plan_cells, self.progress = None, 0

    def act(self, observation):
        robot = observation.robot
        if self.plan_cells is None or not self.grid.inside(self.grid.world_to_cell(robot.position[None], self.pose))[0]:
            yaw = float(np.arctan2(*(robot.goal - robot.position)[::-1]))
            inputs = inputs_from_observation(observation, yaw=yaw)
            _, _, plan = self.inner.plan(inputs, robot.goal, robot.v_pref)
            self.pose = inputs.pose
            cells = np.array(plan.path, dtype=float)
            beyond = cells[-1] + (cells[-1] - cells[-2] if len(cells) > 1 else np.array([-1.0, 0.0])) * 2
            self.plan_cells = self.grid.cell_to_world(np.vstack([cells, beyond]), self.pose)  # out past its exit
            self.progress = 0
        ahead = np.linalg.norm(self.plan_cells[self.progress:] - robot.position, axis=1)
        self.progress += int(np.argmin(ahead))
        target = self.plan_cells[min(self.progress + self.FOLLOW, len(self.plan_cells) - 1)]
        return self.inner.controller.command(robot, target, self.inner.info.robot, self.inner.info.time_step)


def record_case(job: tuple) -> tuple:
    """One episode of one variant: (record, dataset split)."""
    name, weights, mode, grid, config, index, visible = job
    world_config = scenario_world_config(SCENARIO)
    world_config = dataclasses.replace(world_config, robot=dataclasses.replace(world_config.robot, visible=visible))
    scene = make_scene(SCENARIO, "train", index)
    meta = {"name": name, "weights": weights, "mode": mode, "grid": dataclasses.asdict(grid),
            "planner": json.loads(json.dumps(dataclasses.asdict(config), default=str))}
    policy = (CommittedPlanner(weights, grid, config) if mode == "committed"
              else planner(weights, grid, mode == "check", config))
    record = record_episode(World(world_config), policy, scene,
                            episode_id=episode_id(name, SCENARIO, "train", index), demonstrator=meta,
                            scenario=SCENARIO, split="train", index=index, known_map=True)
    split = assign_split(int(scene.seed), 0)
    record.meta.update(scenario_options={}, robot_visible=visible, dataset_split=split)
    return record, split


def collect(args: argparse.Namespace) -> None:
    _, grid, config = planner_from_args(args)
    variants = [parse_variant(v) for v in args.variant]
    jobs = [(name, weights, mode, grid, config, i, not args.invisible) for name, weights, mode in variants
            for i in range(args.episodes)]
    dataset = DemoDataset.open(Path(args.out) / "demos", create=True)
    with worker_pool(args.workers) as pool:
        for record, split in pool.imap(record_case, jobs, chunksize=4):
            dataset.add(record, split)
    print(f"{len(jobs)} episodes into {Path(args.out) / 'demos'}")


def likelihood(args: argparse.Namespace) -> None:
    _, grid, _ = planner_from_args(args)
    stack = FeatureStack(grid, [LAYERS[name]() for name in LAYER_NAMES])
    samples = load_samples(DemoDataset.open(Path(args.out) / "demos"), stack, splits=("train",))["train"]
    batch = SampleBatch.from_samples(samples)
    mdp = GridMDP(grid.rows, grid.cols)
    names = sorted({s.demonstrator for s in samples})
    channel = stack.spec.channels.index("arrival_conflict")
    print(f"{len(samples)} training samples; conflict cells (arrival_conflict at the grid's entry) on the paths")
    print("| demonstrator | samples | path cells 1-5 | path cells 6- | whole grid |")
    print("|---|---|---|---|---|")
    for name in names:
        own = [s for s in samples if s.demonstrator == name]
        conflict = [s.features[channel].reshape(-1)[s.path] < CONFLICT for s in own]
        early = np.mean([c[1:1 + EARLY].mean() for c in conflict if len(c) > 1])
        late = np.mean([c[1 + EARLY:].mean() for c in conflict if len(c) > 1 + EARLY])
        grid_share = np.mean([(s.features[channel] < CONFLICT).mean() for s in own])
        print(f"| {name} | {len(own)} | {early:.3f} | {late:.3f} | {grid_share:.3f} |")
    print("\nmean log-likelihood of each demonstrator's paths under the hand-set reward")
    print("| arrival weight | scale | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for arrival in (float(a) for a in args.arrival.split(",")):
        cost = LinearCost({**BASE_WEIGHTS, "arrival_conflict": arrival}, stack.spec.channels)
        maps = np.stack([cost(s.features) for s in samples])
        for scale in (float(s) for s in args.scale.split(",")):
            ll = path_log_likelihoods(mdp, torch.from_numpy(maps * scale), batch).numpy()
            means = [ll[[s.demonstrator == name for s in samples]].mean() for name in names]
            print(f"| {arrival:g} | {scale:g} | " + " | ".join(f"{m:.1f}" for m in means) + " |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("collect", "likelihood"):
        p = sub.add_parser(name)
        p.add_argument("out", help="study folder (its dataset is OUT/demos)")
        add_planner_arguments(p)
    sub.choices["collect"].add_argument("--variant", action="append", required=True,
                                        help="NAME=WEIGHTS_JSON[:free] (repeatable)")
    sub.choices["collect"].add_argument("--episodes", type=int, default=60)
    sub.choices["collect"].add_argument("--invisible", action="store_true")
    sub.choices["collect"].add_argument("--workers", type=int, default=2)
    sub.choices["likelihood"].add_argument("--arrival", default="0,-2,-8,-32")
    sub.choices["likelihood"].add_argument("--scale", default="1,3")
    args = parser.parse_args()
    collect(args) if args.command == "collect" else likelihood(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
