"""ETH/UCY trajectories: file parsing, the five leave-one-out folds and the Social GAN windowing protocol.

Files are tab-separated ``frame ped_id x y`` lines (metres, one frame every 0.4 s). A *window* is 20 consecutive
frames of one recording (8 observed + 12 predicted, stride 1); the frames are counted over the recording's
distinct frame numbers, as Social GAN's ``TrajectoryDataset`` does. A pedestrian belongs to a window when it has
a row in all 20 of its frames. Social GAN keeps a window only when it holds at least two such pedestrians
(``num_peds_considered > min_ped`` with ``min_ped = 1``); :class:`WindowSet` keeps every window with at least one
and :meth:`WindowSet.select` applies the threshold, so both counts can be reported.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solonav.utils.validation import ConfigError

FOLDS: tuple[str, ...] = ("eth", "hotel", "univ", "zara1", "zara2")
"""The five leave-one-out folds, named by their test scene."""
ALL_RECORDINGS = "all"
"""Pseudo-fold: the train/val splits of every recording (``raw/``), for the planner's default model."""
SPLITS: tuple[str, ...] = ("train", "val", "test")
OBS_LEN = 8
PRED_LEN = 12
FRAME_DT = 0.4
"""Seconds between annotated frames (frame numbers step by 10 at 25 fps)."""
MIN_PEDS_SGAN = 2


def default_data_root() -> Path:
    """``../shared/data/ethucy`` relative to the repository root (the folder holding the ``solonav`` package)."""
    return Path(__file__).resolve().parents[2].parent / "shared" / "data" / "ethucy"


def resolve_data_root(data: str | os.PathLike | None) -> Path:
    """The ETH/UCY folder: ``data`` if given, else :func:`default_data_root`; a clear error if it is missing."""
    root = Path(data) if data is not None else default_data_root()
    if not root.is_dir():
        raise ConfigError(f"ETH/UCY data folder {str(root)!r} does not exist (pass --data DIR, the folder with "
                          f"{', '.join(FOLDS)} and raw/)")
    return root


def split_files(root: str | os.PathLike, fold: str, split: str) -> list[Path]:
    """The ``.txt`` files of ``fold``'s ``split``; fold ``all`` reads ``raw/train`` and ``raw/val``."""
    root = Path(root)
    if fold not in (*FOLDS, ALL_RECORDINGS):
        raise ConfigError(f"fold must be one of {[*FOLDS, ALL_RECORDINGS]}, got {fold!r}")
    if split not in SPLITS:
        raise ConfigError(f"split must be one of {list(SPLITS)}, got {split!r}")
    if fold == ALL_RECORDINGS:
        if split == "test":
            raise ConfigError("fold 'all' (every recording's train/val split) has no test split; "
                              f"evaluate on the folds {', '.join(FOLDS)}")
        folder = root / "raw" / split
    else:
        folder = root / fold / split
    files = sorted(folder.glob("*.txt"))
    if not files:
        raise ConfigError(f"no .txt trajectory files in {str(folder)!r} (fold {fold!r}, split {split!r})")
    return files


def read_trajectory_file(path: str | os.PathLike) -> np.ndarray:
    """Parse one file into an (R, 4) float array ``frame, ped_id, x, y``.

    Blank lines are skipped. A line that is not four finite numbers, or a pedestrian listed twice in one frame,
    raises :class:`ConfigError` naming the file and the line number.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read trajectory file {str(path)!r}: {exc}") from None
    rows: list[tuple[float, float, float, float]] = []
    lines: list[int] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 4:
            raise ConfigError(f"{path}:{lineno}: expected 4 fields 'frame ped_id x y', got {len(fields)}: "
                              f"{line.strip()!r}")
        try:
            values = tuple(float(f) for f in fields)
        except ValueError:
            raise ConfigError(f"{path}:{lineno}: fields must be numbers 'frame ped_id x y', got {line.strip()!r}"
                              ) from None
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"{path}:{lineno}: fields must be finite, got {line.strip()!r}")
        rows.append(values)  # type: ignore[arg-type]
        lines.append(lineno)
    if not rows:
        raise ConfigError(f"{path}: no trajectory rows")
    data = np.asarray(rows, dtype=np.float64)
    keys = data[:, :2]
    order = np.lexsort((keys[:, 1], keys[:, 0]))
    dup = np.all(keys[order][1:] == keys[order][:-1], axis=1)
    if dup.any():
        k = int(order[1:][np.argmax(dup)])
        raise ConfigError(f"{path}:{lines[k]}: pedestrian {data[k, 1]:g} appears twice in frame {data[k, 0]:g}")
    return data


@dataclass(frozen=True)
class WindowSet:
    """Every 20-frame window with at least one complete pedestrian, flattened over pedestrians.

    ``obs`` (M, obs_len, 2) and ``fut`` (M, pred_len, 2) hold the M pedestrian tracks; window ``w`` owns rows
    ``starts[w]:starts[w + 1]``. ``window_file`` indexes ``files``; ``window_frame`` is the window's first frame
    number; ``ped_ids`` are the dataset's pedestrian ids.
    """

    obs: np.ndarray
    fut: np.ndarray
    starts: np.ndarray
    window_file: np.ndarray
    window_frame: np.ndarray
    ped_ids: np.ndarray
    files: tuple[str, ...]

    @property
    def n_windows(self) -> int:
        return len(self.starts) - 1

    @property
    def n_tracks(self) -> int:
        return len(self.obs)

    @property
    def window_sizes(self) -> np.ndarray:
        return np.diff(self.starts)

    @property
    def track_window(self) -> np.ndarray:
        """(M,) the window index of every track."""
        return np.repeat(np.arange(self.n_windows), self.window_sizes)

    def window(self, w: int) -> tuple[np.ndarray, np.ndarray]:
        """The observed and future tracks of window ``w``."""
        a, b = self.starts[w], self.starts[w + 1]
        return self.obs[a:b], self.fut[a:b]

    def select(self, min_peds: int = MIN_PEDS_SGAN) -> WindowSet:
        """The windows with at least ``min_peds`` complete pedestrians (Social GAN: 2)."""
        return self.subset(np.flatnonzero(self.window_sizes >= min_peds))

    def subset(self, windows: Sequence[int] | np.ndarray) -> WindowSet:
        """The given windows, in the given order."""
        windows = np.asarray(windows, dtype=np.int64)
        sizes = self.window_sizes[windows]
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        rows = (np.concatenate([np.arange(self.starts[w], self.starts[w + 1]) for w in windows])
                if len(windows) else np.zeros(0, np.int64))
        return WindowSet(self.obs[rows], self.fut[rows], starts, self.window_file[windows],
                         self.window_frame[windows], self.ped_ids[rows], self.files)

    def summary(self) -> dict:
        """Counts under both protocols: every window, and Social GAN's windows with >= 2 pedestrians."""
        sgan = self.window_sizes >= MIN_PEDS_SGAN
        return {"windows_all": self.n_windows, "tracks_all": self.n_tracks,
                "windows_sgan": int(sgan.sum()), "tracks_sgan": int(self.window_sizes[sgan].sum())}


