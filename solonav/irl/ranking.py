"""How a learned reward ranks demonstrations (the paper's Table III), and the demonstrations' own SVCR.

A held-out pair is *correct* when the demonstration with the worse (higher) SVCR gets the lower discounted
cumulative reward along its cell path; accuracy is the fraction of correct pairs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solonav.utils.validation import ConfigError, check_in

SPLITS = ("train", "val", "test")


@dataclass
class RankedModel:
    """A reward model with a dataset's samples cut on its own grid: what ranking it needs, loaded once."""

    path: str
    net: object
    record: dict
    grid: object
    samples: list
    dataset_problems: list
    splits: tuple[str, ...]
    data: str

    @property
    def return_gamma(self) -> float:
        return (self.record.get("train_config") or {}).get("return_gamma", 0.95)


def load_for_ranking(model_path: str | Path, data: str | Path, splits: Sequence[str] = ("test",),
                     label: str = "svcr") -> RankedModel:
    """Load a reward model (refused if its grid or features differ from this code's) and the samples of a
    dataset's ``splits`` cut on its grid, ranked by ``label`` (:func:`~solonav.irl.samples.load_samples`: the
    SVCR, the sudden changes the robot caused per metre, or the operator's quality over all the ``splits``)."""
    from solonav.features import FeatureStack
    from solonav.features.stack import FeatureSpec
    from solonav.irl.model import load_reward_model
    from solonav.irl.samples import LABEL_CHOICES, load_samples, operator_labels
    from solonav.sim.recording import DemoDataset

    check_in("label", label, LABEL_CHOICES)
    for split in splits:
        if split not in SPLITS:
            raise ConfigError(f"split must be one of {list(SPLITS)}, got {split!r}")
    net, record = load_reward_model(model_path)
    stack = FeatureStack.from_spec(FeatureSpec.from_dict(record["feature_spec"]))  # the model's own layers
    dataset = DemoDataset.open(data)
    per_split = load_samples(dataset, stack, splits=tuple(splits), label="robot_caused" if label == "operator"
                             else label)
    samples = [s for split in splits for s in per_split[split]]
    if label == "operator":  # the demonstrators' quality over all the samples ranked, not split by split
        samples = operator_labels(samples)
    if not samples:
        raise ConfigError(f"no {'/'.join(splits)} samples in {data}")
    return RankedModel(str(model_path), net, record, stack.grid, samples, list(dataset.problems), tuple(splits),
                       str(data))


def ranking_metrics(model: RankedModel) -> dict:
    """A loaded model's ranking accuracy (all distinct pairs), per-move likelihood and expected value difference
    of its samples.

    The value difference of a demonstration is how far its discounted return falls below the best path of the
    same number of moves from its start under the learned reward; ``value_difference_per_spread`` divides each
    by its map's reward spread (max - min), so that rewards of different scales compare. ``demonstrators``: both
    per demonstrator (lowest mean SVCR first): which demonstrators the reward regards as the least optimal.
    """
    import torch

    from solonav.irl.medirl import SampleBatch, value_differences
    from solonav.irl.train import evaluate
    from solonav.mdp import GridMDP

    batch = SampleBatch.from_samples(model.samples)
    out = evaluate(model.net, GridMDP(model.grid.rows, model.grid.cols), batch, model.return_gamma)
    with torch.no_grad():
        reward = model.net(batch.features).double()
    evd = value_differences(reward, batch, model.return_gamma)
    flat = reward.reshape(len(batch), -1)
    per_spread = (evd / (flat.amax(-1) - flat.amin(-1)).clamp(min=1e-12)).numpy()
    svcr = batch.svcr.numpy()
    out.update(value_difference=float(evd.mean()), value_difference_per_spread=float(per_spread.mean()))
    names = np.array([s.demonstrator for s in model.samples])
    out["demonstrators"] = {
        name: {"samples": int((names == name).sum()), "mean_svcr": float(svcr[names == name].mean()),
               "value_difference_per_spread": float(per_spread[names == name].mean())}
        for name in sorted(set(names), key=lambda n: (float(svcr[names == n].mean()), n))}
    out.update(model=model.path, split="+".join(model.splits),
               ranking=(model.record.get("train_config") or {}).get("ranking"),
               mean_svcr=float(svcr.mean()), share_with_sudden_changes=float(np.mean(svcr > 0)),
               skipped_files=len(model.dataset_problems))
    return out


