"""Training curves of the CrowdNav value networks, drawn from the records saved beside their weights.

A record (``KIND.json`` beside ``KIND.pt``, :func:`solonav.baselines.crowdnav_rl.save_value_net`) holds every
validation of its RL phases (``reinforcement_learning`` and any ``continued`` phases); :func:`training_curves`
draws validation success and collision rates against RL episodes, one colour per network, and marks the
validation whose weights were kept.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from solonav.utils.io import save_figure
from solonav.utils.validation import ConfigError


def validation_curve(record: Mapping) -> list[dict]:
    """Every validation of ``record``'s RL phases in order, with ``episode`` counted from the first RL episode."""
    phases = [record.get("reinforcement_learning"), *record.get("continued", [])]
    if phases[0] is None:
        raise ConfigError("the record has no reinforcement_learning phase to plot")
    points: list[dict] = []
    first_case = int(phases[0]["cases"][0])
    for phase in phases:
        offset = int(phase["cases"][0]) - first_case  # a phase's episodes follow the training cases it ran on
        for evaluation in phase.get("evaluations", []):
            if points and offset and evaluation["episode"] == 0:
                continue  # a continued phase re-validates its starting weights: already plotted
            points.append({**evaluation, "episode": offset + evaluation["episode"],
                           "kept": evaluation == phase.get("kept")})
    return points


def training_curves(records: Mapping[str, Mapping], path: str | os.PathLike, *, title: str | None = None) -> Path:
    """Plot validation success (solid) and collision (dashed) against RL episodes for each named record."""
    if not records:
        raise ConfigError("training_curves needs at least one record")
    fig = Figure(figsize=(8, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for (name, record), color in zip(records.items(), ["C0", "C1", "C2", "C3", "C4", "C5"], strict=False):
        points = validation_curve(record)
        episodes = [p["episode"] for p in points]
        ax.plot(episodes, [p["success"] for p in points], color=color, label=f"{name} success")
        ax.plot(episodes, [p["collision"] for p in points], color=color, linestyle="--", label=f"{name} collision")
        kept = [p for p in points if p["kept"]]
        if kept:
            ax.plot([kept[-1]["episode"]], [kept[-1]["success"]], marker="*", markersize=12, color=color)
    ax.set_xlabel("RL episodes")
    ax.set_ylabel("validation rate (first 100 validation cases)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2, loc="center right")
    ax.set_title(title or "CrowdNav value networks: validation during RL (star: the weights kept)")
    return save_figure(fig, path, "training curves picture")


def load_records(paths: Mapping[str, str | os.PathLike]) -> dict[str, dict]:
    """The JSON records at ``paths`` (weights ``.pt`` or records ``.json``), by name."""
    records = {}
    for name, path in paths.items():
        record_path = Path(path).with_suffix(".json")
        try:
            records[name] = json.loads(record_path.read_text())
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{name}: cannot read the training record {record_path} ({exc})") from None
    return records
