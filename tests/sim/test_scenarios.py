"""Scenario generation: CrowdNav's exact cases, seeds, options and failure modes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from solonav.sim.scenarios import ScenarioError, case_seed, circle_crossing, make_scene, square_crossing
from solonav.utils.validation import ConfigError


@pytest.fixture(scope="module")
def crowdnav_cases(shared_data):
    return json.loads((shared_data / "crowdnav" / "test_cases.json").read_text())["cases"]


@pytest.mark.parametrize("scenario", ["circle_crossing", "square_crossing"])
def test_reproduces_every_crowdnav_case_exactly(crowdnav_cases, scenario):
    cases = crowdnav_cases[scenario]
    assert len(cases) == 600  # 100 validation + 500 test
    for case in cases:
        index = case["seed"] - {"val": 0, "test": 1000}[case["phase"]]
        scene = make_scene(scenario, case["phase"], index)
        assert scene.seed == case["seed"]
        np.testing.assert_array_equal(scene.robot_start, case["robot"]["start"])
        np.testing.assert_array_equal(scene.robot_goal, case["robot"]["goal"])
        np.testing.assert_array_equal(scene.human_starts, [h["start"] for h in case["humans"]],
                                      err_msg=f"{scenario} seed {case['seed']}")
        np.testing.assert_array_equal(scene.human_goals, [h["goal"] for h in case["humans"]],
                                      err_msg=f"{scenario} seed {case['seed']}")


def test_case_seeds_follow_crowdnav():
    assert case_seed("val", 3) == 3
    assert case_seed("test", 0) == 1000
    assert case_seed("train", 7) == 2007
    with pytest.raises(ConfigError, match="split"):
        case_seed("dev", 0)
    with pytest.raises(ConfigError, match="case index"):
        case_seed("test", 500)


def test_circle_crossing_geometry_and_spacing():
    for seed in range(50):
        scene = circle_crossing(seed)
        np.testing.assert_allclose(scene.human_goals, -scene.human_starts)
        radius = np.linalg.norm(scene.human_starts, axis=1)
        assert np.all(np.abs(radius - 4.0) <= np.sqrt(0.5))  # noise is at most 0.5 m per axis
        everyone = np.vstack([scene.robot_start, scene.human_starts])
        gaps = np.linalg.norm(everyone[:, None] - everyone[None], axis=-1) + np.eye(len(everyone)) * 10
        assert gaps.min() >= 0.3 + 0.3 + 0.2


def test_square_crossing_people_change_sides():
    for seed in range(50):
        scene = square_crossing(seed)
        assert np.all(np.sign(scene.human_starts[:, 0]) == -np.sign(scene.human_goals[:, 0]))
        assert np.all(np.abs(scene.human_starts) <= 5.0)


def test_human_num_option_and_unknown_option():
    assert make_scene("circle_crossing", "test", 0, human_num=10).n_humans == 10
    assert make_scene("circle_crossing", "test", 0, human_num=0).n_humans == 0
    with pytest.raises(ConfigError, match="unknown scenario option"):
        make_scene("circle_crossing", "test", 0, humans=3)
    with pytest.raises(ConfigError, match="human_num"):
        make_scene("circle_crossing", "test", 0, human_num=-1)
    with pytest.raises(ConfigError, match="scenario"):
        make_scene("corridor", "test", 0)


def test_overcrowded_scene_fails_clearly_after_bounded_retries():
    with pytest.raises(ScenarioError, match="could not place human .* after 200 tries"):
        circle_crossing(0, human_num=60, max_tries=200)


def test_a_case_range_past_its_split_is_refused_naming_both_ends():
    from solonav.sim.scenarios import case_range

    assert case_range("test", 498, 2) == range(498, 500)
    with pytest.raises(ConfigError, match=r"case index must be in \[0, 500\) for split 'test', but start 499 with "
                                          r"episodes 3 reaches case 501"):
        case_range("test", 499, 3)
    with pytest.raises(ConfigError, match="episodes must be >= 1, got 0"):
        case_range("val", 0, 0)


def test_a_scene_that_cannot_be_placed_is_a_config_error():
    with pytest.raises(ConfigError, match="could not place human"):
        make_scene("circle_crossing", "test", 0, human_num=1000)
