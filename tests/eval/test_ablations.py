"""Issue 19's measurements: the safety-override rate, the authors' invasion rate, the no-safety and Fetch-like
unicycle methods of the benchmark, and results files of the older format refused."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from solonav.baselines.straight import StraightToGoal
from solonav.eval.benchmark import BenchmarkConfig, default_methods, group_header, run_benchmark, world_config
from solonav.eval.metrics import EpisodeMetrics, aggregate, episode_metrics, invasion_count
from solonav.eval.results import GroupFile
from solonav.eval.runner import EpisodeSpec, run_episode
from solonav.sim.social import social_distance_from_density
from solonav.sim.world import Event, Trajectory, World
from solonav.utils.validation import ConfigError

# Equation 7 by hand: d(rho) = 1.577 / (rho - 0.8824) ** 0.215 - 0.967.
# rho = 1 (a lone person): 0.1176 ** -0.215 = exp(0.215 * 2.1405) = 1.5844; 1.577 * 1.5844 - 0.967 = 1.5316 m.
# rho = 2 (the robot counted): 1.1176 ** -0.215 = exp(-0.215 * 0.1112) = 0.97638; 1.577 * 0.97638 - 0.967 = 0.5728 m.
LONE, WITH_ROBOT = 1.5316, 0.5728


def trajectory(robot_xy, human_xy):
    robot = np.asarray(robot_xy, float)
    humans = np.asarray(human_xy, float).reshape(len(robot), -1, 2)
    t = len(robot)
    return Trajectory(np.arange(t) * 0.25, robot, np.zeros_like(robot), np.zeros(t), humans,
                      np.zeros_like(humans), humans.copy(), np.zeros((t - 1, 2)), np.full(t - 1, 1.0),
                      [Event.NOTHING] * (t - 2) + [Event.SUCCESS])


def test_equation_7_radii_with_and_without_the_robot():
    assert social_distance_from_density(1.0) == pytest.approx(LONE, abs=1e-3)
    assert social_distance_from_density(2.0) == pytest.approx(WITH_ROBOT, abs=1e-3)


def test_a_robot_standing_1_5_m_from_a_lone_person_invades_only_by_our_definition():
    # Centres 1.5 m apart (radii 0.3 each): gap 0.9 m. Ours: rho = 1, circle 1.53 m, inside from the start: one
    # entry. Authors': the robot is within 2 m, rho = 2, circle 0.573 m < 0.9 m: never inside.
    robot = np.tile([[1.5, 0.0]], (10, 1))
    traj = trajectory(robot, np.zeros((10, 1, 2)))
    assert invasion_count(traj, 0.3, np.array([0.3])) == 1
    assert invasion_count(traj, 0.3, np.array([0.3]), count_robot=True) == 0
    metrics = episode_metrics(traj, 0.3, np.array([0.3]))
    assert (metrics.invasions, metrics.invasions_authors) == (1, 0)


def test_passing_1_9_m_from_a_lone_person_hand_worked():
    """The robot walks along y = 1.9 from x = -5 to 5 in 0.25 m steps past a person at the origin.

    Ours: the closest gap is 1.9 - 0.6 = 1.3 < 1.53 m, one entry. Authors': with the robot's centre beyond 2 m
    (|x| > 0.62) rho = 1 and the circle is 1.53 m, so the robot is inside while its centre is 2.0-2.13 m away
    (0.62 < |x| < 0.98: the samples x = -0.75 and 0.75); within 2 m rho = 2 and the circle is 0.573 m < 1.3 m,
    so it is outside: two entries, one on the way in, one on the way out.
    """
    xs = np.linspace(-5.0, 5.0, 41)
    robot = np.stack([xs, np.full(41, 1.9)], 1)
    traj = trajectory(robot, np.zeros((41, 1, 2)))
    assert invasion_count(traj, 0.3, np.array([0.3])) == 1
    assert invasion_count(traj, 0.3, np.array([0.3]), count_robot=True) == 2


def test_passing_1_m_away_enters_the_authors_circle_three_times():
    # y = 1: the 2.0-2.13 m band (1.73 < |x| < 1.88: x = -1.75, 1.75) on each side, and within 2 m the 0.573 m
    # circle, inside while the centre is under 1.173 m (|x| < 0.61: x = -0.5 .. 0.5): three entries; ours one.
    xs = np.linspace(-5.0, 5.0, 41)
    traj = trajectory(np.stack([xs, np.ones(41)], 1), np.zeros((41, 1, 2)))
    assert invasion_count(traj, 0.3, np.array([0.3])) == 1
    assert invasion_count(traj, 0.3, np.array([0.3]), count_robot=True) == 3


def test_aggregate_reports_the_authors_rate_and_the_override_rate():
    eps = [EpisodeMetrics("success", 10.0, 40, 8.0, 0, 0.5, 1, 0, 2, 4),
           EpisodeMetrics("success", 12.0, 60, 12.0, 0, 0.5, 0, 0, 1, 6),
           EpisodeMetrics("collision", 5.0, 100, 5.0, 0, 0.5, 0, 0, 0, None)]  # no safety check to report
    out = aggregate(eps)
    assert out["invasion_rate"] == pytest.approx(1 / 25.0)
    assert out["invasion_rate_authors"] == pytest.approx(3 / 25.0)
    assert out["safety_override_rate"] == pytest.approx(10 / 100)  # the third episode's steps are not counted
    none = aggregate([EpisodeMetrics("success", 10.0, 40, 8.0, 0, 0.5, 1)])
    assert none["safety_override_rate"] is None and none["invasion_rate_authors"] is None


class Overridden(StraightToGoal):
    """Straight at the goal, claiming that its safety check changed every third command."""

    def reset(self, info) -> None:
        super().reset(info)
        self.calls = 0

    def act(self, observation):
        self.calls += 1
        return super().act(observation)

    def episode_stats(self) -> dict[str, int]:
        return {"policy_steps": self.calls, "safety_overrides": self.calls // 3}


def test_run_episode_reads_the_policys_override_count():
    world = World(world_config("invisible"))
    result = run_episode(world, Overridden(), EpisodeSpec("circle_crossing", "val", 0))
    assert result.metrics.steps > 10
    assert result.metrics.safety_overrides == result.metrics.steps // 3
    plain = run_episode(world, StraightToGoal(), EpisodeSpec("circle_crossing", "val", 0))
    assert plain.metrics.safety_overrides is None
    assert aggregate([result.metrics])["safety_override_rate"] == pytest.approx(
        (result.metrics.steps // 3) / result.metrics.steps)


def test_the_audit_counts_the_steps_the_check_would_change_and_changes_none():
    """A straight robot against one invisible person crossing the circle's centre: both move at constant velocity,
    so the steps the check would change are, by hand, those whose straight-line prediction comes within the 0.2 m
    margin in the next 3 s (at the check's 24 samples); the audited episode is the unaudited one, step for step."""
    samples = 0.125 * np.arange(1, 25)
    for case in range(3):
        world = World(world_config("invisible"))
        spec = EpisodeSpec("circle_crossing", "val", case, (("human_num", 1),))
        audited = run_episode(world, StraightToGoal(), spec, keep_trajectory=True, audit_safety=True)
        plain = run_episode(world, StraightToGoal(), spec, keep_trajectory=True)
        traj = audited.trajectory
        np.testing.assert_array_equal(traj.robot_pos, plain.trajectory.robot_pos)
        assert plain.metrics.safety_audits is None and plain.metrics.safety_overrides is None
        expected = 0
        for step, command in enumerate(np.asarray(traj.commands, float)):
            offset = traj.human_pos[step, 0] - traj.robot_pos[step]
            closing = traj.human_vel[step, 0] - command
            gaps = np.linalg.norm(offset[None] + closing[None] * samples[:, None], axis=1) - 0.6  # two 0.3 m discs
            expected += bool(gaps.min() < 0.2)
        assert 0 < audited.metrics.safety_audits == expected < audited.metrics.steps
        rates = aggregate([audited.metrics, plain.metrics])
        assert rates["safety_audit_rate"] == pytest.approx(expected / audited.metrics.steps)  # audited steps only
        assert rates["safety_override_rate"] is None


def test_the_ablation_methods_are_default_methods():
    methods = default_methods()
    assert dict(methods["solo-no-safety"].options) == {"safety": False} and methods["solo-no-safety"].policy == "solo"
    assert dict(methods["solo-dirl-no-safety"].options) == {"safety": False}
    assert methods["solo-fetch"].kinematics == "unicycle" and methods["solo"].kinematics == "holonomic"
    assert methods["solo-fetch"].weights == methods["solo"].weights
    assert methods["solo-handset"].policy == "solo-handset" and methods["solo-handset"].weights.endswith("handset.py")
    assert BenchmarkConfig().methods[:2] == ("solo", "solo-dirl")
    # The methods running the safety check are not audited by it, the others are, on the crossings (Table II):
    checked = {key for key, method in methods.items() if not method.audit}
    assert checked == {"solo", "solo-dirl", "solo-handset", "solo-fetch"}
    assert "audit_safety" not in group_header(methods["solo"], "visible", "circle_crossing", "test")
    assert group_header(methods["sarl"], "visible", "circle_crossing", "test")["audit_safety"] is True
    assert "audit_safety" not in group_header(methods["sarl"], "visible", "zara1", "test")
    with pytest.raises(ConfigError, match="kinematics must be one of"):
        world_config("visible", "legged")


def test_the_unicycle_method_runs_in_a_unicycle_world(tmp_path, monkeypatch):
    import solonav.eval.benchmark as benchmark

    robot = world_config("visible", "unicycle").robot
    assert robot.kinematics == "unicycle" and robot.visible and robot.max_angular_speed == pytest.approx(1.7)
    assert world_config("invisible").robot.kinematics == "holonomic"
    header = group_header(default_methods()["solo-fetch"], "visible", "circle_crossing", "val")
    assert header["kinematics"] == "unicycle" and header["format"] == 2
    # The same policy and options on the other robot: the headers differ, so their files never mix.
    assert header != group_header(default_methods()["solo"], "visible", "circle_crossing", "val") | {
        "method": "solo-fetch"}

    fetch_orca = benchmark.Method("orca-fetch", "ORCA, unicycle", "orca", kinematics="unicycle")
    monkeypatch.setattr(benchmark, "default_methods", lambda: {**default_methods(), "orca-fetch": fetch_orca})
    seen = []
    real = benchmark.iter_episodes

    def recording(factory, specs, config, **kw):
        seen.append(config.robot.kinematics)
        return real(factory, specs, config, **kw)

    monkeypatch.setattr(benchmark, "iter_episodes", recording)
    config = BenchmarkConfig(out=str(tmp_path / "b"), episodes=1, split="val", methods=("orca", "orca-fetch"),
                             settings=("visible",), scenarios=("circle_crossing",), workers=1, table3=False)
    summary = run_benchmark(config, log=lambda m: None)
    assert seen == ["holonomic", "unicycle"]
    first = json.loads((tmp_path / "b" / "episodes" / "circle_crossing__visible__orca-fetch.jsonl").read_text()
                       .splitlines()[0])
    assert first["header"]["kinematics"] == "unicycle"
    table = (tmp_path / "b" / "table2.md").read_text()
    assert "| ORCA, unicycle | ours |" in table and "invasion/m (authors)" in table and "safety overrides" in table
    assert [r["safety_override_rate"] for r in summary["rows"]] == [None, None]


def test_a_results_file_of_the_older_format_is_refused_by_name(tmp_path):
    method = default_methods()["orca"]
    header = group_header(method, "invisible", "circle_crossing", "val")
    path = tmp_path / "circle_crossing__invisible__orca.jsonl"
    old = {**header, "format": 1}
    path.write_text(json.dumps({"header": old}) + "\n" + json.dumps(
        {"index": 0, "outcome": "success", "time": 10.0, "steps": 40, "path_length": 8.0, "discomfort_steps": 0,
         "min_separation": 0.5, "invasions": 0, "sudden_changes": 0, "plan_time": 0.001}) + "\n")
    with pytest.raises(ConfigError, match=r"circle_crossing__invisible__orca.jsonl was written in results format 1 "
                                          r"\(now 2"):
        GroupFile.open(path, header)


def test_table2_holds_the_papers_invasion_rates_in_the_authors_column(tmp_path):
    from solonav.eval.benchmark import write_table2

    row = {"method": "solo", "label": "SoLo T-DIRL", "setting": "visible", "scenario": "circle_crossing",
           **aggregate([EpisodeMetrics("success", 10.0, 40, 10.0, 0, 0.5, 1, 0, 2, 4)]),
           "success_ci": (0.2, 1.0), "collision_ci": (0.0, 0.8), "timeout_ci": (0.0, 0.8), "plan_ms": 5.0}
    md, _ = write_table2([row], tmp_path)
    lines = md.read_text().splitlines()
    ours = next(line for line in lines if line.startswith("| SoLo T-DIRL | ours |"))
    cells = [c.strip() for c in ours.strip("|").split("|")]
    assert cells[8:12] == ["0.1000", "0.2000", "0.0000", "0.100"]  # invasion, authors', SVCR, overrides
    paper = next(line for line in lines if line.startswith("| SoLo T-DIRL | paper |"))
    cells = [c.strip() for c in paper.strip("|").split("|")]
    assert cells[8:10] == ["-", "0.0112"]


def test_no_safety_reaches_the_solo_policy_and_is_refused_for_orca(capsys, monkeypatch):
    import solonav.policies as policies
    from solonav.cli.main import main

    made = []
    real = policies.policy_factory

    def recording(name, **options):
        made.append((name, options))
        return real(name, **options)

    monkeypatch.setattr(policies, "policy_factory", recording)
    argv = ["eval", "--policy", "solo", "--split", "val", "--episodes", "1", "--visible", "--workers", "1", "--json"]
    assert main(argv) == 0
    checked = json.loads(capsys.readouterr().out)
    assert main([*argv, "--no-safety"]) == 0
    unchecked = json.loads(capsys.readouterr().out)
    assert made == [("solo", {}), ("solo", {"safety": False})]
    assert unchecked["safety"] is False and "safety" not in checked
    assert unchecked["safety_override_rate"] == 0.0  # nothing left to override
    assert 0.0 <= checked["safety_override_rate"] <= 1.0 and checked["invasion_rate_authors"] is not None
    assert main(["eval", "--policy", "orca", "--no-safety", "--episodes", "1"]) == 2
    assert re.search(r"--no-safety applies to the solo, solo-dirl(, \S+)* policies only, not 'orca'",
                     capsys.readouterr().err)
