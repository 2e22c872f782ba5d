"""Cutting episodes into training samples, and the on-disk demonstration format."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.demos.recording import DatasetError, DemoDataset, EpisodeRecord, assign_split, load_episode
from solonav.demos.samples import cells_along, segment_episode
from solonav.features import FeatureStack, GridPose, LocalGrid

GRID = LocalGrid(3, 3, 1.0)


def straight_record(steps: int = 20, jolt_at: int | None = 4, episode_id: str = "e0") -> EpisodeRecord:
    """The robot drives +y at 1 m/s (0.25 m per step) from (0, -4); one person stands 2.1 m ahead, then jolts."""
    t = np.arange(steps + 1) * 0.25
    robot = np.stack([np.zeros(steps + 1), -4.0 + 0.25 * np.arange(steps + 1)], 1)
    vel = np.zeros((steps + 1, 1, 2))
    if jolt_at is not None:
        vel[jolt_at:, 0, 0] = 0.8  # the person starts sidestepping at 0.8 m/s: a 3.2 m/s^2 change
    human = np.cumsum(vel * 0.25, axis=0) + np.array([0.0, -1.9])
    return EpisodeRecord({"episode_id": episode_id, "demonstrator": {"name": "test"}, "world": {"time_step": 0.25}},
                         t, robot, np.tile([0.0, 1.0], (steps + 1, 1)), np.full(steps + 1, np.pi / 2),
                         np.array([0.0, 4.0]), 0.3, human, vel, np.tile([[5.0, 5.0]], (steps + 1, 1, 1)),
                         np.array([0.3]), np.tile([0.0, 1.0], (steps, 1)), np.array(["nothing"] * steps),
                         np.full((steps + 1, 4), np.inf), np.linspace(-np.pi, np.pi, 4, endpoint=False), 10.0)


def test_segments_by_hand():
    samples = segment_episode(straight_record(), FeatureStack(GRID))
    first = samples[0]
    # Local x = 0.25 k: rows 2 (k = 0, 1), 1 (k = 2..5), 0 (k = 6..9); the robot leaves at k = 10.
    assert first.t_start == 0 and first.t_end == 10
    np.testing.assert_array_equal(first.path, [7, 4, 1])
    assert first.length == pytest.approx(2.5)
    # The person (in the grid) jolts once at step 4 (a 0.8 m/s change in 0.25 s): SVCR = 1 / 2.5 m.
    assert first.sudden == 1 and first.svcr == pytest.approx(0.4)
    assert first.features.shape == (6, 3, 3)
    assert samples[1].t_start == 10 and samples[1].sudden == 0


def test_no_disturbance_gives_zero_svcr():
    samples = segment_episode(straight_record(jolt_at=None), FeatureStack(GRID))
    assert all(s.svcr == 0.0 for s in samples)


def test_cells_along_inserts_corner_cells_and_stops_at_exit():
    pose = GridPose(0.0, 0.0, 0.0)
    # A diagonal from the robot cell (2, 1) to the far-left cell (0, 0): 4-connected, no jumps.
    path = cells_along(GRID, pose, np.array([[0.0, 0.0], [2.0, 1.0]]))
    assert path[0] == 7 and path[-1] == 0
    rows_cols = [divmod(s, 3) for s in path]
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(rows_cols, rows_cols[1:], strict=False))
    assert cells_along(GRID, pose, np.array([[0.0, 0.0], [5.0, 0.0]])) == [7, 4, 1]


def test_episode_files_round_trip_and_refuse_bad_files(tmp_path):
    dataset = DemoDataset.open(tmp_path / "ds", create=True)
    for k in range(3):
        dataset.add(straight_record(episode_id=f"e{k}"), "train")
    reopened = DemoDataset.open(tmp_path / "ds")
    episodes = reopened.episodes("train")
    assert len(episodes) == 3 and reopened.problems == []
    np.testing.assert_array_equal(episodes[0].robot_pos, straight_record().robot_pos)
    # Truncate one file and overwrite another with foreign bytes: both refused by name, the third still loads.
    path1 = tmp_path / "ds" / "e1.npz"
    path1.write_bytes(path1.read_bytes()[:200])
    (tmp_path / "ds" / "e2.npz").write_bytes(b"not a demonstration")
    again = DemoDataset.open(tmp_path / "ds")
    assert [e.episode_id for e in again.episodes()] == ["e0"]
    assert len(again.problems) == 2 and "e1.npz" in again.problems[0] and "e2.npz" in again.problems[1]
    with pytest.raises(DatasetError, match="e2.npz: not a readable"):
        load_episode(tmp_path / "ds" / "e2.npz")
    with pytest.raises(DatasetError, match="no manifest.json"):
        DemoDataset.open(tmp_path / "missing")


@pytest.mark.parametrize(("manifest", "message"), [
    (b"{", "unreadable manifest"),
    (b"\xff\xfe", "unreadable manifest"),
    (b"[]", "not a version-1 solonav-demo manifest"),
    (b'{"format": "solonav-demo", "version": 1, "episodes": {}}', "episodes must be a list, got dict"),
    (b'{"format": "solonav-demo", "version": 1, "episodes": [3]}', r"episodes\[0\] must name"),
    (b'{"format": "solonav-demo", "version": 1, "episodes": [{"episode_id": "e0", "file": "../e0.npz", '
     b'"split": "train"}]}', r"episodes\[0\] must name its episode_id, split and a file in the dataset folder"),
])
def test_a_broken_manifest_is_refused_by_name(tmp_path, manifest, message):
    DemoDataset.open(tmp_path / "ds", create=True).add(straight_record(), "train")
    (tmp_path / "ds" / "manifest.json").write_bytes(manifest)
    with pytest.raises(DatasetError, match=r"ds/manifest\.json: " + message):
        DemoDataset.open(tmp_path / "ds")


def test_foreign_npz_and_version_are_refused(tmp_path, monkeypatch):
    from solonav.demos import recording

    np.savez(tmp_path / "x.npz", a=np.zeros(3))
    with pytest.raises(DatasetError, match="no meta record"):
        load_episode(tmp_path / "x.npz")
    monkeypatch.setattr(recording, "VERSION", 9)
    data = straight_record().to_bytes()
    monkeypatch.undo()
    (tmp_path / "v.npz").write_bytes(data)
    with pytest.raises(DatasetError, match="version 9 is not supported"):
        load_episode(tmp_path / "v.npz")


def test_inconsistent_shapes_are_refused():
    record = straight_record()
    record.commands = record.commands[:-1]
    with pytest.raises(DatasetError, match="commands has shape"):
        record.validate("bad")


def test_split_assignment_is_reproducible_and_proportionate():
    splits = [assign_split(i, seed=3) for i in range(2000)]
    assert splits == [assign_split(i, seed=3) for i in range(2000)]
    assert 0.65 < splits.count("train") / 2000 < 0.75 and 0.1 < splits.count("test") / 2000 < 0.2


def test_samples_name_their_case_so_demonstrators_of_one_scene_share_it():
    def record(name: str, index: int, **options):
        r = straight_record(episode_id=f"{name}-{index}")
        r.meta.update(scenario="circle_crossing", split="train", index=index, scenario_options=options,
                      demonstrator={"name": name})
        return r

    stack = FeatureStack(GRID)
    case = {segment_episode(r, stack)[0].case for r in (record("careful", 3), record("hurried", 3))}
    assert case == {"circle_crossing-train-00003"}
    assert segment_episode(record("careful", 4), stack)[0].case == "circle_crossing-train-00004"
    crowded = segment_episode(record("careful", 3, human_num=10), stack)[0]
    assert crowded.case == "circle_crossing-train-00003-human_num=10"
    assert segment_episode(straight_record(), stack)[0].case == "e0"  # no case recorded: the episode is its own
