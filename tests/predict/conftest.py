"""Fixtures for the prediction tests: a tiny hand-made ETH/UCY-style data folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


def write_tracks(path: Path, tracks: dict[int, tuple[int, int, tuple[float, float], tuple[float, float]]],
                 frame_step: int = 10) -> None:
    """Write ``ped_id -> (first frame index, n frames, start xy, velocity per frame)`` as ``frame ped x y`` lines."""
    rows = []
    for pid, (first, n, start, vel) in tracks.items():
        for k in range(n):
            f = first + k
            rows.append((f * frame_step, pid, start[0] + vel[0] * k, start[1] + vel[1] * k))
    rows.sort()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"{f:.1f}\t{p:.1f}\t{x:.4f}\t{y:.4f}\n" for f, p, x, y in rows))


def crowd_file(path: Path, rng: np.random.Generator, people: int = 6, frames: int = 40) -> None:
    """People walking in gently curving lines, entering at staggered frames (for training smoke tests)."""
    lines = []
    for pid in range(people):
        first = int(rng.integers(0, 10))
        start = rng.uniform(-4, 4, 2)
        heading = rng.uniform(0, 2 * np.pi)
        speed = rng.uniform(0.3, 0.6)
        for k in range(frames - first):
            heading += 0.02
            start = start + speed * np.array([np.cos(heading), np.sin(heading)])
            lines.append(((first + k) * 10, pid + 1, *start))
    lines.sort()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"{f:.1f}\t{p:.1f}\t{x:.5f}\t{y:.5f}\n" for f, p, x, y in lines))


@pytest.fixture
def tiny_data(tmp_path: Path) -> Path:
    """An ``ethucy``-style folder where fold ``hotel`` has train/val/test (and ``raw`` train/val) files."""
    rng = np.random.default_rng(0)
    root = tmp_path / "ethucy"
    for split, n in (("train", 3), ("val", 1), ("test", 1)):
        for k in range(n):
            crowd_file(root / "hotel" / split / f"scene{k}_{split}.txt", rng)
            if split != "test":
                crowd_file(root / "raw" / split / f"scene{k}_{split}.txt", rng)
    return root
