"""The ETH/UCY replay: interpolation, presence, a crowd that never reacts, the social-force variant, the cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.sim.humans import make_human_policy
from solonav.sim.replay import (
    RECORDINGS,
    SPLIT_SIZES,
    ReplayTracks,
    load_recording,
    park_positions,
)
from solonav.sim.robot import RobotConfig
from solonav.sim.scenarios import SCENARIOS, Scene, make_scene, split_size
from solonav.sim.world import Event, HumanConfig, World, WorldConfig, scenario_world_config
from solonav.utils.validation import ConfigError


def tracks(*people, frames: int | None = None, frame_dt: float = 0.4) -> ReplayTracks:
    """Tracks from ``(first_frame, [(x, y), ...])`` per person."""
    frames = frames or max(first + len(points) for first, points in people)
    pos = np.zeros((frames, len(people), 2))
    present = np.zeros((frames, len(people)), dtype=bool)
    for i, (first, points) in enumerate(people):
        pos[first:first + len(points), i] = points
        present[first:first + len(points), i] = True
    return ReplayTracks(frame_dt, pos, present, park_positions(len(people)))


def replay_scene(t: ReplayTracks, robot_start=(0.0, -3.0), robot_goal=(0.0, 30.0), time_limit=20.0) -> Scene:
    starts, _, _ = t.at(0.0)
    return Scene("hand", 0, np.array(robot_start), np.array(robot_goal), math.pi / 2, starts, starts, 0.3, 1.0,
                 extras={"replay": t, "human_policy": "replay", "time_limit": time_limit})


def replay_world(policy: str = "replay", visible: bool = True, time_limit: float = 10.0) -> World:
    return World(WorldConfig(time_limit=time_limit, robot=RobotConfig(visible=visible),
                             humans=HumanConfig(policy=policy)))


def run(world: World, scene: Scene, command=(0.0, 0.0)) -> list:
    world.reset(scene)
    events = []
    while not world.done:
        events.append(world.step(command))
    return events


# --- tracks ---------------------------------------------------------------------------------------------------------
def test_a_two_frame_track_is_at_its_midpoint_at_half_time():
    t = tracks((0, [(0.0, 0.0), (0.4, 0.8)]))
    pos, vel, on = t.at(0.2)
    assert on.tolist() == [True]
    np.testing.assert_allclose(pos, [[0.2, 0.4]])
    np.testing.assert_allclose(vel, [[1.0, 2.0]])  # (0.4, 0.8) m in 0.4 s
    pos, vel, on = t.at(0.4)  # the last frame: there, with the last segment's velocity
    assert on.tolist() == [True]
    np.testing.assert_allclose(pos, [[0.4, 0.8]])
    np.testing.assert_allclose(vel, [[1.0, 2.0]])


def test_people_are_absent_outside_their_track_parked_at_rest():
    t = tracks((2, [(1.0, 1.0), (1.4, 1.0), (1.8, 1.0)]), (0, [(5.0, 5.0)] * 6))
    for time, expected in ((0.0, [False, True]), (0.79, [False, True]), (0.8, [True, True]), (1.6, [True, True]),
                           (1.7, [False, True]), (2.0, [False, True]), (2.1, [False, False]), (5.0, [False, False])):
        pos, vel, on = t.at(time)
        assert on.tolist() == expected, time
        for i in np.flatnonzero(~on):
            np.testing.assert_array_equal(pos[i], park_positions(2)[i])
            np.testing.assert_array_equal(vel[i], [0.0, 0.0])
    parks = park_positions(3)
    assert np.linalg.norm(parks[1] - parks[0]) == 50.0 and np.linalg.norm(parks[0]) > 1e4


def test_the_world_leaves_absent_people_out_of_sensing_collisions_and_the_mask_is_recorded():
    # Person 0 exists from frame 2 (0.8 s) to frame 3 (1.2 s), 2 m ahead of the robot; person 1 stands 2 m to its
    # right throughout.
    t = tracks((2, [(-0.4, 2.0), (0.0, 2.0)]), (0, [(2.0, 0.0)] * 20))
    world = replay_world(time_limit=3.0)
    obs = world.reset(replay_scene(t, robot_start=(0.0, 0.0)))
    assert obs.humans.ids.tolist() == [1] and obs.people.ids.tolist() == [1]
    world.step((0.0, 0.0))
    world.step((0.0, 0.0))
    world.step((0.0, 0.0))
    obs = world.step((0.0, 0.0)).observation  # t = 1.0 s: both present
    assert world.time == 1.0 and obs.humans.ids.tolist() == [0, 1]
    np.testing.assert_allclose(obs.humans.positions[0], [-0.2, 2.0])
    traj = world.trajectory()
    assert traj.human_active[:, 0].tolist() == [False, False, False, False, True]
    assert traj.human_active[:, 1].all()


class Vanishing:
    """A crowd model of one person standing on the robot who is absent: nothing may sense or hit them."""

    def reset(self, world):
        world.human_active = np.array([False])

    def velocities(self, world):
        return np.zeros((1, 2))


def test_an_absent_person_is_not_sensed_and_not_collided_with():
    scene = Scene("hand", 0, np.zeros(2), np.array([0.0, 5.0]), math.pi / 2, [(0.0, 0.1)], [(0.0, 0.1)], 0.3, 1.0)
    world = World(WorldConfig(time_limit=3.0), human_policy=Vanishing())
    obs = world.reset(scene)
    assert len(obs.humans) == 0 and len(obs.people) == 0
    assert np.isinf(obs.scan.ranges).all()  # nothing within range: the person 0.1 m away is not there
    result = world.step((0.0, 0.0))
    assert result.event is Event.NOTHING and math.isinf(result.min_gap)


# --- pure replay --------------------------------------------------------------------------------------------------
def test_pure_replay_walks_through_a_robot_in_the_way_exactly_on_the_recording():
    # A person walking along x at 1 m/s from (-3, 0); the robot stands at the origin, visible.
    walk = [(-3.0 + 0.4 * k, 0.0) for k in range(16)]
    t = tracks((0, walk))
    world = replay_world()
    events = run(world, replay_scene(t, robot_start=(0.0, 0.0)))
    assert events[-1].event is Event.COLLISION and events[-1].info["with"] == "human 0"
    traj = world.trajectory()
    # Gap below zero once the centres are under 0.6 m apart: x > -0.6, the step from 2.25 s to 2.5 s.
    assert traj.times[-1] == pytest.approx(2.5)
    np.testing.assert_allclose(traj.human_pos[:, 0, 0], -3.0 + traj.times, atol=1e-12)
    np.testing.assert_allclose(traj.human_pos[:, 0, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(traj.human_vel[:, 0], [[1.0, 0.0]] * len(traj.times), atol=1e-12)


def test_pure_replay_puts_everyone_on_the_recorded_rows_whatever_the_robot_does(shared_data):
    """At every annotated frame the episode reaches (0.25 s steps meet 0.4 s frames every 2 s), the people are at
    the recording file's own rows, read here independently, with the robot driving straight through the crowd."""
    scene = make_scene("zara1", "test", 4)
    rows = {}
    with open(shared_data / "ethucy" / "raw" / "all_data" / "crowds_zara01.txt") as f:
        for line in f:
            frame, ped, x, y = line.split()
            rows.setdefault(int(float(frame)), []).append((float(x), float(y)))
    frames = sorted(rows)
    first = frames[0] + 10 * scene.extras["first_frame"]
    world = World(scenario_world_config("zara1", WorldConfig(robot=RobotConfig(visible=True))))
    world.reset(scene)
    direction = (scene.robot_goal - scene.robot_start) / np.linalg.norm(scene.robot_goal - scene.robot_start)
    checked = 0
    while True:
        if abs(world.time / 2.0 - round(world.time / 2.0)) < 1e-9:
            frame = first + 50 * round(world.time / 2.0)
            present = world.human_pos[world.human_active]
            recorded = np.array(sorted(rows.get(frame, [])))
            np.testing.assert_allclose(np.array(sorted(map(tuple, present))), recorded.reshape(-1, 2), atol=1e-9)
            checked += 1
        if world.done:
            break
        world.step(tuple(direction))
    assert checked >= 2


