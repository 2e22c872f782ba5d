"""Hyperparameter sweeps of T-MEDIRL training: a grid of settings, each trained and scored on validation pairs.

Every trial trains a reward model on the dataset's train split with one combination of the swept settings
(``ranking_weight``, the grid's ``rows``/``cols`` and ``resolution``, ``steps``, ``lr``, ``weight_decay``,
``pairs``, ``context``, ``scene_bias``, ``pairing``, ``ranking_gradient``, ``seed``, ``space_time`` (timed samples,
the trial's model then planning in space-time), and the ``label`` that ranks the pairs) and reports its validation
ranking accuracy and per-move likelihood; the models are kept under ``<out>/trials``.
Trials run in worker processes, or with ``ray_address`` as Ray Tune trials on a local or remote Ray cluster (the
optional ``[distributed]`` extra), so a user with a cluster sweeps without changing code. The test split is never
looked at: choose on validation, then measure the chosen model with ``solonav eval-irl``.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Protocol

from solonav.utils.distributed import connect_ray
from solonav.utils.io import atomic_write_text
from solonav.utils.validation import ConfigError
from solonav.utils.workers import worker_pool


def _bool(text: str) -> bool:
    value = text.strip().lower()
    if value not in ("true", "false", "1", "0", "yes", "no"):
        raise ValueError(text)
    return value in ("true", "1", "yes")


_bool.__name__ = "bool"
SWEEPABLE: dict[str, type | object] = {"ranking_weight": float, "rows": int, "cols": int, "resolution": float,
                                       "steps": int, "lr": float, "weight_decay": float, "pairs": int, "seed": int,
                                       "context": _bool, "scene_bias": _bool, "pairing": str, "label": str,
                                       "ranking_gradient": str, "space_time": _bool}


RESULT_KEYS = ("val_accuracy", "val_nll", "val_pairs", "seconds", "model")
# With closed_loop: a scorer's figures, e.g. the SoLo planner with the trial's model on validation cases.
CLOSED_LOOP_KEYS = ("cl_success", "cl_time", "cl_svcr", "cl_invasion", "cl_overrides", "cl_unchecked")
HIGHER_IS_BETTER = {"val_accuracy": True, "val_nll": False, "cl_success": True, "cl_time": False, "cl_svcr": False,
                    "cl_invasion": False, "cl_overrides": False, "cl_unchecked": True}


class TrialScorer(Protocol):
    """Scores a trial's model beyond the validation pairs (e.g. :class:`solonav.eval.closed_loop.ClosedLoop`:
    planning with it); picklable, since trials run in worker processes. Returns the ``cl_*`` columns."""

    def score(self, model: str | Path) -> dict: ...


def parse_grid(items: Sequence[str]) -> dict[str, list]:
    """``["ranking_weight=1,10,100", "rows=3,5"]`` to ``{"ranking_weight": [1.0, 10.0, 100.0], "rows": [3, 5]}``."""
    grid: dict[str, list] = {}
    for item in items:
        name, sep, values = item.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or not values.strip():
            raise ConfigError(f"--grid must look like NAME=V1,V2,..., got {item!r}")
        if name not in SWEEPABLE:
            raise ConfigError(f"--grid: {name!r} cannot be swept; choose from {sorted(SWEEPABLE)}")
        kind = SWEEPABLE[name]
        try:
            grid[name] = [kind(v) for v in values.split(",") if v.strip()]
        except ValueError:
            raise ConfigError(f"--grid {name}: values must be {kind.__name__}s, got {values!r}") from None
    if not grid:
        raise ConfigError("a sweep needs at least one --grid NAME=V1,V2,...")
    return grid


def trial_name(params: Mapping) -> str:
    text = "_".join(f"{k}{params[k]:g}" if isinstance(params[k], float) else f"{k}{params[k]}"
                    for k in sorted(params))
    return text.replace(".", "p")


def run_trial(params: dict, data: str, out: str, base: Mapping | None = None,
              closed_loop: TrialScorer | None = None) -> dict:
    """Train one model with ``base`` settings overridden by ``params``; its validation metrics and model path
    (and, with ``closed_loop``, how the planner does with it)."""
    import torch

    from solonav.features import FeatureStack, LocalGrid
    from solonav.irl.config import TrainConfig
    from solonav.irl.fit import train_on_dataset

    torch.set_num_threads(1)
    settings = {"rows": 3, "resolution": 1.0, **(base or {}), **params}
    rows = int(settings.pop("rows"))
    cols = int(settings.pop("cols", rows))
    resolution = float(settings.pop("resolution"))
    if "pairs" in settings:
        settings["pairs_per_step"] = int(settings.pop("pairs"))
    label = str(settings.pop("label", "svcr"))
    config = TrainConfig(**settings)
    path = Path(out) / "trials" / f"{trial_name(params)}.pt"
    result = train_on_dataset(data, FeatureStack(LocalGrid(rows, cols, resolution)), config, path, label=label,
                              command=f"solonav sweep (trial {trial_name(params)})", need_validation=True)
    metrics = result.metrics
    row = {**params, "val_accuracy": metrics["val_ranking_accuracy"], "val_nll": metrics["val_nll_per_move"],
           "val_pairs": metrics["val_pairs"], "seconds": round(metrics["train_seconds_this_run"], 2),
           "model": str(path)}
    if closed_loop is not None:
        row.update(closed_loop.score(path))
    return row


def _trial_star(args: tuple) -> dict:
    return run_trial(*args)


def run_sweep(data: str | Path, out: str | Path, grid: Mapping[str, Sequence], *, base: Mapping | None = None,
              ray_address: str | None = None, workers: int | None = None, closed_loop: TrialScorer | None = None,
              sort_by: str = "val_accuracy", log: Callable[[str], None] = print) -> list[dict]:
    """Every combination of ``grid``; results sorted best first by ``sort_by`` (validation accuracy by default;
    with ``closed_loop`` also a closed-loop figure), written to ``out``."""
    data, out = str(Path(data).resolve()), Path(out).resolve()
    if not (Path(data) / "manifest.json").is_file():
        raise ConfigError(f"--data: {data} is not a demonstration dataset (no manifest.json)")
    sortable = [k for k in HIGHER_IS_BETTER if closed_loop is not None or not k.startswith("cl_")]
    if sort_by not in sortable:
        raise ConfigError(f"sort_by must be one of {sortable}{'' if closed_loop else ' (cl_*: with closed_loop)'}, "
                          f"got {sort_by!r}")
    names = sorted(grid)
    combos = [dict(zip(names, values, strict=True)) for values in itertools.product(*(grid[n] for n in names))]
    log(f"sweep: {len(combos)} trials over {', '.join(names)}")
    if ray_address:
        results = _ray_sweep(combos, data, str(out), base, ray_address, closed_loop)
    else:
        workers = min(len(combos), workers or os.cpu_count() or 1)
        jobs = [(c, data, str(out), dict(base or {}), closed_loop) for c in combos]
        if workers <= 1:
            results = [_trial_star(j) for j in jobs]
        else:
            with worker_pool(workers) as pool:  # its workers end with this process, even if killed
                results = pool.map(_trial_star, jobs)
    sign = -1.0 if HIGHER_IS_BETTER[sort_by] else 1.0
    results.sort(key=lambda r: math.inf if r[sort_by] is None or math.isnan(r[sort_by]) else sign * r[sort_by])
    write_sweep_tables(results, names, out, closed_loop=closed_loop is not None, sort_by=sort_by)
    return results


def _ray_sweep(combos: list[dict], data: str, out: str, base: Mapping | None, address: str,
               closed_loop: TrialScorer | None = None) -> list[dict]:
    connect_ray(address, tune=True)
    from ray import tune

    keys = sorted(combos[0])

    def trainable(config: dict) -> None:
        tune.report(run_trial({k: config[k] for k in keys}, data, out, base, closed_loop))

    space = {k: tune.grid_search(sorted({c[k] for c in combos})) for k in keys}
    tuner = tune.Tuner(
        tune.with_resources(trainable, {"cpu": 1}), param_space=space,
        tune_config=tune.TuneConfig(metric="val_accuracy", mode="max"),
        run_config=tune.RunConfig(storage_path=str(Path(out) / "ray_results"), name="sweep", verbose=0))
    grid = tuner.fit()
    results = []
    for result in grid:
        if result.error:
            raise ConfigError(f"a sweep trial failed: {result.error}")
        metrics = result.metrics
        results.append({k: metrics[k] for k in (*keys, *RESULT_KEYS, *(CLOSED_LOOP_KEYS if closed_loop else ()))})
    return results


def write_sweep_tables(results: list[dict], names: Sequence[str], out: Path, *, closed_loop: bool = False,
                       sort_by: str = "val_accuracy") -> None:
    columns = [*names, *RESULT_KEYS[:-1], *(CLOSED_LOOP_KEYS if closed_loop else ()), RESULT_KEYS[-1]]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(results)
    atomic_write_text(out / "sweep.csv", buffer.getvalue())
    md = ["| " + " | ".join(columns[:-1]) + " |", "|" + "---|" * (len(columns) - 1)]
    for r in results:
        md.append("| " + " | ".join(_cell(r.get(c)) for c in columns[:-1]) + " |")
    scored = "validation pairs" + (", closed loop on validation cases" if closed_loop else "")
    atomic_write_text(out / "sweep.md", f"# T-MEDIRL sweep ({scored}; best {sort_by} first)\n\n" + "\n".join(md) + "\n")


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
