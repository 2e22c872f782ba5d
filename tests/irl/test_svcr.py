"""SVCR (Algorithm 1) on hand-worked velocity sequences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.irl.svcr import SVCRConfig, sudden_changes, svcr
from solonav.utils.validation import ConfigError

DT = 0.25


def headings_to_velocities(headings, speed=1.0):
    h = np.asarray(headings, float)
    return np.stack([speed * np.cos(h), speed * np.sin(h)], -1)[:, None, :]  # (T, 1, 2)


def test_steady_walker_never_counts():
    assert not sudden_changes(headings_to_velocities([0.3] * 10), DT).any()


def test_speed_jump_above_and_below_threshold():
    v = np.array([[1.0, 0.0], [1.0, 0.0], [0.4, 0.0], [0.4, 0.0], [0.0, 0.0], [0.0, 0.0]])[:, None]
    # Steps: 0 -> 0 m/s^2, 0.6 m/s in 0.25 s = 2.4 m/s^2 (counts), 0, 0.4 m/s = 1.6 m/s^2 (does not), 0.
    np.testing.assert_array_equal(sudden_changes(v, DT)[:, 0], [False, False, True, False, False, False])


def test_swerve_counts_its_start_and_its_end_by_turn_rate():
    # Headings 0, 0, 0.5, 0.5, 0.5 rad at 1 m/s: turn rates (per step) 0, 2, 0, 0 rad/s from step 1, so the rate
    # changes by 2 rad/s (8 rad/s^2 >= 4) at step 2, where the swerve starts, and at step 3, where it stops.
    # The velocity change of the swerve itself is 2 sin(0.25) = 0.49 m/s -> 1.98 m/s^2 < 2: linear never counts.
    flags = sudden_changes(headings_to_velocities([0.0, 0.0, 0.5, 0.5, 0.5]), DT)[:, 0]
    np.testing.assert_array_equal(flags, [False, False, True, True, False])
    flags = sudden_changes(headings_to_velocities([0.0, 0.0, 0.0, 0.5, 0.5, 0.5]), DT)[:, 0]
    np.testing.assert_array_equal(flags, [False, False, False, True, True, False])


def test_gentle_curve_does_not_count():
    # A steady turn rate of 0.8 rad/s never changes the turn rate.
    assert not sudden_changes(headings_to_velocities(0.2 * np.arange(12)), DT).any()


def test_standing_still_person_is_finite_and_never_counts():
    v = np.zeros((8, 3, 2))
    flags = sudden_changes(v, DT)
    assert flags.shape == (8, 3) and not flags.any()


def test_arrivals_are_ignored_when_asked():
    v = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 0.0]])[:, None]
    pos = np.array([[0.0, 0.0], [0.25, 0.0], [0.25, 0.0]])[:, None]
    goal = np.full((3, 1, 2), 0.0) + [0.3, 0.0]
    assert sudden_changes(v, DT, SVCRConfig(ignore_arrivals=False), pos, goal)[2, 0]
    assert not sudden_changes(v, DT, SVCRConfig(ignore_arrivals=True), pos, goal)[2, 0]


def test_rate_per_metre_and_zero_length():
    assert svcr(3, 6.0) == pytest.approx(0.5)
    assert svcr(0, 0.0) == 0.0
    assert math.isfinite(svcr(2, 0.0)) and svcr(2, 0.0) == pytest.approx(2 / 0.1)


def test_bad_thresholds_name_the_field():
    with pytest.raises(ConfigError, match="svcr.accel_threshold"):
        SVCRConfig(accel_threshold=0.0)