# --- the social-force variant --------------------------------------------------------------------------------------
def _walk_past_a_standing_robot(robot: tuple[float, float]) -> np.ndarray:
    """The social-force replay of a person walking along x at 1 m/s for 10 s, a visible robot standing at ``robot``."""
    walk = [(-5.0 + 0.4 * k, 0.0) for k in range(26)]
    world = replay_world("replay_social_force", visible=True, time_limit=11.0)
    events = run(world, replay_scene(tracks((0, walk)), robot_start=robot))
    assert all(e.event is not Event.COLLISION for e in events)
    traj = world.trajectory()
    present = traj.human_active[:, 0] if traj.human_active is not None else np.ones(len(traj.times), bool)
    assert present[:40].all()  # there from 0 s to the end of the track at 10 s
    return traj.human_pos[present, 0]


def test_the_same_walk_in_pure_replay_hits_the_robot():
    world = replay_world(time_limit=11.0)
    events = run(world, replay_scene(tracks((0, [(-5.0 + 0.4 * k, 0.0) for k in range(26)])), robot_start=(0.0, 0.2)))
    assert events[-1].event is Event.COLLISION


def test_the_social_force_variant_keeps_to_its_route_and_goes_round_a_robot_on_it():
    alone = _walk_past_a_standing_robot((0.0, 20.0))  # out of everyone's range
    assert np.abs(alone[:, 1]).max() < 1e-9  # nothing pushes it sideways
    assert np.abs(alone[:, 0] - (-5.0 + np.arange(len(alone)) * 0.25)).max() < 0.15  # it keeps up with its route
    around = _walk_past_a_standing_robot((0.0, 0.2))  # 0.2 m off the route: pure replay walks into it
    side = np.abs(around[:, 1])
    assert side.max() > 0.3  # it went round the robot ...
    assert side.max() < 1.5  # ... close to its route
    assert abs(around[-1, 1]) < 0.1 and around[-1, 0] > 4.0  # and came back to it (the route ends at x = 5)


