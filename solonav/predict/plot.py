"""The picture of one ETH/UCY window: observed, true and predicted tracks (matplotlib, Agg canvas, no pyplot).

This is the only module of :mod:`solonav.predict` that needs matplotlib; it is imported on demand.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from solonav.utils.io import atomic_path
from solonav.utils.validation import ConfigError

_MODEL_STYLES = (("tab:red", "o"), ("tab:purple", "s"), ("tab:orange", "^"), ("tab:brown", "D"), ("tab:pink", "v"))


def plot_window(obs: np.ndarray, fut: np.ndarray, predictions: Mapping[str, np.ndarray], out: str | os.PathLike,
                title: str = "", dpi: int = 110) -> Path:
    """Draw the observed (solid), true future (dashed) and predicted (markers) tracks of one window to ``out``.

    ``obs`` (N, T_obs, 2), ``fut`` (N, T_pred, 2), ``predictions`` name -> (N, T_pred, 2). The format follows the
    file name's suffix (.png, .svg, .pdf); the file is written atomically.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    out = Path(out)
    if out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ConfigError(f"--out must end in .png, .svg or .pdf, got {str(out)!r}")
    fig = Figure(figsize=(7.0, 6.0), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for i in range(len(obs)):
        ax.plot(obs[i, :, 0], obs[i, :, 1], "-", color="tab:blue", lw=2, alpha=0.9)
        ax.plot(obs[i, -1, 0], obs[i, -1, 1], "o", color="tab:blue", ms=5)
        true = np.concatenate([obs[i, -1:], fut[i]])
        ax.plot(true[:, 0], true[:, 1], "--", color="tab:green", lw=2, alpha=0.9)
    handles = [Line2D([], [], color="tab:blue", lw=2, label="observed (3.2 s)"),
               Line2D([], [], color="tab:green", lw=2, ls="--", label="true future (4.8 s)")]
    for k, (name, pred) in enumerate(predictions.items()):
        color, marker = _MODEL_STYLES[k % len(_MODEL_STYLES)]
        for i in range(len(obs)):
            path = np.concatenate([obs[i, -1:], pred[i]])
            ax.plot(path[:, 0], path[:, 1], ":", color=color, lw=1.5, marker=marker, ms=3, markevery=(1, 1))
        handles.append(Line2D([], [], color=color, lw=1.5, ls=":", marker=marker, ms=3, label=f"predicted: {name}"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(handles=handles, loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=out.suffix.lstrip(".").lower())
    return out
