"""The simulator as a ROS robot with the planner through a real master: the same episodes as ``solonav eval``,
the standard people_msgs on the wire, and a bag recorded from it imported as a demonstration dataset."""

from __future__ import annotations

import json
import subprocess

import pytest

from tests.ros.conftest import wait_for

CASES = 50


@pytest.fixture(scope="module")
def planner(ros):
    subprocess.run(["rosparam", "set", "/use_sim_time", "true"], env=ros.env, check=True)
    proc = ros.start("planner", "ros", "planner", "_rate:=4", "_wait_for_people:=true")  # the sim's 0.25 s step
    wait_for(lambda: "model loaded" in ros.log(proc), 60, "the planner to start")
    return proc


def _lines(run: subprocess.CompletedProcess) -> list[dict]:
    assert run.returncode == 0, run.stderr[-3000:]
    return [json.loads(line) for line in run.stdout.splitlines() if line.startswith("{")]


@pytest.mark.slow
def test_sim_and_planner_through_ros_match_solonav_eval_on_50_visible_cases(ros, planner):
    from solonav.eval.metrics import aggregate
    from solonav.eval.runner import EpisodeSpec, run_episodes
    from solonav.policies import policy_factory
    from solonav.sim.robot import RobotConfig
    from solonav.sim.world import WorldConfig, scenario_world_config

    people = subprocess.Popen(["/usr/bin/python3", "tests/ros/clients/people_probe.py"], env=ros.env,
                              stdout=subprocess.PIPE, text=True)
    lines = _lines(ros.run_cli("ros", "sim", "--visible", "--episodes", str(CASES)))
    episodes, summary = lines[:-1], lines[-1]
    config = scenario_world_config("circle_crossing", WorldConfig(robot=RobotConfig(visible=True)))
    specs = [EpisodeSpec("circle_crossing", "test", i) for i in range(CASES)]
    direct = run_episodes(policy_factory("solo"), specs, config, workers=1)
    expected = aggregate([r.metrics for r in direct])
    print(f"ROS: success {summary['success_rate']}, time {summary['nav_time']:.3f} s; solonav eval: success "
          f"{expected['success_rate']}, time {expected['nav_time']:.3f} s")
    assert [e["index"] for e in episodes] == list(range(CASES))
    assert [e["outcome"] for e in episodes] == [r.metrics.outcome for r in direct]
    assert summary["success_rate"] == expected["success_rate"]
    # Through ROS the inputs are rounded on the way (float32 LaserScan fields, poses as quaternions, people and
    # commands turned into the base frame and back), so an episode may drift from the direct run by float noise
    # in a near-tie; all but one episode must match exactly, and the figures over all of them closely.
    exact = sum(e["time"] == r.metrics.time and e["path_length"] == pytest.approx(r.metrics.path_length, rel=1e-9)
                for e, r in zip(episodes, direct, strict=True))
    assert exact >= CASES - 1, f"only {exact} of {CASES} episodes match the direct run"
    for key in ("nav_time", "path_length", "invasion_rate", "svcr"):
        assert summary[key] == pytest.approx(expected[key], rel=1e-2, abs=1e-9), key
    out, _ = people.communicate(timeout=30)
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen["type"] == "people_msgs/People"
    assert seen["md5sum"] == seen["generated_md5"] == "18722f4b8db20cc2369740732357847b"
    assert seen["names"] and seen["frame"] == "odom"


def test_a_bag_recorded_from_the_sim_imports_as_a_dataset_that_trains(ros, planner, tmp_path):
    from solonav.sim.recording import DemoDataset

    data = tmp_path / "demos"
    recorded = {}
    for index, split in ((1, "train"), (2, "train"), (4, "val")):
        bag = tmp_path / f"case{index}.bag"
        recorder = subprocess.Popen(["rosbag", "record", "-O", str(bag), "/scan", "/odom", "/people", "/cmd_vel",
                                     "/move_base_simple/goal", f"__name:=recorder{index}"], env=ros.env,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        ros.procs.append(recorder)
        (episode,) = _lines(ros.run_cli("ros", "sim", "--visible", "--index", str(index), "--subscribers", "2"))
        ros.stop(recorder)
        wait_for(bag.exists, 15, f"{bag} to be closed")
        run = ros.run_cli("demos", "import-bag", str(bag), "--out", str(data), "--split", split)
        assert run.returncode == 0, run.stderr
        recorded[index] = episode
    dataset = DemoDataset.open(data)
    assert len(dataset.entries) == 3
    for record in dataset.episodes():
        index = int(record.meta["demonstrator"]["bag"][4])
        sim = recorded[index]
        assert record.meta["outcome"] == "success" == sim["outcome"]
        assert record.n_steps == sim["steps"]  # one frame per simulator step, the end state included
        length = float(((record.robot_pos[1:] - record.robot_pos[:-1]) ** 2).sum(axis=1).__pow__(0.5).sum())
        assert length == pytest.approx(sim["path_length"], rel=1e-6)  # the robot's own path, as the sim measured
        assert record.human_pos.shape[1] == 5
    model = tmp_path / "bag.pt"
    run = ros.run_cli("train", "--data", str(data), "--out", str(model), "--steps", "20", "--quiet")
    assert run.returncode == 0, run.stderr
    assert model.is_file()
