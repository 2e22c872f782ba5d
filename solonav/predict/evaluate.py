"""ADE/FDE under the Social GAN protocol, per fold and averaged, and the published table beside ours.

ADE is the mean over tracks of the mean Euclidean error over the 12 predicted steps; FDE the mean error at the last
step (metres). Both are reported for Social GAN's windows (>= 2 complete pedestrians) and for all windows (>= 1).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from solonav.predict.data import FOLDS, MIN_PEDS_SGAN, WindowSet, load_split, resolve_data_root
from solonav.predict.predictor import Predictor
from solonav.utils.validation import ConfigError

PUBLISHED_METHODS: tuple[str, ...] = ("Linear", "Social-LSTM", "constant velocity (last step)")
"""The README table's rows shown beside ours."""
_PUBLISHED_COPY = {  # ../shared/data/README.md, for when the README is not beside the data (tests check equality)
    "Linear": [(1.33, 2.94), (0.39, 0.72), (0.82, 1.59), (0.62, 1.21), (0.77, 1.48), (0.79, 1.59)],
    "LSTM": [(1.09, 2.41), (0.86, 1.91), (0.61, 1.31), (0.41, 0.88), (0.52, 1.11), (0.70, 1.52)],
    "Social-LSTM": [(1.09, 2.35), (0.79, 1.76), (0.67, 1.40), (0.47, 1.00), (0.56, 1.17), (0.72, 1.54)],
    "Social GAN (best of 20)": [(0.81, 1.52), (0.72, 1.61), (0.60, 1.26), (0.34, 0.69), (0.42, 0.84), (0.58, 1.18)],
    "constant velocity (last step)": [(1.08, 2.28), (0.32, 0.61), (0.52, 1.17), (0.43, 0.95), (0.32, 0.72),
                                      (0.53, 1.15)],
}


def displacement_errors(pred: np.ndarray, fut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-track ADE and FDE (M,) of predictions against the true futures (M, pred_len, 2)."""
    err = np.linalg.norm(np.asarray(pred, np.float64) - np.asarray(fut, np.float64), axis=-1)
    return err.mean(axis=1), err[:, -1]


def evaluate_windows(predictor: Predictor, ws: WindowSet) -> dict:
    """ADE/FDE and counts on ``ws`` under both protocols (each window predicted as one scene)."""
    pred = predictor.predict_batch(ws.obs.astype(np.float64), ws.starts)
    ade, fde = displacement_errors(pred, ws.fut)
    sgan = np.repeat(ws.window_sizes >= MIN_PEDS_SGAN, ws.window_sizes)

    def block(sel: np.ndarray, windows: int) -> dict:
        n = int(sel.sum())
        return {"ade": float(ade[sel].mean()) if n else float("nan"),
                "fde": float(fde[sel].mean()) if n else float("nan"), "windows": windows, "tracks": n}

    return {"sgan": block(sgan, int((ws.window_sizes >= MIN_PEDS_SGAN).sum())),
            "all": block(np.ones(len(ade), bool), ws.n_windows)}


def evaluate_fold(predictor: Predictor, fold: str, data: str | os.PathLike | None = None,
                  split: str = "test") -> dict:
    """:func:`evaluate_windows` on ``fold``'s ``split``."""
    return evaluate_windows(predictor, load_split(data, fold, split, predictor.obs_len, predictor.pred_len))


def average(per_fold: dict[str, dict]) -> dict:
    """The unweighted mean over folds of ADE and FDE, per protocol (as the papers average)."""
    out = {}
    for protocol in ("sgan", "all"):
        out[protocol] = {m: float(np.mean([per_fold[f][protocol][m] for f in per_fold])) for m in ("ade", "fde")}
    return out


def published_table(data: str | os.PathLike | None = None) -> tuple[dict[str, list[tuple[float, float]]], str]:
    """The published ADE/FDE rows (5 folds + AVG) parsed from ``<data>/../README.md``, and where they came from.

    Falls back to the copy in this module when that README is absent.
    """
    try:
        readme = resolve_data_root(data).parent / "README.md"
    except ConfigError:
        readme = Path("/nonexistent")
    if not readme.is_file():
        return dict(_PUBLISHED_COPY), "embedded copy of ../shared/data/README.md"
    rows: dict[str, list[tuple[float, float]]] = {}
    for line in readme.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 7:
            continue
        pairs = [re.fullmatch(r"([0-9.]+)/([0-9.]+)", c) for c in cells[1:]]
        if all(pairs):
            rows[cells[0]] = [(float(p.group(1)), float(p.group(2))) for p in pairs]  # type: ignore[union-attr]
    missing = [m for m in PUBLISHED_METHODS if m not in rows]
    if missing:
        raise ConfigError(f"{readme}: the published table lacks the row(s) {missing}")
    return rows, str(readme)


def markdown_table(ours: dict[str, dict[str, dict]], data: str | os.PathLike | None = None,
                   protocol: str = "sgan") -> str:
    """Markdown: the published rows, then ours (``ours[name][fold][protocol]``) for every fold and the average."""
    published, source = published_table(data)
    head = "| method | " + " | ".join(f.upper() for f in FOLDS) + " | AVG |"
    lines = [head, "|" + "---|" * (len(FOLDS) + 2)]
    for method in PUBLISHED_METHODS:
        lines.append(f"| {method} (published) | " + " | ".join(f"{a:.2f}/{b:.2f}" for a, b in published[method]) + " |")
    for name, per_fold in ours.items():
        cells = [f"{per_fold[f][protocol]['ade']:.2f}/{per_fold[f][protocol]['fde']:.2f}" for f in FOLDS]
        avg = average({f: per_fold[f] for f in FOLDS})[protocol]
        lines.append(f"| {name} (ours) | " + " | ".join(cells) + f" | {avg['ade']:.2f}/{avg['fde']:.2f} |")
    label = {"sgan": "Social GAN windows (>= 2 pedestrians)", "all": "all windows (>= 1 pedestrian)"}[protocol]
    lines.append("")
    lines.append(f"ADE/FDE in metres, obs 8 / pred 12; ours on {label}; published rows from {source}.")
    return "\n".join(lines)
