"""Heatmaps of the feature layers and a reward map (like the paper's Figures 3 and 4), headless matplotlib."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from solonav.features.stack import FeatureSpec
from solonav.utils.io import save_figure

# An illustrative hand-weighted reward over the default channels, used until a learned model is given.
HAND_WEIGHTS = {"goal_distance": -1.0, "free": 0.0, "unknown": -0.3, "occupied": -5.0, "predicted_path": 1.0,
                "social_distance": 4.0}


def hand_reward(phi: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    """A linear reward sum_c w_c phi_c with HAND_WEIGHTS (channels it doesn't know get weight 0)."""
    weights = np.array([HAND_WEIGHTS.get(c, 0.0) for c in spec.channels], dtype=np.float32)
    return np.tensordot(weights, phi, axes=1)


def plot_feature_maps(phi: np.ndarray, spec: FeatureSpec, path: str | Path, *, reward: np.ndarray | None = None,
                      plan: list[tuple[int, int]] | None = None, title: str | None = None,
                      reward_label: str = "reward") -> Path:
    """One heatmap per channel (robot cell marked), plus the reward map and the planned cell path if given."""
    panels = [(name, phi[i]) for i, name in enumerate(spec.channels)]
    if reward is not None:
        panels.append((reward_label, reward))
    cols = min(4, len(panels))
    rows = math.ceil(len(panels) / cols)
    fig = Figure(figsize=(3.2 * cols, 3.0 * rows + 0.4), dpi=110)
    FigureCanvasAgg(fig)
    robot = spec.grid.robot_cell
    extent = (-0.5, spec.cols - 0.5, spec.rows - 0.5, -0.5)
    for k, (name, data) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1)
        im = ax.imshow(data, cmap="viridis", extent=extent, interpolation="nearest")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
        ax.plot(robot[1], robot[0], marker="^", color="red", markersize=8, markeredgecolor="white")
        if plan and name == reward_label:
            cells = np.array(plan)
            ax.plot(cells[:, 1], cells[:, 0], color="orange", linewidth=2, marker=".")
        ax.set_title(name, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title or f"features on a {spec.rows}x{spec.cols} grid, {spec.resolution} m cells (robot: red)",
                 fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
