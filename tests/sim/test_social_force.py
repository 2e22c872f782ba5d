"""The social force crowd (PedSim's model): closed forms, hand-worked forces, avoidance, groups, queues, the hall."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.sim.forces import SocialForceParams, nearest_obstacle_points, social_force
from solonav.sim.humans import make_human_policy
from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.robot import ActionXY, RobotConfig
from solonav.sim.scenarios import GoalRegion, Scene, make_scene
from solonav.sim.social_force import SocialForceHumans
from solonav.sim.world import Event, HumanConfig, World, WorldConfig
from solonav.utils.validation import ConfigError


def scene(humans, goals, obstacles=(), v_pref=1.0, radius=0.3, robot_start=(0.0, -20.0), **kw) -> Scene:
    humans = np.array(humans, dtype=float).reshape(-1, 2)
    return Scene("test", 0, np.array(robot_start), np.array([0.0, 20.0]), math.pi / 2, humans,
                 np.array(goals, dtype=float).reshape(-1, 2), radius, v_pref, obstacles=ObstacleSet(tuple(obstacles)),
                 **kw)


def world(time_limit: float = 200.0, visible: bool = False, new_goal: bool = False, time_step: float = 0.25,
          **options) -> World:
    config = WorldConfig(time_step=time_step, time_limit=time_limit, robot=RobotConfig(visible=visible),
                         humans=HumanConfig(policy="social_force", new_goal_on_arrival=new_goal))
    return World(config, human_policy=SocialForceHumans(**options) if options else None)


def run(w: World, steps: int) -> np.ndarray:
    """Step with the robot standing still; the positions (steps + 1, N, 2), stopping early if the episode ends."""
    for _ in range(steps):
        if w.step(ActionXY(0.0, 0.0)).done:
            break
    return w.trajectory().human_pos


# --- parameters ------------------------------------------------------------------------------------------
def test_params_are_validated_by_name():
    assert SocialForceParams().relaxation_time == 0.5
    with pytest.raises(ConfigError, match=r"social_force\.relaxation_time must be > 0, got 0"):
        SocialForceParams(relaxation_time=0)
    with pytest.raises(ConfigError, match=r"social_force\.gamma must be > 0, got -1"):
        SocialForceHumans(gamma=-1)
    with pytest.raises(ConfigError, match=r"social_force\.obstacle_factor must be >= 0"):
        SocialForceHumans(obstacle_factor=-0.1)
    with pytest.raises(ConfigError, match=r"social_force\.max_substep must be finite, got nan"):
        SocialForceHumans(max_substep=float("nan"))
    with pytest.raises(ConfigError, match=r"social_force\.group_vision_angle .* got 200"):
        SocialForceHumans(group_vision_angle=200)
    with pytest.raises(ConfigError, match=r"unknown social_force option\(s\) \['tau'\]"):
        SocialForceHumans(tau=0.5)
    policy = make_human_policy("social_force", relaxation_time=0.3, social_factor=2.1)
    assert isinstance(policy, SocialForceHumans)
    assert (policy.params.relaxation_time, policy.params.social_factor) == (0.3, 2.1)
    assert isinstance(world().human_policy, SocialForceHumans)


# --- the forces by hand ----------------------------------------------------------------------------------
def test_social_force_by_hand_for_two_people_standing_1m_apart():
    # At rest, D = e = +x, theta = 0, B = gamma = 0.35: f = -E t - sign(0) E t_left = (-E, -E), E = exp(-1/0.35).
    e = math.exp(-1 / 0.35)
    f = social_force([[0.0, 0.0], [1.0, 0.0]], np.zeros((2, 2)), [[1.0, 0.0], [0.0, 0.0]], np.zeros((2, 2)))
    np.testing.assert_allclose(f, [[-e, -e], [e, e]], rtol=1e-12)


PEDSIM = SocialForceParams()


def libpedsim_social_force(p, v, q, w, params=PEDSIM):
    """libpedsim's Tagent::socialForce for one pair, transcribed line by line (scalar Python)."""
    diff = (q[0] - p[0], q[1] - p[1])
    length = math.hypot(*diff)
    e = (diff[0] / length, diff[1] / length)
    vel_diff = (v[0] - w[0], v[1] - w[1])
    iv = (params.lambda_importance * vel_diff[0] + e[0], params.lambda_importance * vel_diff[1] + e[1])
    il = math.hypot(*iv)
    t = (iv[0] / il, iv[1] / il)
    theta = math.atan2(e[1], e[0]) - math.atan2(t[1], t[0])  # Tangle angleTo: from t to e, wrapped
    theta = (theta + math.pi) % (2 * math.pi) - math.pi
    b = params.gamma * il
    fv = -math.exp(-length / b - (params.n_prime * b * theta) ** 2)
    fa = -(1.0 if theta >= 0 else -1.0) * math.exp(-length / b - (params.n * b * theta) ** 2)
    left = (-t[1], t[0])
    return (fv * t[0] + fa * left[0], fv * t[1] + fa * left[1])


