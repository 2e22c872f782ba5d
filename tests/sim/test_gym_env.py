"""The Gymnasium environment: API conformance, seeding, episode ends, rewards, errors and rendering."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import solonav.sim.gym_env as gym_env
from solonav.sim.crowdnav_reward import RewardConfig
from solonav.sim.gym_env import CrowdNavEnv, register_envs
from solonav.sim.scenarios import CrowdNavLayout, make_scene
from solonav.sim.world import Event, WorldConfig
from solonav.utils.validation import ConfigError

IDS = ["solonav/CrowdNav-v0", "solonav/CrowdNavUnicycle-v0"]
EMPTY = {"layout": CrowdNavLayout(human_num=0)}

# Positions are unbounded and the unicycle's turn rate is in rad/s: check_env says so, which is expected.
pytestmark = pytest.mark.filterwarnings("ignore:.*Box (observation|action) space.*:UserWarning")


@pytest.mark.parametrize("include_scan", [False, True])
@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes(env_id, include_scan):
    env = gymnasium.make(env_id, include_scan=include_scan)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert ("scan" in obs) == include_scan
    env.close()


def test_registration_is_idempotent_and_kinematics_match():
    register_envs()
    register_envs()
    for env_id in IDS:
        assert env_id in gymnasium.registry
    holo = gymnasium.make(IDS[0]).unwrapped
    uni = gymnasium.make(IDS[1]).unwrapped
    assert holo.config.robot.kinematics == "holonomic"
    assert uni.config.robot.kinematics == "unicycle"
    np.testing.assert_allclose(holo.action_space.low, [-1.0, -1.0])
    np.testing.assert_allclose(uni.action_space.low[0], 0.0)


def test_observation_layout_matches_scene():
    env = CrowdNavEnv(split="test", max_humans=7, include_scan=True)
    obs, info = env.reset(seed=3)
    scene = make_scene("circle_crossing", "test", 3)
    assert info["case"] == 3 and info["scene_seed"] == scene.seed
    np.testing.assert_allclose(obs["robot"], [0, -4, 0, 0, np.pi / 2, 0, 4, 0.3, 1.0], rtol=1e-6)
    assert obs["humans"].shape == (7, 5) and obs["humans"].dtype == np.float32
    np.testing.assert_array_equal(obs["humans_mask"], [1, 1, 1, 1, 1, 0, 0])
    np.testing.assert_allclose(obs["humans"][:5, :2], scene.human_starts, rtol=1e-6)
    np.testing.assert_allclose(obs["humans"][:5, 4], 0.3, rtol=1e-6)
    assert not obs["humans"][5:].any()
    assert obs["scan"].shape == (360,) and np.isfinite(obs["scan"]).all()
    assert obs["scan"].max() <= env.config.lidar.range_max
    assert obs in env.observation_space


def test_more_humans_than_slots_keeps_the_nearest():
    env = CrowdNavEnv(split="test", max_humans=2)
    obs, _ = env.reset(seed=0)
    scene = make_scene("circle_crossing", "test", 0)
    dist = np.linalg.norm(scene.human_starts - scene.robot_start, axis=1)
    np.testing.assert_allclose(obs["humans"][:, :2], scene.human_starts[np.argsort(dist)[:2]], rtol=1e-6)
    assert obs["humans_mask"].tolist() == [1, 1]


def test_lidar_mode_has_robot_and_scan_only():
    env = CrowdNavEnv(observation="lidar")
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"robot", "scan"}


def _rollout(env, seed, n_resets=3, n_steps=6):
    env.action_space.seed(seed)
    records = []
    obs, info = env.reset(seed=seed)
    for _ in range(n_resets):
        records.append((obs, info["case"]))
        for _ in range(n_steps):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            records.append((obs, reward))
            if terminated or truncated:
                break
        obs, info = env.reset()
    return records


def _same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple):
        return all(_same(x, y) for x, y in zip(a, b, strict=True))
    return np.array_equal(a, b)


def test_same_seed_same_sequence_and_successive_cases():
    first = _rollout(CrowdNavEnv(split="val"), seed=11)
    second = _rollout(CrowdNavEnv(split="val"), seed=11)
    assert len(first) == len(second)
    assert all(_same(a, b) for a, b in zip(first, second, strict=True))
    cases = [r[1] for r in first if isinstance(r[1], int)]
    assert cases[:3] == [11, 12, 13]
    other = _rollout(CrowdNavEnv(split="val"), seed=12)
    assert not _same(first[0][0], other[0][0])


def test_unseeded_first_case_comes_from_np_random():
    cases = []
    for _ in range(2):
        env = CrowdNavEnv(split="test")
        env.np_random = np.random.default_rng(7)
        cases.append(env.reset()[1]["case"])
    assert cases[0] == cases[1] == int(np.random.default_rng(7).integers(500))


def test_options_pick_cases_and_later_resets_follow_on():
    env = CrowdNavEnv(split="test")
    env.reset(seed=5)
    _, info = env.reset(options={"index": 42, "split": "val"})
    assert (info["case"], info["split"]) == (42, "val")
    _, info = env.reset()
    assert (info["case"], info["split"]) == (43, "val")
    with pytest.raises(ConfigError, match="index"):
        env.reset(options={"index": 100})
    with pytest.raises(ConfigError, match="unknown reset option"):
        env.reset(options={"case": 1})


def test_a_recorded_scene_has_its_own_cases():
    env = CrowdNavEnv("zara1", split="test")
    _, info = env.reset(seed=150)
    assert (info["case"], info["split"]) == (50, "test")  # its 100 test cases, not CrowdNav's 500
    with pytest.raises(ConfigError, match=r"index must be an integer in \[0, 100\)"):
        env.reset(options={"index": 100})
    with pytest.raises(ConfigError, match="scenario 'zara1' has no 'train' cases"):
        CrowdNavEnv("zara1")
    with pytest.raises(ConfigError, match="scenario 'zara1' has no 'train' cases"):
        env.reset(options={"split": "train"})


def _run(env, action, seed=0):
    env.reset(seed=seed)
    while True:
        obs, reward, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32))
        if terminated or truncated:
            return obs, reward, terminated, truncated, info


@pytest.mark.parametrize("kinematics", ["holonomic", "unicycle"])
def test_standing_still_times_out(kinematics):
    env = CrowdNavEnv(world_config=WorldConfig(time_limit=5.0), kinematics=kinematics, scenario_options=EMPTY)
    obs, reward, terminated, truncated, info = _run(env, [0.0, 0.0])
    assert info["event"] == "timeout" and truncated and not terminated
    assert reward == RewardConfig().timeout
    assert info["time"] == pytest.approx(4.25)  # CrowdNav stops once the clock has reached time_limit - 1
    np.testing.assert_allclose(obs["robot"][:2], [0.0, -4.0])
    assert obs["humans_mask"].sum() == 0


@pytest.mark.parametrize("kinematics", ["holonomic", "unicycle"])
def test_straight_to_goal_succeeds(kinematics):
    env = CrowdNavEnv(kinematics=kinematics, scenario_options=EMPTY)
    action = [0.0, 1.0] if kinematics == "holonomic" else [1.0, 0.0]  # the robot starts facing its goal
    obs, reward, terminated, truncated, info = _run(env, action)
    assert info["event"] == "success" and terminated and not truncated
    assert reward == 1.0
    assert np.linalg.norm(obs["robot"][:2] - obs["robot"][5:7]) < 0.3


def test_rewards_follow_events_crowdnav_style():
    env = CrowdNavEnv(split="test")
    cfg, seen = RewardConfig(), set()
    for case in range(4):
        env.reset(seed=case)
        done = False
        while not done:
            _, reward, terminated, truncated, info = env.step(np.array([0.0, 0.6], np.float32))
            done = terminated or truncated
            seen.add(info["event"])
            expected = {"success": cfg.success, "collision": cfg.collision, "timeout": cfg.timeout,
                        "nothing": 0.0}.get(info["event"])
            if info["event"] == "discomfort":
                expected = (info["min_gap"] - 0.2) * 0.5 * 0.25
                assert -0.025 <= reward < 0
            assert reward == pytest.approx(expected)
            assert terminated == (info["event"] in ("success", "collision"))
            assert truncated == (info["event"] == "timeout")
    assert {"nothing", "discomfort"} <= seen
    assert seen & {"success", "collision"}
    assert RewardConfig().reward(Event.DISCOMFORT, 0.1, 0.2, 0.25) == pytest.approx(-0.0125)


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf]])
def test_non_finite_action_is_refused(bad):
    env = CrowdNavEnv()
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action must be finite"):
        env.step(np.array(bad))
    with pytest.raises(ConfigError, match="2 components"):
        env.step(np.zeros(3))
    for word in ("fwd", ["fast", 0.0], {"vx": 1.0}):
        with pytest.raises(ConfigError, match=r"action must be 2 numbers \(vx, vy\), got "):
            env.step(word)


def test_bad_configuration_is_refused():
    with pytest.raises(ConfigError, match="max_humans"):
        CrowdNavEnv(max_humans=0)
    with pytest.raises(ConfigError, match="observation"):
        CrowdNavEnv(observation="pixels")
    with pytest.raises(ConfigError, match="scenario"):
        CrowdNavEnv(scenario="nowhere")
    with pytest.raises(ConfigError, match="render_mode"):
        CrowdNavEnv(render_mode="human")


def test_render_rgb_array():
    env = gymnasium.make(IDS[0], render_mode="rgb_array", render_size=(320, 240))
    env.reset(seed=1)
    first = env.render()
    assert isinstance(first, np.ndarray) and first.dtype == np.uint8 and first.shape == (240, 320, 3)
    for _ in range(4):
        env.step(np.array([0.0, 1.0], np.float32))
    second = env.render()
    assert second.shape == first.shape and not np.array_equal(first, second)
    assert len(np.unique(second.reshape(-1, 3), axis=0)) > 10  # something was drawn
    env.close()
    env.close()  # closing twice is allowed


def test_render_without_people():
    env = CrowdNavEnv(scenario_options=EMPTY, render_mode="rgb_array", kinematics="unicycle")
    env.reset(seed=0)
    env.step(np.array([1.0, 0.5], np.float32))
    assert env.render().shape == (480, 480, 3)
    with pytest.warns(UserWarning, match="render_mode"):
        assert CrowdNavEnv().render() is None  # no render_mode: a warning, no frame


def test_module_registers_on_import():
    assert set(gym_env.ENV_IDS) <= set(gymnasium.registry)


def test_the_hall_env_has_the_halls_crowd_and_time_limit():
    env = CrowdNavEnv(scenario="hall", observation="lidar")
    assert env.world.config.humans.policy == "social_force" and env.world.config.time_limit == 55.0
    assert CrowdNavEnv(world_config=WorldConfig(time_limit=5.0)).world.config.time_limit == 5.0
