"""The ETH/UCY loader: window counts on hand-made files, the Social GAN threshold, and clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.predict.data import (
    FOLDS,
    data_digest,
    load_split,
    load_windows,
    read_trajectory_file,
    split_files,
)
from solonav.utils.validation import ConfigError

from .conftest import write_tracks


def test_window_counts_on_hand_made_file(tmp_path):
    # A: frames 0..24 (25 frames -> windows starting at 0..5); B: frames 5..24 (20 -> window 5 only);
    # C: frames 0..18 (19 frames, never complete).
    path = tmp_path / "scene.txt"
    write_tracks(path, {1: (0, 25, (0, 0), (0.4, 0)), 2: (5, 20, (0, 3), (0, -0.3)), 3: (0, 19, (5, 5), (0.1, 0))})
    ws = load_windows([path])
    assert ws.n_windows == 6 and ws.n_tracks == 7
    assert list(ws.window_sizes) == [1, 1, 1, 1, 1, 2]
    assert list(ws.window_frame) == [0, 10, 20, 30, 40, 50]
    assert ws.summary() == {"windows_all": 6, "tracks_all": 7, "windows_sgan": 1, "tracks_sgan": 2}
    sgan = ws.select(2)
    assert sgan.n_windows == 1 and sorted(sgan.ped_ids) == [1, 2]
    obs, fut = sgan.window(0)
    a = obs[list(sgan.ped_ids).index(1)]
    np.testing.assert_allclose(a[:, 0], 0.4 * np.arange(5, 13), atol=1e-4)  # window starts at A's 6th frame
    np.testing.assert_allclose(fut[list(sgan.ped_ids).index(1), -1, 0], 0.4 * 24, atol=1e-4)
    assert obs.shape == (2, 8, 2) and fut.shape == (2, 12, 2)


def test_a_pedestrian_missing_one_frame_is_not_complete(tmp_path):
    path = tmp_path / "gap.txt"
    write_tracks(path, {1: (0, 30, (0, 0), (0.4, 0)), 2: (0, 30, (0, 2), (0.4, 0))})
    text = [line for line in path.read_text().splitlines() if not line.startswith("100.0\t2.0")]
    path.write_text("\n".join(text) + "\n")
    ws = load_windows([path])
    # ped 1 (30 frames) gives 11 windows; ped 2 lacks frame index 10 and has no run of 20 frames around it
    assert ws.n_windows == 11 and ws.n_tracks == 11 and set(ws.ped_ids) == {1}


def test_windows_count_distinct_frames_like_social_gan(tmp_path):
    # frames 0..19 then a jump: the file's distinct frames are consecutive whatever the numbering
    path = tmp_path / "jump.txt"
    rows = [(f if f < 10 else f + 50) * 10 for f in range(20)]
    path.write_text("".join(f"{fr}\t1\t{0.1 * k}\t0\n" for k, fr in enumerate(rows)))
    assert load_windows([path]).n_windows == 1


@pytest.mark.parametrize(("line", "message"), [
    ("10\t1\t0.5", "expected 4 fields"),
    ("10\t1\tabc\t0.5", "must be numbers"),
    ("10\t1\tnan\t0.5", "must be finite"),
    ("0.0\t1.0\t9.0\t9.0", "appears twice in frame 0"),
])
def test_malformed_line_names_file_and_line(tmp_path, line, message):
    path = tmp_path / "bad.txt"
    path.write_text("0.0\t1.0\t1.0\t2.0\n\n10.0\t1.0\t1.5\t2.0\n" + line + "\n")
    with pytest.raises(ConfigError, match=message) as err:
        read_trajectory_file(path)
    assert f"{path}:4" in str(err.value)


def test_split_errors_are_clear(tmp_path):
    with pytest.raises(ConfigError, match="fold must be one of"):
        split_files(tmp_path, "nowhere", "test")
    with pytest.raises(ConfigError, match="no .txt trajectory files"):
        split_files(tmp_path, "eth", "test")
    with pytest.raises(ConfigError, match="has no test split"):
        split_files(tmp_path, "all", "test")
    with pytest.raises(ConfigError, match="does not exist"):
        load_split(tmp_path / "missing", "eth", "test")


def test_digest_changes_with_content(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("0\t1\t0\t0\n")
    b.write_text("0\t1\t0\t0\n")
    assert data_digest([a]) != data_digest([b])  # names count
    d = data_digest([a])
    a.write_text("0\t1\t0\t1\n")
    assert data_digest([a]) != d


def test_real_folds_load_and_count(shared_data):
    root = shared_data / "ethucy"
    for fold in FOLDS:
        ws = load_split(root, fold, "test")
        s = ws.summary()
        assert s["windows_sgan"] <= s["windows_all"] and s["tracks_sgan"] <= s["tracks_all"]
        assert ws.obs.shape == (s["tracks_all"], 8, 2) and np.isfinite(ws.obs).all()
    assert load_split(root, "univ", "test").summary()["windows_sgan"] == load_split(root, "univ", "test").n_windows