def cluster_pair_counts(returns: np.ndarray, svcr: np.ndarray, cluster: np.ndarray,
                        clusters: int) -> tuple[np.ndarray, np.ndarray]:
    """Pair counts between clusters [clusters, clusters]: ``correct[a, b]`` counts the ordered pairs (i in a,
    j in b) in which i has the higher SVCR and the lower return, ``distinct[a, b]`` those whose SVCR differ.

    Computed once, over blocks of samples (about 4 M pair entries at a time, whatever the number of samples):
    every bootstrap resample is then a clusters x clusters sum.
    """
    returns, svcr = np.asarray(returns, dtype=float), np.asarray(svcr, dtype=float)
    cluster = np.asarray(cluster, dtype=int)
    order = np.argsort(cluster, kind="stable")
    returns, svcr, cluster = returns[order], svcr[order], cluster[order]
    starts = np.flatnonzero(np.r_[True, cluster[1:] != cluster[:-1]]) if len(cluster) else np.zeros(0, int)
    present = cluster[starts]
    correct, distinct = np.zeros((clusters, clusters)), np.zeros((clusters, clusters))
    block = max(1, 2**22 // max(len(svcr), 1))
    for first in range(0, len(svcr), block):
        rows = slice(first, first + block)
        worse = svcr[rows, None] > svcr[None, :]
        right = worse & (returns[rows, None] < returns[None, :])  # i worse and ranked lower: correct
        differ = svcr[rows, None] != svcr[None, :]  # both orders of every distinct pair
        for total, hits in ((correct, right), (distinct, differ)):
            per_cluster = np.add.reduceat(hits.astype(np.int64), starts, axis=1)  # [rows, clusters present]
            np.add.at(total, (cluster[rows, None], present[None, :]), per_cluster)
    return correct, distinct


def _weighted_totals(correct: np.ndarray, distinct: np.ndarray, w: np.ndarray,
                     within: bool) -> tuple[np.ndarray, np.ndarray]:
    """(correct pairs, pairs) of every row of cluster weights ``w``; ``within``: pairs inside a cluster only."""
    if within:
        return (w**2) @ np.diag(correct), 0.5 * ((w**2) @ np.diag(distinct))
    return ((w @ correct) * w).sum(axis=1), 0.5 * ((w @ distinct) * w).sum(axis=1)


def _ratio(right: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(pairs > 0, right / pairs, np.nan)


def weighted_pair_accuracy(returns: np.ndarray, svcr: np.ndarray, weights: np.ndarray,
                           cluster: np.ndarray | None = None, *, within: bool = False) -> np.ndarray:
    """Ranking accuracy over the pairs of a multiset of samples, for every row of ``weights`` at once.

    Without ``cluster``, sample k appears ``weights[..., k]`` times; with it, every sample of cluster c appears
    ``weights[..., c]`` times. Accuracy = sum_{i<j} w_i w_j correct_ij / sum_{i<j} w_i w_j distinct_ij. Copies of
    one sample have equal SVCR, so they never pair; with all weights 1 this is :func:`pair_accuracy` over
    :func:`distinct_pairs`. ``within``: only pairs of samples of the same cluster. NaN where a row has no pair of
    distinct SVCR.
    """
    w = np.atleast_2d(np.asarray(weights, dtype=float))
    cluster = np.arange(len(svcr)) if cluster is None else np.asarray(cluster, dtype=int)
    correct, distinct = cluster_pair_counts(returns, svcr, cluster, w.shape[1])
    return _ratio(*_weighted_totals(correct, distinct, w, within))


FEW_CLUSTERS = 10  # below this many resampled clusters a percentile interval is rough


def bootstrap_ranking(returns: dict[str, np.ndarray], svcr: dict[str, np.ndarray], groups: dict[str, list[str]],
                      *, within: bool = False, resamples: int = 2000, seed: int = 0, level: float = 0.95,
                      cluster_name: str = "cluster") -> dict:
    """Ranking accuracy of several reward models with percentile intervals from a paired cluster bootstrap.

    ``groups[name][k]`` labels the cluster of model ``name``'s sample k (its episode, or its case). Samples of one
    cluster are not independent, so whole clusters are resampled (with replacement), the same draw for every
    model; each model's samples may come from its own grid. ``within``: only pairs inside a cluster count.
    Returns each model's accuracy, pair count and interval, and for every model after the first the difference
    (first - it) with its interval. Resampling a single cluster cannot show how the figures vary, so with one
    cluster every interval (and ``share_positive``) is NaN; with fewer than :data:`FEW_CLUSTERS` ``note`` says
    that the intervals are rough.
    """
    names = list(returns)
    if not names:
        raise ConfigError("bootstrap_ranking needs at least one model")
    if not isinstance(resamples, int) or resamples < 1:
        raise ConfigError(f"resamples must be a positive integer, got {resamples!r}")
    if not 0 < level < 1:
        raise ConfigError(f"level must be in (0, 1), got {level!r}")
    ids = sorted({g for name in names for g in groups[name]})
    index = {e: k for k, e in enumerate(ids)}
    draws = np.random.default_rng(seed).integers(len(ids), size=(resamples, len(ids)))
    counts = np.zeros((resamples, len(ids)))
    np.add.at(counts, (np.arange(resamples)[:, None], draws), 1.0)
    point, pairs, boot = {}, {}, {}
    for name in names:
        cluster = np.array([index[g] for g in groups[name]], dtype=int)
        correct, distinct = cluster_pair_counts(returns[name], svcr[name], cluster, len(ids))
        right, total = _weighted_totals(correct, distinct, np.ones((1, len(ids))), within)
        point[name], pairs[name] = float(_ratio(right, total)[0]), int(round(float(total[0])))
        boot[name] = _ratio(*_weighted_totals(correct, distinct, counts, within))
    tail = 100 * (1 - level) / 2

    spread = len(ids) > 1  # resampling one cluster redraws the same pairs every time

    def interval(values: np.ndarray) -> list[float]:
        finite = values[np.isfinite(values)]
        return [float(np.percentile(finite, tail)), float(np.percentile(finite, 100 - tail))] \
            if len(finite) and spread else [float("nan"), float("nan")]

    out = {"clusters": len(ids), "resamples": resamples, "level": level, "seed": seed,
           "models": {n: {"accuracy": point[n], "pairs": pairs[n], "ci": interval(boot[n])} for n in names},
           "differences": {}}
    if len(ids) < FEW_CLUSTERS:
        out["note"] = (f"only {len(ids)} {cluster_name}{'s' if len(ids) > 1 else ''}: "
                       + ("no interval can be drawn from one" if len(ids) < 2 else
                          f"intervals from fewer than {FEW_CLUSTERS} are rough"))
    first = names[0]
    for name in names[1:]:
        diff = boot[first] - boot[name]
        finite = diff[np.isfinite(diff)]
        out["differences"][f"{first} - {name}"] = {
            "value": point[first] - point[name], "ci": interval(diff),
            "share_positive": float(np.mean(finite > 0)) if len(finite) and spread else float("nan")}
    return out


def format_interval(ci: Sequence[float], sign: str = "") -> str:
    """An accuracy interval in percent, ``[low, high]`` (``sign="+"`` for differences), or "no interval" where
    none could be drawn (NaN: a single cluster)."""
    low, high = ci
    return "no interval" if math.isnan(low) else f"[{100 * low:{sign}.1f}, {100 * high:{sign}.1f}]"


CLUSTERS = ("case", "episode")
LEVEL_GRID = np.arange(-80, 81) / 10  # constant levels tried, in units of the reward's per-cell standard deviation


def best_level(returns: np.ndarray, discounts: np.ndarray, svcr: np.ndarray, groups: Sequence[str] | None = None,
               scale: float = 1.0, grid: np.ndarray = LEVEL_GRID) -> tuple[float, float]:
    """The constant reward level c (from ``scale * grid``) whose returns ``returns + c * discounts`` rank the
    distinct pairs best, and that accuracy; ``groups``: only pairs inside a group count. Ties between levels go
    to the one nearest 0.

    Adding c to every cell adds c * sum_t gamma^t to a path's return: longer paths gain, so the level alone
    decides part of any ranking. MEDIRL never sees it (the planner ignores it too); T-MEDIRL's ranking term sets
    it. Scoring every model at its best level separates what a reward's shape ranks from what its level does.
    """
    returns, discounts, svcr = (np.asarray(a, dtype=float) for a in (returns, discounts, svcr))
    rows = np.flatnonzero(svcr > svcr.min()) if len(svcr) else np.zeros(0, int)  # only these can be the worse one
    worse = svcr[rows, None] > svcr[None, :]
    if groups is not None:
        labels = np.unique(np.asarray(groups), return_inverse=True)[1]
        worse &= labels[rows, None] == labels[None, :]
    total = int(worse.sum())
    if total == 0:
        raise ConfigError("no pairs with different SVCR to choose a level on")
    levels = scale * np.asarray(grid, dtype=float)
    levels = levels[np.argsort(np.abs(levels), kind="stable")]
    best = (-1.0, 0.0)
    for c in levels:
        shifted = returns + c * discounts
        right = int((worse & (shifted[rows, None] < shifted[None, :])).sum())
        if right / total > best[0]:
            best = (right / total, float(c))
    return best[1], best[0]


def compare_reward_models(models: dict[str, str | Path], data: str | Path, splits: Sequence[str] = ("test",),
                          label: str = "svcr", **options) -> dict:
    """:func:`compare_ranked` for reward model files ({name: path}) on one dataset's ``splits``, ranked by
    ``label`` (:func:`load_for_ranking`)."""
    return compare_ranked({name: load_for_ranking(path, data, splits, label) for name, path in models.items()},
                          **options)


def compare_ranked(models: dict[str, RankedModel], *, cluster: str = "case", pairing: str = "all",
                   resamples: int = 2000, seed: int = 0, level: float = 0.95, best_levels: bool = False) -> dict:
    """:func:`bootstrap_ranking` for loaded reward models ({name: model}).

    ``cluster="case"`` (default) resamples scenes: the demonstrations of one CrowdNav case by different
    demonstrators share its people and goal, so they are not independent; "episode" resamples demonstrations.

    ``pairing``: "all" (the paper's accuracy: any two samples), "case" (two samples of the same case, by different
    demonstrators or at different times) or "start" (the first segments of two demonstrations of the same case:
    the same scene at the start, different paths, so only the behaviour differs). The last two need
    ``cluster="case"``.

    ``best_levels``: score every model with the constant added to its reward that ranks these very pairs best
    (:func:`best_level`; an oracle for the free level, given to every model alike), reported as ``reward_levels``.
    """
    import torch

    from solonav.irl.medirl import PAIRINGS, SampleBatch, discounted_returns, pairing_scope

    check_in("cluster", cluster, CLUSTERS)
    check_in("pairing", pairing, PAIRINGS)
    if pairing != "all" and cluster != "case":
        raise ConfigError(f"pairing={pairing!r} pairs samples within a case, so it needs cluster='case', "
                          f"got {cluster!r}")
    returns, svcr, groups, levels = {}, {}, {}, {}
    within = False
    for name, model in models.items():
        kept, within = pairing_scope(model.samples, pairing)
        samples = [model.samples[k] for k in kept]
        if not samples:
            raise ConfigError(f"no samples to rank for {name!r} in {model.data}")
        batch = SampleBatch.from_samples(samples)
        with torch.no_grad():
            reward = model.net(batch.features)
            returns[name] = discounted_returns(reward, batch, model.return_gamma).numpy()
        svcr[name] = batch.svcr.numpy()
        groups[name] = [s.case if cluster == "case" else s.episode_id for s in samples]
        if best_levels:
            discounts = discounted_returns(torch.ones_like(reward), batch, model.return_gamma).numpy()
            levels[name], _ = best_level(returns[name], discounts, svcr[name], groups[name] if within else None,
                                         scale=float(reward.std()))
            returns[name] = returns[name] + levels[name] * discounts
    out = bootstrap_ranking(returns, svcr, groups, within=within, resamples=resamples, seed=seed,
                            level=level, cluster_name=cluster)
    if best_levels:
        out["reward_levels"] = levels
    return {"cluster": cluster, "pairing": pairing, **out}


def dataset_svcr(data: str | Path, splits: Sequence[str] = SPLITS) -> dict:
    """The demonstrations' SVCR measured like a planner's (:func:`solonav.irl.svcr.episode_sudden_changes`):
    all sudden changes over all path length, with the episode count and the per-episode mean."""
    from solonav.irl.svcr import episode_sudden_changes
    from solonav.sim.recording import DemoDataset

    dataset = DemoDataset.open(data)
    counts, lengths = [], []
    for split in splits:
        for record in dataset.episodes(split):
            counts.append(episode_sudden_changes(record, record.robot_goal))
            lengths.append(float(np.linalg.norm(np.diff(record.robot_pos, axis=0), axis=1).sum()))
    if not counts:
        raise ConfigError(f"no {'/'.join(splits)} episodes in {data}")
    total = float(sum(lengths))
    return {"episodes": len(counts), "sudden_changes": int(sum(counts)), "path_length": total,
            "svcr": sum(counts) / total if total > 0 else 0.0}