def windows_from_array(data: np.ndarray, obs_len: int = OBS_LEN, pred_len: int = PRED_LEN
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Windows of one recording: (tracks (M, T, 2), window sizes (W,), first frames (W,), ped ids (M,)).

    Windows with no complete pedestrian are left out. Vectorised over pedestrians and frames: a presence
    matrix (pedestrians x distinct frames) and a sliding-window count over it.
    """
    seq_len = obs_len + pred_len
    frames, f_idx = np.unique(data[:, 0], return_inverse=True)
    peds, p_idx = np.unique(data[:, 1], return_inverse=True)
    n_win = len(frames) - seq_len + 1
    if n_win <= 0:
        return np.zeros((0, seq_len, 2)), np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
    xy = np.full((len(peds), len(frames), 2), np.nan)
    xy[p_idx, f_idx] = data[:, 2:4]
    present = ~np.isnan(xy[..., 0])
    csum = np.concatenate([np.zeros((len(peds), 1), np.int64), np.cumsum(present, axis=1)], axis=1)
    full = (csum[:, seq_len:] - csum[:, :n_win]) == seq_len  # (P, W): ped present in all frames of window
    win, ped = np.nonzero(full.T)  # sorted by window, then pedestrian
    offsets = np.arange(seq_len)
    tracks = xy[ped[:, None], win[:, None] + offsets[None]]
    used, sizes = np.unique(win, return_counts=True)
    return tracks, sizes.astype(np.int64), frames[used], peds[ped]


def load_windows(files: Iterable[str | os.PathLike], obs_len: int = OBS_LEN, pred_len: int = PRED_LEN
                 ) -> WindowSet:
    """Parse ``files`` and cut every recording into windows (see the module docstring)."""
    all_tracks, all_sizes, all_frames, all_file, all_ids, names = [], [], [], [], [], []
    for k, path in enumerate(files):
        tracks, sizes, first, ids = windows_from_array(read_trajectory_file(path), obs_len, pred_len)
        all_tracks.append(tracks)
        all_sizes.append(sizes)
        all_frames.append(first)
        all_file.append(np.full(len(sizes), k, np.int64))
        all_ids.append(ids)
        names.append(str(path))
    if not names:
        raise ConfigError("no trajectory files given")
    tracks = np.concatenate(all_tracks).astype(np.float32)
    sizes = np.concatenate(all_sizes)
    starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    return WindowSet(tracks[:, :obs_len].copy(), tracks[:, obs_len:].copy(), starts, np.concatenate(all_file),
                     np.concatenate(all_frames), np.concatenate(all_ids), tuple(names))


def load_split(root: str | os.PathLike | None, fold: str, split: str, obs_len: int = OBS_LEN,
               pred_len: int = PRED_LEN) -> WindowSet:
    """The windows of ``fold``'s ``split`` under the data folder ``root`` (default ``../shared/data/ethucy``)."""
    return load_windows(split_files(resolve_data_root(root), fold, split), obs_len, pred_len)


def data_digest(files: Iterable[str | os.PathLike]) -> str:
    """SHA-256 over the files' names and bytes (in the given order): which data a model was trained on."""
    h = hashlib.sha256()
    for path in files:
        path = Path(path)
        h.update(path.name.encode() + b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return "sha256:" + h.hexdigest()