def test_social_force_matches_libpedsim_and_is_antisymmetric():
    rng = np.random.default_rng(3)
    p, q = rng.uniform(-3, 3, (200, 2)), rng.uniform(-3, 3, (200, 2))
    v, w = rng.uniform(-1, 1, (200, 2)), rng.uniform(-1, 1, (200, 2))
    ours = social_force(p, v, q, w)
    expected = [libpedsim_social_force(*args) for args in zip(p, v, q, w, strict=True)]
    np.testing.assert_allclose(ours, expected, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(social_force(q, w, p, v), -ours, rtol=1e-12, atol=1e-15)


def test_nearest_obstacle_point_matches_the_obstacle_set():
    obstacles = make_scene("room", "test", 4).obstacles
    rng = np.random.default_rng(0)
    points = rng.uniform(-5, 5, (400, 2))
    points = points[obstacles.distance_to_points(points) > 1e-6]
    nearest, unit, signed = nearest_obstacle_points(obstacles, points)
    expected, distance = obstacles.nearest_points(points)
    np.testing.assert_allclose(signed, distance, atol=1e-12)
    np.testing.assert_allclose(nearest, expected, atol=1e-9)
    np.testing.assert_allclose(points - nearest, unit * distance[:, None], atol=1e-9)
    # By hand: a disc of radius 1 at the origin seen from (3, 0); a point inside a square is pushed out.
    disc = ObstacleSet((CircleObstacle((0.0, 0.0), 1.0),))
    n, u, d = nearest_obstacle_points(disc, [[3.0, 0.0]])
    np.testing.assert_allclose([*n[0], *u[0], d[0]], [1.0, 0.0, 1.0, 0.0, 2.0])
    square = ObstacleSet((PolygonObstacle.rectangle((0.0, 0.0), 2.0, 2.0),))
    n, u, d = nearest_obstacle_points(square, [[0.7, 0.1]])
    np.testing.assert_allclose([*n[0], *u[0], d[0]], [1.0, 0.1, 1.0, 0.0, -0.3], atol=1e-12)


# --- one person ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("tau", "v_pref", "time_step"), [(0.5, 1.0, 0.25), (0.8, 1.3, 0.25), (0.5, 1.0, 0.1)])
def test_desired_force_alone_follows_the_closed_form(tau, v_pref, time_step):
    # dv/dt = (v0 e - v) / tau from rest: v(t) = v0 (1 - exp(-t / tau)), x(t) = v0 (t - tau (1 - exp(-t / tau))).
    w = world(time_step=time_step, relaxation_time=tau)
    w.reset(scene([(0.0, 0.0)], [(1000.0, 0.0)], v_pref=v_pref))
    for k in range(1, 25):
        w.step(ActionXY(0.0, 0.0))
        t = k * time_step
        x = v_pref * (t - tau * (1 - math.exp(-t / tau)))
        x_before = v_pref * ((t - time_step) - tau * (1 - math.exp(-(t - time_step) / tau)))
        assert w.human_pos[0] == pytest.approx([x, 0.0], abs=1e-9)
        assert w.human_vel[0] == pytest.approx([(x - x_before) / time_step, 0.0], abs=1e-9)


def test_lone_person_accelerates_reaches_its_goal_and_stops():
    w = world()
    w.reset(scene([(0.0, 0.0)], [(4.0, 3.0)]))
    path = run(w, 60)
    speeds = np.linalg.norm(w.trajectory().human_vel[:, 0], axis=1)
    assert np.all(np.diff(speeds[:8]) > 0)  # speeding up toward v_pref
    assert speeds.max() <= 1.0 + 1e-12
    # Straight at the goal, 5 m away: within its radius after about 5 + tau + the slowing at the end.
    np.testing.assert_allclose(path[:, 0, 0] * 3.0 - path[:, 0, 1] * 4.0, 0.0, atol=1e-9)
    assert 5.0 < w.human_reach_time[0] < 7.0
    assert np.linalg.norm(path[-1, 0] - [4.0, 3.0]) < 0.05
    assert speeds[-1] < 0.05


# --- avoidance -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("offset", [0.0, 0.1])
def test_head_on_pair_keeps_apart_and_passes_on_the_right(offset):
    w = world()
    w.reset(scene([(-4.0, 0.0), (4.0, offset)], [(4.0, 0.0), (-4.0, offset)]))
    path = run(w, 64)
    gap = np.linalg.norm(path[:, 0] - path[:, 1], axis=1)
    assert gap.min() > 0.6  # never touching (radii 0.3 + 0.3)
    assert path[-1, 0, 0] > 3.5 and path[-1, 1, 0] < -3.5  # both got past
    # Each stepped to its own right: the one walking +x to negative y, the other to positive y.
    assert path[:, 0, 1].min() < -0.15
    assert path[:, 1, 1].max() > offset + 0.15


def test_wall_pushes_people_away_and_is_never_crossed():
    wall = PolygonObstacle.rectangle((2.1, 0.0), 0.2, 6.0)  # its face at x = 2
    w = world()
    w.reset(scene([(0.0, 0.0), (1.6, 2.0)], [(5.0, 0.0), (1.6, 2.0)], obstacles=[wall]))
    path = run(w, 80)
    # The first wants to go through the wall: it stops short, never touching it.
    assert path[:, 0, 0].max() < 2.0 - 0.3
    assert path[-1, 0, 0] > 1.0  # but it did walk up to it
    # The second stands 0.1 m from the wall with its goal where it is: pushed off, then it settles back a bit.
    assert path[1, 1, 0] < 1.6
    assert np.all(w.obstacles.distance_to_points(path.reshape(-1, 2)) > 0.3)


def test_visible_robot_is_avoided_invisible_robot_is_not():
    layout = scene([(-4.0, 0.0)], [(4.0, 0.0)], robot_start=(0.0, 0.0))
    seen = world(visible=True)
    seen.reset(layout)
    path = run(seen, 40)
    assert np.linalg.norm(path[:, 0], axis=1).min() > 0.6
    assert Event.COLLISION not in seen.trajectory().events
    assert path[-1, 0, 0] > 3.0
    unseen = world(visible=False)
    unseen.reset(layout)
    path = run(unseen, 40)
    assert unseen.trajectory().events[-1] is Event.COLLISION
    np.testing.assert_allclose(path[:, 0, 1], 0.0)  # straight through


# --- groups, limits, degenerate states -------------------------------------------------------------------
def test_group_members_close_up_and_stay_together():
    # Two people 2 m apart, one behind the other, heading for the same far goal.
    layout = dict(humans=[(2.0, 0.0), (0.0, 0.0)], goals=[(60.0, 0.0), (60.0, 0.0)])
    alone = world()
    alone.reset(scene(**layout))
    apart = run(alone, 40)
    together = world()
    together.reset(scene(**layout, groups=[[0, 1]]))
    close = run(together, 40)
    gap_alone = np.linalg.norm(apart[:, 0] - apart[:, 1], axis=1)
    gap_group = np.linalg.norm(close[:, 0] - close[:, 1], axis=1)
    assert gap_alone[-1] > 1.9  # strangers keep their distance
    assert gap_group[-1] < 1.2  # the leader waits (gaze) and both draw together (coherence)
    # The gaze force is strong (PedSim's factor 3 times the 2 m lag): the leader even steps back a little, and
    # like PedSim's people (no contact force) the two brush each other before the group repulsion parts them.
    assert gap_group.min() > 0.4
    assert gap_group[-8:].min() > 0.6
    assert close[-1, :, 0].mean() > 6.0  # still walking on


def test_speeds_never_exceed_v_pref_in_a_dense_crowd():
    rng = np.random.default_rng(1)
    n = 40
    starts = rng.uniform(-4, 4, (n, 2))
    goals = -starts
    v_pref = rng.uniform(0.5, 1.5, n)
    w = world(visible=True)
    w.reset(scene(starts, goals, obstacles=[CircleObstacle((0.0, 0.0), 0.8)], v_pref=v_pref,
                  robot_start=(0.0, -4.5), groups=[[0, 1, 2], [3, 4]]))
    run(w, 120)
    trajectory = w.trajectory()
    speeds = np.linalg.norm(trajectory.human_vel, axis=2)
    assert np.all(np.isfinite(trajectory.human_pos))
    assert np.all(speeds <= v_pref[None] * (1 + 1e-12))


def test_no_nan_for_coincident_people_on_their_goal_or_with_a_degenerate_interaction():
    w = world(visible=True)
    # 0 and 1 on the same spot with the same goal; 2 on its goal, far from all; 3 and 4 given velocities that make the
    # interaction vector D = lambda (v3 - v4) + e exactly zero.
    humans = [(0.0, 0.0), (0.0, 0.0), (30.0, 30.0), (2.0, -3.0), (3.0, -3.0)]
    goals = [(20.0, 0.0), (20.0, 0.0), (30.0, 30.0), (2.0, -3.0), (3.0, -3.0)]
    w.reset(scene(humans, goals, robot_start=(-3.0, 3.0)))
    w.human_vel[3] = (-0.5, 0.0)
    path = run(w, 20)
    trajectory = w.trajectory()
    assert len(path) == 21
    assert np.all(np.isfinite(trajectory.human_pos)) and np.all(np.isfinite(trajectory.human_vel))
    assert np.linalg.norm(w.human_pos[0] - w.human_pos[1]) > 0.5  # pushed apart, then walking side by side
    assert w.human_pos[:2, 0].min() > 2.0
    assert np.linalg.norm(trajectory.human_vel[1, 2]) == 0.0  # at its goal, alone: it stays put
    assert np.all(w.human_pos[2] == [30.0, 30.0])
    # Someone standing right on the (visible) robot: no direction between them, no force, no NaN.
    w.reset(scene([(-3.0, 3.0)], [(-3.0, 6.0)], robot_start=(-3.0, 3.0)))
    velocity = w.human_policy.velocities(w)
    assert np.all(np.isfinite(velocity)) and velocity[0, 1] > 0


# --- the queue -------------------------------------------------------------------------------------------
def queue_scene(offset: float = 0.0, exit_goal=(5.0, -5.0), goal_region=None) -> Scene:
    counter = PolygonObstacle.rectangle((0.0, 1.0), 3.0, 0.6)  # its front face at y = 0.7
    slots = np.array([(0.0, -0.1), (0.0, -1.0), (0.0, -1.9)])
    extras = {"queue_members": [0, 1, 2], "queue_service_time": 3.0}
    if exit_goal is not None:
        extras["queue_exit_goal"] = exit_goal
    return scene(slots + [offset, 0.0], slots, obstacles=[counter], queue=slots, extras=extras,
                 goal_region=goal_region)


def test_queue_members_wait_at_their_slots_and_the_head_leaves_after_the_service_time():
    layout = queue_scene(offset=0.4)
    layout.extras["queue_service_time"] = 5.0
    w = world()
    w.reset(layout)
    policy = w.human_policy
    run(w, 16)  # 4 s: everyone has walked over to its slot and stands there
    assert np.all(np.linalg.norm(w.human_pos - layout.queue, axis=1) < 0.15)
    assert np.all(np.linalg.norm(w.human_vel, axis=1) < 0.05)
    assert policy.served == [] and policy.queue == [0, 1, 2]
    run(w, 84)
    served = policy.served
    assert [h for _, h in served] == [0, 1, 2]
    # The head stood within 0.5 m of the head slot from the start: it leaves once served for 5 s. The next
    # ones first move up (into the service radius), then are served for 5 s each.
    assert served[0][0] == pytest.approx(5.0)
    assert np.all(np.diff([t for t, _ in served]) >= 5.0)
    assert np.linalg.norm(w.human_pos[0] - [5.0, -5.0]) < 0.5  # the first went to the exit
    assert policy.queue == [] and w.human_goal[2] == pytest.approx([5.0, -5.0])


def test_queue_head_leaves_exactly_after_the_service_time_when_already_at_the_counter():
    w = world()
    w.reset(queue_scene())
    run(w, 11)
    assert w.human_policy.served == []
    run(w, 1)  # 12 steps of 0.25 s = 3.0 s
    assert w.human_policy.served == [(3.0, 0)]
    assert w.human_goal[0] == pytest.approx([5.0, -5.0])
    np.testing.assert_allclose(w.human_goal[1:], w.scene.queue[:2])


def test_queue_exit_from_the_goal_region_and_bad_queues():
    points = ((4.0, -4.0), (-4.0, -4.0))
    w = world()
    w.reset(queue_scene(exit_goal=None, goal_region=GoalRegion("points", points)))
    run(w, 12)
    assert tuple(w.human_goal[0]) in points
    bad = queue_scene()
    bad.extras["queue_members"] = [0, 0]
    with pytest.raises(ConfigError, match="queue_members"):
        world().reset(bad)
    bad.extras["queue_members"] = [0, 7]
    with pytest.raises(ConfigError, match=r"queue_members.*got 7"):
        world().reset(bad)
    bad = queue_scene(exit_goal=None)
    with pytest.raises(ConfigError, match="queue_exit_goal"):
        world().reset(bad)
    bad = queue_scene()
    bad.extras["queue_service_time"] = -1
    with pytest.raises(ConfigError, match="queue_service_time"):
        world().reset(bad)


# --- the hall, end to end --------------------------------------------------------------------------------
def test_hall_episode_stays_sane():
    config = WorldConfig(time_limit=100.0, robot=RobotConfig(visible=True),
                         humans=HumanConfig(policy="social_force", new_goal_on_arrival=True))
    w = World(config)
    hall = make_scene("hall", "train", 0)
    w.reset(hall)
    path = run(w, 300)
    trajectory = w.trajectory()
    assert len(path) == 301 and not w.done  # 75 s without anyone walking into the (visible) robot
    assert np.all(np.isfinite(path)) and np.all(np.isfinite(trajectory.human_vel))
    speeds = np.linalg.norm(trajectory.human_vel, axis=2)
    assert np.all(speeds <= hall.human_v_pref[None] * (1 + 1e-12))
    assert np.all(np.abs(path) < 15.0 - 0.3)  # inside the walls
    clearance = w.obstacles.distance_to_points(path.reshape(-1, 2)) - 0.3
    assert clearance.min() > -0.05  # nobody inside the furniture
    gaps = np.linalg.norm(path[:, :, None] - path[:, None], axis=-1) + np.eye(hall.n_humans) * 100
    # Like PedSim's people (no contact force), they may brush past each other, but never walk through anyone.
    assert gaps.min() > 0.25
    for group in hall.groups:
        spread = np.linalg.norm(path[:, group] - path[:, group].mean(axis=1, keepdims=True), axis=-1)
        assert spread.max() < 2.0, group
    # The queue: the first served after its 8 s at the counter, then one after another, 8 s apart at least.
    times = [t for t, _ in w.human_policy.served]
    assert [h for _, h in w.human_policy.served[:2]] == [0, 1]
    assert times[0] == pytest.approx(8.0) and len(times) >= 4 and np.all(np.diff(times) >= 8.0)
    # Everyone else wanders: many arrivals, each followed by a new goal.
    assert np.isfinite(w.human_reach_time[6:]).sum() >= 15
    walked = np.linalg.norm(np.diff(path[:, 6:], axis=0), axis=-1).sum(axis=0)
    assert walked.min() > 10.0


def test_hall_episode_with_the_default_world_runs_to_its_end():
    # CrowdNav's defaults: 25 s time limit, an invisible robot (people may walk into it, ending the episode).
    w = World(WorldConfig(humans=HumanConfig(policy="social_force", new_goal_on_arrival=True)))
    w.reset(make_scene("hall", "train", 0))
    steps = 0
    while not w.done:
        result = w.step(ActionXY(0.0, 0.0))
        steps += 1
    assert result.event in (Event.TIMEOUT, Event.COLLISION)
    assert steps == 97 or result.event is Event.COLLISION  # the timeout comes on the step starting at 24 s
    trajectory = w.trajectory()
    assert np.all(np.isfinite(trajectory.human_pos))
    assert np.all(np.linalg.norm(trajectory.human_vel, axis=2) <= 1.0 + 1e-12)