# --- the cases --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(RECORDINGS))
def test_cases_are_reproducible_by_index_and_fair(name):
    a, b, other = make_scene(name, "test", 7), make_scene(name, "test", 7), make_scene(name, "val", 7)
    for field in ("robot_start", "robot_goal", "human_starts", "human_goals"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    np.testing.assert_array_equal(a.extras["replay"].positions, b.extras["replay"].positions)
    assert a.extras["first_frame"] == b.extras["first_frame"]
    assert not np.array_equal(a.robot_start, other.robot_start)
    assert 8.0 <= np.linalg.norm(a.robot_goal - a.robot_start) <= 12.0
    pos, _, on = a.extras["replay"].at(0.0)
    assert on.any()
    assert np.linalg.norm(pos[on] - a.robot_start, axis=1).min() >= 0.8  # 0.3 + 0.3 + 0.2 clear at the start
    recording = load_recording(str(load_path(name, a.extras["recording"])))
    assert recording.on_walked_ground(np.stack([a.robot_start, a.robot_goal])).all()
    assert a.extras["time_limit"] == 35.0 and scenario_world_config(name).time_limit == 35.0
    assert scenario_world_config(name).humans.policy == "replay"
    assert a.human_radii.tolist() == [0.3] * a.n_humans


def load_path(name: str, stem: str):
    from solonav.sim.replay import default_data_root

    assert f"{stem}.txt" in RECORDINGS[name]
    return default_data_root() / "raw" / "all_data" / f"{stem}.txt"


def test_the_scenes_have_their_own_split_sizes():
    assert SCENARIOS.info("zara1")["split_sizes"] == SPLIT_SIZES == {"val": 100, "test": 100}
    assert split_size("test", "zara1") == 100 and split_size("test", "circle_crossing") == 500
    make_scene("zara1", "test", 99)
    with pytest.raises(ConfigError, match=r"\[0, 100\) for split 'test' of scenario 'zara1', got 100"):
        make_scene("zara1", "test", 100)
    with pytest.raises(ConfigError, match="scenario 'eth' has no 'train' cases"):
        make_scene("eth", "train", 0)


def test_bad_scene_and_option_names_are_refused_by_name():
    with pytest.raises(ConfigError, match="unknown scenario 'zara3'"):
        make_scene("zara3")
    with pytest.raises(ConfigError, match=r"unknown scenario option\(s\) \['human_num'\] for hotel"):
        make_scene("hotel", human_num=3)
    with pytest.raises(ConfigError, match="replay.frame_dt must be"):
        make_scene("eth", frame_dt=-0.4)
    with pytest.raises(ConfigError, match="replay.max_distance"):
        make_scene("univ", min_distance=10.0, max_distance=9.0)
    with pytest.raises(ConfigError, match="does not exist"):
        make_scene("zara2", data="/nonexistent")
    with pytest.raises(ConfigError, match="unknown human policy 'replay_sf'"):
        make_human_policy("replay_sf")
    with pytest.raises(ConfigError, match="the replay crowd takes no options"):
        make_human_policy("replay", speed=2.0)
    with pytest.raises(ConfigError, match="unknown social_force option"):
        make_human_policy("replay_social_force", speed=2.0)
    with pytest.raises(ConfigError, match="replay_social_force.lookahead"):
        make_human_policy("replay_social_force", lookahead=0.0)
    world = replay_world()
    with pytest.raises(ConfigError, match="scene 'circle_crossing' has no recorded tracks"):
        world.reset(make_scene("circle_crossing"))
