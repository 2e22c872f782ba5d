"""The on-disk demonstration format: episode files, the manifest, splits, and refusals of bad files."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.sim.recording import DatasetError, DemoDataset, EpisodeRecord, assign_split, load_episode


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
    from solonav.sim import recording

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
