"""Simulator tracks (0.25 s) resampled to model histories (0.4 s), padding, and predictions back in time."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from solonav.predict.history import TrackHistory
from solonav.predict.predictor import ConstantVelocity
from solonav.utils.validation import ConfigError

START = {3: np.array([0.0, 0.0]), 7: np.array([5.0, 5.0]), 9: np.array([-2.0, 1.0])}
VEL = {3: np.array([1.0, 0.5]), 7: np.array([0.0, -1.0]), 9: np.array([0.3, 0.3])}


def tracks(t: float, ids: list[int]) -> SimpleNamespace:
    """Straight-line people, as the simulator's PeopleTracks would report them."""
    return SimpleNamespace(ids=np.array(ids), positions=np.array([START[i] + VEL[i] * t for i in ids]).reshape(-1, 2),
                           velocities=np.array([VEL[i] for i in ids]).reshape(-1, 2))


def truth(i: int, t: np.ndarray) -> np.ndarray:
    return START[i] + VEL[i] * t[:, None]


def test_resampling_straight_lines_is_exact_and_late_tracks_are_padded():
    h = TrackHistory()
    for k in range(20):  # 0 .. 4.75 s; person 7 appears at 3.0 s
        h.update(0.25 * k, tracks(0.25 * k, [3, 7] if k >= 12 else [3]))
    ids, hist, mask = h.histories()
    q = 4.75 - 0.4 * np.arange(7, -1, -1)  # 1.95, 2.35, ... 4.75
    assert list(ids) == [3, 7] and hist.shape == (2, 8, 2)
    np.testing.assert_allclose(hist[0], truth(3, q), atol=1e-12)
    np.testing.assert_allclose(hist[1], truth(7, q), atol=1e-12)  # back-extrapolated before 3.0 s: same line
    assert mask[0].all() and list(mask[1]) == [False] * 3 + [True] * 5


def test_interpolation_between_samples_and_a_missed_detection():
    h = TrackHistory()
    for k in range(20):
        if k != 15:  # one dropped detection of person 9
            h.update(0.25 * k, tracks(0.25 * k, [9]))
        else:
            h.update(0.25 * k, tracks(0.25 * k, []))
    _, hist, mask = h.histories()
    np.testing.assert_allclose(hist[0], truth(9, 4.75 - 0.4 * np.arange(7, -1, -1)), atol=1e-12)
    assert mask.all()


def test_unseen_people_are_forgotten_and_times_must_increase():
    h = TrackHistory(max_age=0.5)
    h.update(0.0, tracks(0.0, [3, 7]))
    h.update(0.25, tracks(0.25, [3, 7]))
    for k in range(2, 6):
        h.update(0.25 * k, tracks(0.25 * k, [3]))
    ids, _, _ = h.histories()
    assert list(ids) == [3]  # 7 last seen at 0.25 s, now 1.25 s
    with pytest.raises(ConfigError, match="track times must increase"):
        h.update(1.0, tracks(1.0, [3]))
    with pytest.raises(ConfigError, match="duplicate ids"):
        h.update(2.0, SimpleNamespace(ids=np.array([3, 3]), positions=np.zeros((2, 2)), velocities=np.zeros((2, 2))))


def test_memory_stays_bounded():
    h = TrackHistory()
    for k in range(400):
        h.update(0.25 * k, tracks(0.25 * k, [3]))
    assert len(h._times) < 20


def test_prediction_is_world_frame_and_resamples_to_sim_steps():
    h = TrackHistory()
    for k in range(20):
        h.update(0.25 * k, tracks(0.25 * k, [3, 9]))
    pred = h.predict(ConstantVelocity())
    assert pred.points.shape == (2, 12, 2)
    np.testing.assert_allclose(pred.times, 4.75 + 0.4 * np.arange(1, 13))
    np.testing.assert_allclose(pred.points[0], truth(3, pred.times), atol=1e-9)
    sim_times = 4.75 + 0.25 * np.arange(1, 19)
    np.testing.assert_allclose(pred.at(sim_times)[1], truth(9, sim_times), atol=1e-9)
    np.testing.assert_array_equal(pred.points_for(np.array([9, 3])), pred.points[::-1])
    with pytest.raises(ConfigError, match=r"no prediction for id\(s\) \[4\]"):
        pred.points_for(np.array([3, 4]))
    empty = TrackHistory().predict(ConstantVelocity())
    assert empty.points.shape == (0, 12, 2) and empty.points_for(np.array([])).shape == (0, 12, 2)


def test_predictor_and_history_must_agree():
    with pytest.raises(ConfigError, match="history keeps obs_len 6"):
        TrackHistory(obs_len=6).predict(ConstantVelocity())
