"""Table IV: metrics that leave absent (not yet recorded / gone) people out, the benchmark on the recorded scenes,
and the serial runner's single torch thread."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from solonav.eval.benchmark import BenchmarkConfig, run_benchmark, world_config
from solonav.eval.metrics import episode_metrics, invasion_counts
from solonav.sim.world import Event, Trajectory
from solonav.utils.validation import ConfigError


def still_robot_beside(person_y: float, active_column, steps: int = 4, vel=None) -> Trajectory:
    """A robot standing at the origin, one person standing at (0, person_y), present as ``active_column`` says."""
    t = steps + 1
    robot = np.zeros((t, 2))
    pos = np.tile([[0.0, person_y]], (t, 1, 1))
    vel = np.zeros((t, 1, 2)) if vel is None else vel
    active = np.asarray(active_column, bool).reshape(t, 1)
    return Trajectory(np.arange(t) * 0.25, robot, np.zeros_like(robot), np.zeros(t), pos, vel, pos + [0.0, 50.0],
                      np.zeros((steps, 2)), np.full(steps, 1.0), [Event.NOTHING] * steps, human_active=active)


def test_an_absent_person_is_never_invaded_and_appearing_close_counts_once():
    # 1.0 m away: gap 0.4 m, inside a lone person's 1.53 m circle (test_metrics' hand-worked radius).
    assert invasion_counts(still_robot_beside(1.0, [True] * 5), 0.3, np.array([0.3])) == (1, 1)  # inside at start
    assert invasion_counts(still_robot_beside(1.0, [False] * 5), 0.3, np.array([0.3])) == (0, 0)
    assert invasion_counts(still_robot_beside(1.0, [False, False, True, True, True]), 0.3, np.array([0.3])) == (1, 1)
    # Present, absent, present again: two entries, as an outside-inside-outside-inside walk would be.
    assert invasion_counts(still_robot_beside(1.0, [True, False, True, True, True]), 0.3, np.array([0.3])) == (2, 2)


def test_an_absent_person_counts_in_nobody_s_density():
    # Two people 0.5 m apart, 1.5 m from the robot, the second absent throughout: the first is counted exactly as
    # the same person alone in the scene (the absent one is not in their density).
    t = 5
    robot = np.zeros((t, 2))
    pos = np.tile([[[0.0, 1.5], [0.5, 1.5]]], (t, 1, 1))
    alone = Trajectory(np.arange(t) * 0.25, robot, robot, np.zeros(t), pos[:, :1], np.zeros((t, 1, 2)), pos[:, :1],
                       np.zeros((t - 1, 2)), np.ones(t - 1), [Event.NOTHING] * (t - 1))
    masked = Trajectory(np.arange(t) * 0.25, robot, robot, np.zeros(t), pos, np.zeros((t, 2, 2)), pos,
                        np.zeros((t - 1, 2)), np.ones(t - 1), [Event.NOTHING] * (t - 1),
                        human_active=np.tile([True, False], (t, 1)))
    assert invasion_counts(masked, 0.3, np.full(2, 0.3)) == invasion_counts(alone, 0.3, np.array([0.3]))


def test_appearing_at_walking_speed_is_no_sudden_change_but_a_stop_is():
    # The person stands 0.5 m ahead of the robot, inside its 3 x 3 grid facing the goal; frame 0 is rest.
    steps = 8
    vel = np.zeros((steps + 1, 1, 2))
    vel[3:6, 0, 0] = 1.2  # "appears" at frame 3 at 1.2 m/s (a jump of 4.8 m/s^2 from the parked rest)
    active = [False, False, False, True, True, True, True, True, True]
    traj = still_robot_beside(0.5, active, steps, vel)
    goal = np.array([0.0, 10.0])
    # Frame 6: a stop from 1.2 m/s within 0.25 s (4.8 m/s^2) while present: one sudden change, the appearance none.
    assert episode_metrics(traj, 0.3, np.array([0.3]), robot_goal=goal).sudden_changes == 1
    everyone = still_robot_beside(0.5, [True] * 9, steps, vel)
    assert everyone.human_active.all()
    assert episode_metrics(everyone, 0.3, np.array([0.3]), robot_goal=goal).sudden_changes == 2  # start and stop


def small(tmp_path, **kw) -> BenchmarkConfig:
    options = dict(out=str(tmp_path / "t4"), episodes=2, methods=("orca",), settings=("invisible",),
                   scenarios=("zara1", "hotel"), workers=1, table3=False)
    options.update(kw)
    return BenchmarkConfig(**options)


def test_table4_runs_the_recorded_scenes_resumably(tmp_path):
    first = run_benchmark(small(tmp_path), log=lambda m: None)
    assert first["episodes_run"] == 4 and "figure5" not in first and "table3" not in first
    out = tmp_path / "t4"
    assert not (out / "table2.md").exists()
    md = (out / "table4.md").read_text()
    assert "## zara1, pure replay" in md and "## hotel, pure replay" in md and "| ORCA |" in md
    rows = list(csv.DictReader((out / "table4.csv").open()))
    assert [(r["scenario"], r["method"], r["episodes"]) for r in rows] == [("zara1", "ORCA", "2"), ("hotel", "ORCA",
                                                                                                  "2")]
    header = (out / "episodes" / "zara1__invisible__orca.jsonl").read_text().splitlines()[0]
    assert '"crowd": "replay"' in header and '"cases_version": 1' in header
    again = run_benchmark(small(tmp_path), log=lambda m: None)
    assert again["episodes_run"] == 0 and again["episodes_reused"] == 4
    assert [r["success_rate"] for r in again["rows"]] == [r["success_rate"] for r in first["rows"]]


def test_the_settings_pick_the_crowd_of_a_recorded_scene():
    assert world_config("invisible", scenario="univ").humans.policy == "replay"
    visible = world_config("visible", scenario="univ")
    assert visible.humans.policy == "replay_social_force" and visible.robot.visible
    assert world_config("invisible", scenario="univ").time_limit == 35.0
    assert world_config("visible", scenario="circle_crossing").humans.policy == "orca"  # CrowdNav's, unchanged


def test_a_case_range_past_a_recorded_scene_s_cases_is_refused_up_front(tmp_path):
    with pytest.raises(ConfigError, match=r"\[0, 100\) for split 'test' of scenario 'eth', but start 0 with "
                                          r"episodes 101"):
        small(tmp_path, episodes=101, scenarios=("eth",))
    with pytest.raises(ConfigError, match="scenario must be one of"):
        small(tmp_path, scenarios=("zara3",))


def test_the_serial_runner_uses_one_torch_thread_and_restores_the_setting():
    torch = pytest.importorskip("torch")
    from solonav.eval.runner import EpisodeSpec, run_episodes

    seen = []

    class Recorder:
        name = "recorder"

        def reset(self, info):
            pass

        def act(self, observation):
            seen.append(torch.get_num_threads())
            return (0.0, 1.0)

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        run_episodes(Recorder, [EpisodeSpec("circle_crossing", "test", 0)], workers=1)
        assert seen and set(seen) == {1}
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
