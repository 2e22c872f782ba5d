"""Cutting episodes into training samples."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.features import FeatureStack, GridPose, LocalGrid
from solonav.features.grid import grid_segments
from solonav.irl.samples import cells_along, segment_episode
from solonav.utils.validation import ConfigError
from tests.sim.test_recording import straight_record

GRID = LocalGrid(3, 3, 1.0)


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


def test_segments_every_k_frames_by_hand():
    """A grid every 3 frames: each lasts until the next is placed (the robot, 0.25 m a frame, stays inside a 3 x 3
    grid of 1 m for 10 frames) or the robot leaves it (1 x 1 of 1 m: after 2 frames, 0.5 m ahead)."""
    record = straight_record(steps=10)
    segments = grid_segments(GRID, record.robot_pos, record.robot_goal, every=3)
    assert [(s.start, s.end) for s in segments] == [(0, 3), (3, 6), (6, 9), (9, 10)]
    assert [s.pose.y for s in segments] == [-4.0, -3.25, -2.5, -1.75]
    tiny = grid_segments(LocalGrid(1, 1, 1.0), record.robot_pos, record.robot_goal, every=3)
    assert [(s.start, s.end) for s in tiny][:2] == [(0, 2), (3, 5)]
    assert grid_segments(GRID, record.robot_pos, record.robot_goal) == grid_segments(
        GRID, record.robot_pos, record.robot_goal, every=0)
    with pytest.raises(ConfigError, match="every must be a whole number of frames >= 0, got -1"):
        grid_segments(GRID, record.robot_pos, record.robot_goal, every=-1)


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
