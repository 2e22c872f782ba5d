"""How wide can T-DIRL's ranking margin over DIRL be on our demonstrations?  (docs/studies/irl_margin.md)

    .venv/bin/python scripts/irl_margin_study.py --data out/irl60/demos [--held-out DEMOS] [--parts 1,8]
        [--episodes 100] [--json out/margin.json]

Nine measurements on one dataset (3 x 3 cells of 1 m, the training defaults, seed 0 unless said):

1. ceiling: rankers trained *directly* on the SVCR pairs from everything a sample holds (its 54 feature values,
   its cell visits, its length, the features summed along its path), linear and a 2-layer MLP, picked on
   validation. No reward along a path can use more than this, so their test accuracy bounds any reward's.
2. mixes: T-DIRL against DIRL trained on subsets of the demonstrators (the margin as the mix changes).
3. level: held-out accuracy of the trained T-DIRL and DIRL rewards with a constant c added to every cell. MEDIRL
   never sees c (mu_D - E[mu] sums to zero on every map), the ranking does, and the planner ignores it.
4. scene bias: `--scene-bias` networks over ranking weights, their held-out accuracy, and how the planner does with
   them on the first ``--episodes`` visible validation cases.
5. SVCR thresholds: T-DIRL against DIRL with both sudden-change thresholds halved and doubled (the labels change).
6. grids: the same 3 m x 3 m map in finer cells, T-DIRL against DIRL with bootstrap intervals over the test cases,
   and both in closed loop.
7. pairing: T-DIRL trained on all pairs, on pairs within a case, or on same-start pairs (``--pairing``), and DIRL,
   each ranked on all / within-case / same-start pairs of ``--held-out`` (default: DEMOS' test split).
8. per-cell ceiling and level, on ``--held-out``: the best *linear per-cell* reward for the ranking (a ranker of
   the discounted feature sums along the path and of the discount sum, i.e. r = w . phi + c, trained directly on
   the training pairs, picked on validation) and part 1's rankers of whole samples, against T-DIRL and DIRL at
   their own level and each at the constant level that ranks the held-out pairs best (``eval-irl --best-level``).

9. the robot's own share, on ``--held-out``: every sample relabelled with the sudden changes the *robot* caused
   per metre (its count minus the count in the same grid region and frames of the case replayed without the robot,
   ``eval-irl --label robot-caused``): how the demonstrators rate by it, how well the SVCR itself ranks it, how
   T-DIRL and DIRL (trained on the SVCR) rank it, the rankers of part 8 and a T-DIRL trained on it; and T-DIRL
   against DIRL with every sample ranked by its demonstrator's mean robot-caused rate (the operator's quality).

``--parts 1,8`` runs only those parts.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from solonav.features import FeatureStack, LocalGrid
from solonav.irl.config import TrainConfig
from solonav.irl.medirl import SampleBatch, discounted_returns, distinct_pairs, pair_accuracy
from solonav.irl.ranking import compare_reward_models
from solonav.irl.samples import load_samples
from solonav.irl.svcr import SVCRConfig
from solonav.irl.train import train
from solonav.sim.recording import DemoDataset
from solonav.utils.io import atomic_write_text

GOOD = ("careful", "timid", "sf_polite")
BAD = ("hurried", "reckless", "sf_pushy")
GAMMA = TrainConfig().return_gamma


def accuracy(scores: np.ndarray, samples: list) -> float:
    svcr = np.array([s.svcr for s in samples])
    return 100.0 * pair_accuracy(scores, svcr, distinct_pairs(svcr))


def returns(net, samples: list, level: float = 0.0) -> np.ndarray:
    batch = SampleBatch.from_samples(samples)
    with torch.no_grad():
        return discounted_returns(net(batch.features) + level, batch, GAMMA).numpy()


def sample_vectors(samples: list) -> torch.Tensor:
    rows = []
    for s in samples:
        visits = np.bincount(s.path, minlength=s.features[0].size).astype(float)
        along = (s.features.reshape(len(s.features), -1) * (visits > 0)).sum(axis=1)
        rows.append(np.concatenate([s.features.ravel(), visits, [len(s.path)], along]))
    return torch.tensor(np.array(rows), dtype=torch.float32)


def path_vectors(samples: list) -> torch.Tensor:
    """What a linear per-cell reward r = w . phi + c sees of a sample: sum_t gamma^t phi(s_t) and sum_t gamma^t."""
    rows = []
    for s in samples:
        discounts = GAMMA ** np.arange(len(s.path))
        features = s.features.reshape(len(s.features), -1)[:, s.path]
        rows.append(np.concatenate([(features * discounts).sum(axis=1), [discounts.sum()]]))
    return torch.tensor(np.array(rows), dtype=torch.float32)


def supervised_ranker(splits: dict, hidden: int, seed: int, steps: int = 3000, vectors=None) -> dict:
    """A ranker of whole samples trained on the training pairs with the ranking loss itself; best on validation."""
    x = {k: (vectors or sample_vectors)(v) for k, v in splits.items()}
    mean, std = x["train"].mean(0), x["train"].std(0) + 1e-6
    x = {k: (v - mean) / std for k, v in x.items()}
    svcr = np.array([s.svcr for s in splits["train"]])
    pairs = distinct_pairs(svcr)
    torch.manual_seed(seed)
    width = x["train"].shape[1]
    model = (torch.nn.Sequential(torch.nn.Linear(width, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, hidden),
                                 torch.nn.ReLU(), torch.nn.Linear(hidden, 1)) if hidden else torch.nn.Linear(width, 1))
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-3)
    best = {"val": -1.0}
    for step in range(steps):
        chosen = pairs[np.random.default_rng([seed, step]).integers(len(pairs), size=256)]
        score = model(x["train"]).squeeze(-1)
        i, j = torch.from_numpy(chosen[:, 0]), torch.from_numpy(chosen[:, 1])
        i_better = torch.from_numpy(svcr[chosen[:, 0]] < svcr[chosen[:, 1]])
        loss = F.softplus(torch.where(i_better, score[j] - score[i], score[i] - score[j])).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if (step + 1) % 250 == 0:
            with torch.no_grad():
                scores = {k: model(v).squeeze(-1).numpy() for k, v in x.items()}
            val = accuracy(scores["val"], splits["val"])
            if val > best["val"]:
                best = {"train": accuracy(scores["train"], splits["train"]), "val": val,
                        "test": accuracy(scores["test"], splits["test"]), "step": step + 1}
    return best


def fit(splits: dict, spec, out: Path, **config) -> tuple[object, dict]:
    result = train(splits["train"], splits["val"], spec, TrainConfig(**config), out, progress=False)
    test = accuracy(returns(result.net, splits["test"]), splits["test"]) if splits.get("test") else float("nan")
    return result.net, {"val": 100.0 * result.metrics["val_ranking_accuracy"], "test": test}


def closed_loop(model: Path, episodes: int) -> dict:
    """The SoLo planner with ``model`` on the first visible validation cases (circle crossing)."""
    import dataclasses

    from solonav.eval.metrics import aggregate
    from solonav.eval.runner import EpisodeSpec, run_episodes
    from solonav.policies import policy_factory
    from solonav.sim.world import WorldConfig

    config = WorldConfig()
    config = dataclasses.replace(config, robot=dataclasses.replace(config.robot, visible=True))
    specs = [EpisodeSpec("circle_crossing", "val", i) for i in range(episodes)]
    summary = aggregate([r.metrics for r in run_episodes(policy_factory("solo", model=str(model)), specs, config)])
    return {k: summary[k] for k in ("success_rate", "timeout_rate", "nav_time", "invasion_rate", "svcr")}


def report_margin(what: str, boot: dict) -> None:
    margin = boot["differences"]["tdirl - dirl"]
    print(f"  {what}: " + "  ".join(f"{m} {100 * f['accuracy']:.1f} ({100 * f['ci'][0]:.1f}-{100 * f['ci'][1]:.1f})"
                                   for m, f in boot["models"].items())
          + f"  margin {100 * margin['value']:+.1f} ({100 * margin['ci'][0]:+.1f} to {100 * margin['ci'][1]:+.1f})",
          flush=True)


def robot_caused_part(data: str, held_out: str, held_splits: tuple, stack, tmp: Path, episodes: int) -> dict:
    """Part 9: the robot-caused label (sudden changes minus those of the robot-free replay, per metre)."""
    caused = load_samples(DemoDataset.open(data), stack, label="robot_caused")
    held = [s for v in load_samples(DemoDataset.open(held_out), stack, splits=held_splits).values() for s in v]
    held_caused = [s for v in load_samples(DemoDataset.open(held_out), stack, splits=held_splits,
                                           label="robot_caused").values() for s in v]
    out: dict = {"demonstrators": {}}
    names = np.array([s.demonstrator for s in held])
    plain, label = np.array([s.svcr for s in held]), np.array([s.svcr for s in held_caused])
    print(f"{'demonstrator':<12} {'samples':>7} {'SVCR':>7} {'robot-caused/m':>15} {'share caused != 0':>18}")
    for name in sorted(set(names), key=lambda n: float(label[names == n].mean())):
        mine = names == name
        row = {"samples": int(mine.sum()), "svcr": float(plain[mine].mean()), "robot_caused": float(label[mine].mean()),
               "share_nonzero": float(np.mean(label[mine] != 0))}
        out["demonstrators"][name] = row
        print(f"{name:<12} {row['samples']:>7} {row['svcr']:>7.3f} {row['robot_caused']:>15.3f} "
              f"{100 * row['share_nonzero']:>17.1f}%")
    out["svcr_ranks_robot_caused"] = accuracy(-plain, held_caused)
    print(f"the recorded SVCR as a ranker of the robot-caused label: {out['svcr_ranks_robot_caused']:.1f} %")
    models = {m: tmp / f"svcr_{m}.pt" for m in ("tdirl", "dirl")}
    if not all(path.exists() for path in models.values()):  # part 8 of this run may have trained them
        splits = load_samples(DemoDataset.open(data), stack, splits=("train", "val"))
        for m, path in models.items():
            fit(splits, stack.spec, path, ranking=m == "tdirl")
    boot = compare_reward_models(models, held_out, held_splits, label="robot_caused")
    out["trained_on_svcr"] = {k: boot[k] for k in ("models", "differences")}
    report_margin("T-DIRL and DIRL trained on the SVCR, ranking the robot-caused label", boot)
    ranked = {"train": caused["train"], "val": caused["val"], "test": held_caused}
    for key, text, hidden, vectors in (("linear_ranker", "linear per-cell reward", 0, path_vectors),
                                       ("sample_linear", "linear ranker of whole samples", 0, None),
                                       ("sample_mlp64", "MLP ranker of whole samples", 64, None)):
        out[key] = [supervised_ranker(ranked, hidden, seed, vectors=vectors) for seed in (0, 1)]
        print(f"{text} trained on the robot-caused label (train / val / test %): " + ", ".join(
            f"{c['train']:.1f} / {c['val']:.1f} / {c['test']:.1f}" for c in out[key]), flush=True)
    net, fitted = fit({**caused, "test": held_caused}, stack.spec, tmp / "caused_tdirl.pt")
    out["tdirl_trained_on_robot_caused"] = fitted
    print(f"T-DIRL trained on the robot-caused label (val / test %): {fitted['val']:.1f} / {fitted['test']:.1f}",
          flush=True)
    # The operator's quality instead of the segment's count: every sample ranked by its demonstrator's mean
    # robot-caused rate (T-REX's setting: demonstrations ranked by who made them), on two grids.
    out["operator_quality"] = {}
    print("ranked by the operator's quality (each demonstrator's mean robot-caused rate, eval-irl --label operator):")
    boot = compare_reward_models(models, held_out, held_splits, label="operator")
    out["operator_quality"]["trained_on_svcr_3x3"] = {k: boot[k] for k in ("models", "differences")}
    report_margin("T-DIRL and DIRL trained on the SVCR (3 x 3)", boot)
    for rows in (3, 6):
        grid_stack = FeatureStack(LocalGrid(rows, rows, 3.0 / rows))
        by_operator = load_samples(DemoDataset.open(data), grid_stack, splits=("train", "val"), label="operator")
        paths = {m: tmp / f"operator_{rows}_{m}.pt" for m in ("tdirl", "dirl")}
        for m, path in paths.items():
            fit(by_operator, grid_stack.spec, path, ranking=m == "tdirl")
        boot = compare_reward_models(paths, held_out, held_splits, label="operator")
        key = f"trained_on_operator_{rows}x{rows}"
        out["operator_quality"][key] = {k: boot[k] for k in ("models", "differences")}
        report_margin(f"T-DIRL and DIRL trained on it ({rows} x {rows} @ {3 / rows:.2g} m)", boot)
        if episodes:
            out["operator_quality"][key]["closed_loop"] = {m: closed_loop(path, episodes) for m, path in paths.items()}
            for m, figures in out["operator_quality"][key]["closed_loop"].items():
                print(f"    {m} in closed loop: " + ", ".join(f"{k} {v:.3f}" for k, v in figures.items()), flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="demonstration dataset (scripts/irl_pipeline.sh)")
    parser.add_argument("--episodes", type=int, default=100, help="validation cases for the closed-loop runs")
    parser.add_argument("--held-out", default=None,
                        help="parts 7, 8 and 9: a dataset never trained on, ranked whole (e.g. demonstrations on "
                             "CrowdNav test cases); default: DEMOS' test split")
    parser.add_argument("--json", default=None, help="also write every figure to this JSON file")
    parser.add_argument("--parts", default="1,2,3,4,5,6,7,8,9", help="which parts to run, e.g. 1,8")
    args = parser.parse_args(argv)
    parts = {int(p) for p in args.parts.split(",")}
    torch.set_num_threads(1)  # as `solonav train`: the same figures as the shipped models' runs
    stack = FeatureStack(LocalGrid(3, 3, 1.0))
    splits = load_samples(DemoDataset.open(args.data), stack)
    report: dict = {"data": args.data, "samples": {k: len(v) for k, v in splits.items()}}
    with tempfile.TemporaryDirectory(prefix="margin-") as scratch:  # the study's models, gone when it ends
        _run_parts(args, parts, stack, splits, report, Path(scratch))
    if args.json:
        atomic_write_text(Path(args.json), json.dumps(report, indent=2, default=str))
    return 0


def _run_parts(args: argparse.Namespace, parts: set[int], stack: FeatureStack, splits: dict, report: dict,
               tmp: Path) -> None:
    """The study's parts ``parts``, their figures printed and put into ``report``."""
    dataset = DemoDataset.open(args.data)
    held_out, held_splits = (args.held_out, ("train", "val", "test")) if args.held_out else (args.data, ("test",))

    if 1 in parts:
        print("## 1. ceiling: rankers trained directly on the pairs (train / val / test %)")
        report["ceiling"] = {}
        for name, hidden in (("linear", 0), ("mlp64", 64)):
            for seed in (0, 1):
                best = supervised_ranker(splits, hidden, seed)
                report["ceiling"][f"{name} seed {seed}"] = best
                print(f"{name:7s} seed {seed}: {best['train']:.1f} / {best['val']:.1f} / {best['test']:.1f}",
                      flush=True)

    if 2 in parts:
        print("## 2. demonstrator mixes: T-DIRL vs DIRL (val / test %)")
        report["mixes"] = {}
        everyone = sorted({s.demonstrator for s in splits["train"]})
        mixes = (("all 8", everyone), ("3 good", GOOD), ("3 bad", BAD), ("3 bad + careful", (*BAD, "careful")))
        for label, names in mixes:
            subset = {k: [s for s in v if s.demonstrator in names] for k, v in splits.items()}
            row = {m: fit(subset, stack.spec, tmp / f"{m}.pt", ranking=m == "tdirl")[1] for m in ("tdirl", "dirl")}
            report["mixes"][label] = row
            print(f"{label:16s} T-DIRL {row['tdirl']['val']:.1f} / {row['tdirl']['test']:.1f}   "
                  f"DIRL {row['dirl']['val']:.1f} / {row['dirl']['test']:.1f}", flush=True)

    if 3 in parts:
        print("## 3. reward level: held-out test accuracy with c added to every cell")
        levels = (-3.0, -1.0, -0.5, 0.0, 0.5, 1.0, 3.0)
        report["level"] = {}
        for m in ("tdirl", "dirl"):
            net, _ = fit(splits, stack.spec, tmp / f"{m}.pt", ranking=m == "tdirl")
            row = {c: accuracy(returns(net, splits["test"], c), splits["test"]) for c in levels}
            report["level"][m] = row
            print(f"{m:6s} " + "  ".join(f"{c:+.1f}: {a:.1f}" for c, a in row.items()), flush=True)

    if 4 in parts:
        print(f"## 4. scene bias: accuracy (val / test %) and the planner on {args.episodes} visible validation cases")
        report["scene_bias"] = {}
        for weight in (0.0, 10.0, 30.0, 100.0):
            path = tmp / f"scene_bias_{weight:g}.pt"
            _, acc = fit(splits, stack.spec, path, scene_bias=True, ranking=weight > 0, ranking_weight=weight)
            planner = closed_loop(path, args.episodes)
            report["scene_bias"][f"{weight:g}"] = {**acc, **planner}
            print(f"weight {weight:5g}: {acc['val']:.1f} / {acc['test']:.1f}  success {planner['success_rate']:.2f} "
                  f"timeouts {planner['timeout_rate']:.2f} time {planner['nav_time']:.2f} s "
                  f"invasion {planner['invasion_rate']:.3f}/m SVCR {planner['svcr']:.3f}", flush=True)
    if 5 in parts:
        print("## 5. SVCR thresholds (x 2 m/s^2 and 4 rad/s^2): share of zero-SVCR training samples, test accuracy")
        report["thresholds"] = {}
        for scale in (0.5, 1.0, 2.0):
            default = SVCRConfig()
            thresholds = SVCRConfig(accel_threshold=default.accel_threshold * scale,
                                    angular_accel_threshold=default.angular_accel_threshold * scale)
            relabelled = load_samples(dataset, stack, thresholds)
            zero = float(np.mean([s.svcr == 0 for s in relabelled["train"]]))
            row = {m: fit(relabelled, stack.spec, tmp / f"{m}.pt", ranking=m == "tdirl")[1]["test"]
                   for m in ("tdirl", "dirl")}
            report["thresholds"][f"{scale:g}"] = {"zero_share": zero, **row}
            print(f"x {scale:g}: zero {zero:.2f}  T-DIRL {row['tdirl']:.1f}  DIRL {row['dirl']:.1f}", flush=True)
    if 6 in parts:
        print("## 6. grids of 3 m x 3 m: test accuracy (95 % interval over cases), T-DIRL - DIRL, and in closed loop")
        report["grids"] = {}
        for rows in (3, 6, 9):
            grid_stack = FeatureStack(LocalGrid(rows, rows, 3.0 / rows))
            cut = splits if rows == 3 else load_samples(dataset, grid_stack)
            paths = {m: tmp / f"grid{rows}_{m}.pt" for m in ("tdirl", "dirl")}
            for m, path in paths.items():
                fit(cut, grid_stack.spec, path, ranking=m == "tdirl")
            boot = compare_reward_models(paths, args.data, ("test",))
            row = {"models": boot["models"], "margin": boot["differences"]["tdirl - dirl"],
                   "closed_loop": {m: closed_loop(path, args.episodes) for m, path in paths.items()}}
            report["grids"][f"{rows}x{rows}"] = row
            text = "  ".join(f"{m} {100 * f['accuracy']:.1f} ({100 * f['ci'][0]:.1f}-{100 * f['ci'][1]:.1f})"
                             for m, f in row["models"].items())
            loop = "  ".join(f"{m}: invasion {c['invasion_rate']:.3f}/m SVCR {c['svcr']:.3f} "
                             f"success {c['success_rate']:.2f}" for m, c in row["closed_loop"].items())
            margin = row["margin"]
            print(f"{rows}x{rows} @ {3 / rows:.2f} m: {text}  margin {100 * margin['value']:+.1f} "
                  f"({100 * margin['ci'][0]:+.1f} to {100 * margin['ci'][1]:+.1f});  {loop}", flush=True)
    if 7 in parts:
        print("## 7. training pairs: test accuracy (95 % interval over cases) on all / case / start pairs of "
              f"{held_out}")
        report["pairing"] = {}
        models = {"dirl": tmp / "pair_dirl.pt"}
        fit(splits, stack.spec, models["dirl"], ranking=False)
        for pairing in ("all", "case", "start"):
            models[f"tdirl-{pairing}"] = tmp / f"pair_tdirl_{pairing}.pt"
            fit(splits, stack.spec, models[f"tdirl-{pairing}"], pairing=pairing)
        for pairing in ("all", "case", "start"):
            boot = compare_reward_models(models, held_out, held_splits, pairing=pairing)
            report["pairing"][pairing] = boot["models"]
            print(f"{pairing:5s} pairs: " + "  ".join(
                f"{m} {100 * f['accuracy']:.1f} ({100 * f['ci'][0]:.1f}-{100 * f['ci'][1]:.1f})"
                for m, f in boot["models"].items()) + f"  [{boot['models']['dirl']['pairs']} pairs]", flush=True)
    if 8 in parts:
        print(f"## 8. per-cell ceiling and level on {held_out}: accuracy (95 % interval over cases)")
        held = load_samples(DemoDataset.open(held_out), stack, splits=held_splits)
        ranked = {"train": splits["train"], "val": splits["val"], "test": [s for v in held.values() for s in v]}
        report["per_cell"] = {}
        for key, label, hidden, vectors in (
                ("linear_ranker", "linear per-cell reward trained on the ranking alone", 0, path_vectors),
                ("sample_linear", "part 1's linear ranker of whole samples", 0, None),
                ("sample_mlp64", "part 1's MLP ranker of whole samples", 64, None)):
            ceiling = [supervised_ranker(ranked, hidden, seed, vectors=vectors) for seed in (0, 1)]
            report["per_cell"][key] = ceiling
            print(f"{label} (train / val / test %): " + ", ".join(
                f"{c['train']:.1f} / {c['val']:.1f} / {c['test']:.1f}" for c in ceiling), flush=True)
        lengths = path_vectors(ranked["test"])[:, -1].numpy()
        shorter, longer = accuracy(-lengths, ranked["test"]), accuracy(lengths, ranked["test"])
        report["per_cell"]["path_length_alone"] = shorter + (100.0 - shorter - longer) / 2  # ties: a coin toss
        print(f"the path's length alone, shorter = better, equal lengths a coin toss: "
              f"{report['per_cell']['path_length_alone']:.1f} %", flush=True)
        models = {m: tmp / f"svcr_{m}.pt" for m in ("tdirl", "dirl")}
        for m, path in models.items():
            fit(splits, stack.spec, path, ranking=m == "tdirl")
        for best in (False, True):
            boot = compare_reward_models(models, held_out, held_splits, best_levels=best)
            key = "best_level" if best else "own_level"
            report["per_cell"][key] = {k: boot[k] for k in ("models", "differences", "reward_levels") if k in boot}
            margin = boot["differences"]["tdirl - dirl"]
            figures = "  ".join(f"{m} {100 * f['accuracy']:.1f} ({100 * f['ci'][0]:.1f}-{100 * f['ci'][1]:.1f})"
                                + (f" at level {boot['reward_levels'][m]:+.2f}" if best else "")
                                for m, f in boot["models"].items())
            low, high = margin["ci"]
            print(f"{key:10s}: {figures}  margin {100 * margin['value']:+.1f} ({100 * low:+.1f} to {100 * high:+.1f})",
                  flush=True)
    if 9 in parts:
        print(f"## 9. the robot's own share, on {held_out}: samples ranked by the sudden changes the robot caused")
        report["robot_caused"] = robot_caused_part(args.data, held_out, held_splits, stack, tmp, args.episodes)


if __name__ == "__main__":
    sys.exit(main())
