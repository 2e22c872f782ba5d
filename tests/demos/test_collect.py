"""Collecting demonstrations: a loadable dataset split by case, byte-for-byte reproducible, whatever the workers."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from solonav.cli.main import main as solonav_main
from solonav.demos.collect import collect, dataset_info, episode_stats, robot_caused_changes, summarize
from solonav.features import FeatureStack, LocalGrid
from solonav.features.grid import grid_segments
from solonav.irl.samples import operator_labels, segment_episode
from solonav.irl.svcr import SVCRConfig, sudden_changes
from solonav.planning.local_planner import DEFAULT_MODELS
from solonav.sim.recording import DemoDataset, RobotFreeReplays, assign_split, replay_without_robot
from solonav.sim.scenarios import case_seed
from solonav.utils.validation import ConfigError
from tests.sim.test_recording import straight_record


def _files(root) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(root.iterdir())}


def test_collect_writes_a_loadable_dataset_split_by_case(tmp_path):
    out = tmp_path / "ds"
    ids = collect("careful", "circle_crossing", 6, out, split="val", start=2, progress=False)
    assert ids == [f"careful-circle_crossing-val-{i:05d}" for i in range(2, 8)]
    collect("reckless", "circle_crossing", 6, out, split="val", start=2, progress=False)
    dataset = DemoDataset.open(out)
    records = dataset.episodes()
    assert len(records) == 12 and not dataset.problems
    for entry in dataset.entries:
        index = int(entry["episode_id"].rsplit("-", 1)[1])
        assert entry["split"] == assign_split(case_seed("val", index), 0)
    by_case = {}
    for entry in dataset.entries:
        by_case.setdefault(entry["episode_id"].rsplit("-", 1)[1], set()).add(entry["split"])
    assert all(len(splits) == 1 for splits in by_case.values())  # every demonstrator's take of a case: one split
    record = records[0]
    assert record.meta["robot_visible"] is True and record.meta["demonstrator"]["name"] == "careful"
    assert record.meta["seed"] == case_seed("val", 2) and record.meta["scenario"] == "circle_crossing"
    assert record.meta["dataset_split"] == dataset.entries[0]["split"]
    summary = summarize(records)
    assert set(summary) == {"careful", "reckless"} and summary["careful"]["episodes"] == 6
    assert summary["reckless"]["mean_min_separation"] < summary["careful"]["mean_min_separation"]


def test_same_arguments_same_bytes_and_workers_do_not_matter(tmp_path):
    args = ("noisy", "circle_crossing", 4, )
    collect(*args, tmp_path / "a", split="val", seed=3, progress=False)
    collect(*args, tmp_path / "b", split="val", seed=3, progress=False)
    collect(*args, tmp_path / "c", split="val", seed=3, workers=2, progress=False)
    a, b, c = (_files(tmp_path / k) for k in "abc")
    assert a == b == c
    assert DemoDataset.open(tmp_path / "a").digest() == DemoDataset.open(tmp_path / "c").digest()
    collect(*args, tmp_path / "d", split="val", seed=4, progress=False)
    assert DemoDataset.open(tmp_path / "d").digest() != DemoDataset.open(tmp_path / "a").digest()
    # Collecting again into the same folder replaces the episodes by identical ones.
    collect(*args, tmp_path / "a", split="val", seed=3, progress=False)
    assert _files(tmp_path / "a") == b


def test_truncated_episode_is_refused_by_name_and_the_rest_loads(tmp_path, capsys):
    out = tmp_path / "ds"
    ids = collect("normal", "circle_crossing", 3, out, split="val", progress=False)
    victim = out / f"{ids[1]}.npz"
    victim.write_bytes(victim.read_bytes()[:500])
    dataset = DemoDataset.open(out)
    records = dataset.episodes()
    assert [r.episode_id for r in records] == [ids[0], ids[2]]
    assert len(dataset.problems) == 1 and victim.name in dataset.problems[0]
    info = dataset_info(out)
    assert info["episodes"] == 3 and victim.name in info["problems"][0]
    assert info["summary"]["normal"]["episodes"] == 2
    assert _cli(["demos", "info", str(out), "--strict"]) == 1
    printed = capsys.readouterr().out
    assert "refused" in printed and victim.name in printed


def test_invisible_robot_leaves_the_people_unmoved(tmp_path):
    ids = {name: collect(name, "circle_crossing", 2, tmp_path / "ds", split="val", visible=False, progress=False)
           for name in ("careful", "reckless")}
    records = {r.episode_id: r for r in DemoDataset.open(tmp_path / "ds").episodes()}
    for i in range(2):
        careful, reckless = records[ids["careful"][i]], records[ids["reckless"][i]]
        assert careful.meta["robot_visible"] is False
        k = min(len(careful.times), len(reckless.times))
        np.testing.assert_array_equal(careful.human_pos[:k], reckless.human_pos[:k])


def test_episode_stats_of_a_record(tmp_path):
    collect("hurried", "circle_crossing", 1, tmp_path / "ds", split="val", humans=3, progress=False)
    (record,) = DemoDataset.open(tmp_path / "ds").episodes()
    assert record.human_pos.shape[1] == 3 and record.meta["scenario_options"] == {"human_num": 3}
    stats = episode_stats(record)
    assert stats["steps"] == record.n_steps and stats["time"] == pytest.approx(0.25 * record.n_steps)
    assert stats["path_length"] > 7.0 and stats["sudden_per_step"] >= 0 and stats["nearby_dv"] >= 0


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"episodes": 0}, "episodes"),
    ({"workers": 0}, "workers"),
    ({"split": "dev"}, "split"),
    ({"demonstrator": "nobody"}, "demonstrator"),
    ({"scenario": "moon"}, "scenario"),
    ({"start": 99, "split": "val", "episodes": 2}, "case index"),
    ({"scenario": "zara1", "split": "test", "start": 98, "episodes": 5}, "of scenario 'zara1', but start 98"),
    ({"start": -1}, "start"),
    ({"seed": -2}, "seed"),
    ({"humans": -1}, "humans"),
    ({"overrides": {"wings": 2}}, "wings"),
    ({"overrides": {"safety_space": -1}}, "demonstrator.safety_space"),
    ({"visible": "yes"}, "visible"),
    ({"world_config": {"time_step": 0.1}}, "world_config"),
])
def test_bad_arguments_name_the_field(tmp_path, kwargs, field):
    call = {"demonstrator": "careful", "scenario": "circle_crossing", "episodes": 1, "out": tmp_path / "ds",
            "progress": False, **kwargs}
    with pytest.raises(ConfigError, match=field):
        collect(**call)
    assert not (tmp_path / "ds").exists()  # refused before anything is written


def _cli(argv: list[str]) -> int:
    return solonav_main(argv)


def test_cli_collect_list_info(tmp_path, capsys):
    out = str(tmp_path / "ds")
    assert _cli(["demos", "list"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in ("careful", "timid", "reckless", "sf_polite", "sf_pushy", "noisy"))
    assert _cli(["demos", "collect", "--demonstrator", "timid", "--scenario", "circle_crossing", "--episodes", "2",
                 "--split", "val", "--out", out, "--humans", "2", "--param", "speed=0.9", "--quiet"]) == 0
    assert "wrote 2 episodes" in capsys.readouterr().out
    records = DemoDataset.open(out).episodes()
    assert records[0].meta["demonstrator"]["params"]["speed"] == 0.9
    assert records[0].human_pos.shape[1] == 2
    assert _cli(["demos", "info", out, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["episodes"] == 2 and info["demonstrators"] == {"timid": 2} and info["problems"] == []
    assert _cli(["demos", "collect", "--demonstrator", "timid", "--episodes", "0", "--out", out]) == 2
    assert "--episodes" in capsys.readouterr().err
    assert _cli(["demos", "collect", "--demonstrator", "timid", "--episodes", "1", "--out", out,
                 "--param", "shyness=3"]) == 2
    assert "shyness" in capsys.readouterr().err
    assert _cli(["demos", "info", str(tmp_path / "nothing")]) == 2


@pytest.mark.parametrize("scenario", ["circle_crossing", "hall"])
def test_replay_without_robot_reproduces_an_invisible_robots_episode(tmp_path, scenario):
    collect("reckless", scenario, 2, tmp_path / "hidden", split="val", visible=False, progress=False)
    collect("reckless", scenario, 2, tmp_path / "seen", split="val", visible=True, progress=False)
    for record in DemoDataset.open(tmp_path / "hidden").episodes():
        pos, vel, goal = replay_without_robot(record)
        np.testing.assert_array_equal(pos, record.human_pos)
        np.testing.assert_array_equal(vel, record.human_vel)
        np.testing.assert_array_equal(goal, record.human_goal)
    for record in DemoDataset.open(tmp_path / "seen").episodes():  # people who see the robot move otherwise
        pos, _, _ = replay_without_robot(record)
        assert pos.shape == record.human_pos.shape
        assert np.abs(pos - record.human_pos).max() > 0.1


def test_replays_are_shared_by_their_owner_only(tmp_path):
    collect("careful", "circle_crossing", 2, tmp_path / "a", split="val", progress=False)
    collect("timid", "circle_crossing", 1, tmp_path / "b", split="val", progress=False)
    first, second = DemoDataset.open(tmp_path / "a").episodes()
    same_case = DemoDataset.open(tmp_path / "b").episodes()[0]  # case 0 again, another demonstrator
    replays = RobotFreeReplays(size=1)
    shared = replay_without_robot(first, replays)
    assert replay_without_robot(same_case, replays)[0].base is shared[0].base  # one run for one case
    other = replay_without_robot(second, replays)  # another case evicts the first (size 1)
    assert len(replays) == 1 and other[0].base is not shared[0].base
    fresh = replay_without_robot(first)  # without an owner nothing is kept
    np.testing.assert_array_equal(fresh[0], shared[0])
    assert fresh[0].base is not shared[0].base


def test_replay_without_robot_needs_the_case(tmp_path):
    collect("careful", "circle_crossing", 1, tmp_path / "ds", split="val", progress=False)
    record = DemoDataset.open(tmp_path / "ds").episodes()[0]
    del record.meta["index"]
    with pytest.raises(ConfigError, match="careful-circle_crossing-val-00000.*lacks index"):
        replay_without_robot(record)


def _inside_counts(grid, segment, human_pos, sudden) -> int:
    """Sudden changes inside one segment's grid, one frame and person at a time."""
    count = 0
    for t in range(segment.start + 1, segment.end + 1):
        for n in range(human_pos.shape[1]):
            cell = grid.world_to_cell(human_pos[t, n][None, None], segment.pose)[0, 0]
            count += int(sudden[t, n] and grid.inside(cell[None])[0])
    return count


def test_robot_caused_label(tmp_path):
    stack = FeatureStack(LocalGrid(3, 3, 1.0))
    collect("reckless", "circle_crossing", 6, tmp_path / "hidden", split="val", visible=False, progress=False)
    hidden = [s for r in DemoDataset.open(tmp_path / "hidden").episodes()
              for s in segment_episode(r, stack, label="robot_caused")]
    assert any(s.sudden > 0 for s in hidden)  # the people change velocity among themselves ...
    assert all(s.svcr == 0.0 for s in hidden)  # ... but an unseen robot causes none of it
    collect("reckless", "circle_crossing", 6, tmp_path / "seen", split="val", progress=False)
    differ = 0
    for record in DemoDataset.open(tmp_path / "seen").episodes():
        caused = segment_episode(record, stack, label="robot_caused")
        plain = segment_episode(record, stack)
        pos, vel, goal = replay_without_robot(record)
        sudden = sudden_changes(vel[1:], 0.25, SVCRConfig(), pos[1:], goal[1:])
        sudden = np.concatenate([np.zeros((1, sudden.shape[1]), bool), sudden])
        segments = {g.start: g for g in grid_segments(stack.grid, record.robot_pos, record.robot_goal)}
        for c, p in zip(caused, plain, strict=True):
            assert (c.sudden, c.length, c.t_start) == (p.sudden, p.length, p.t_start)
            free = _inside_counts(stack.grid, segments[c.t_start], pos, sudden)
            assert c.svcr == pytest.approx((c.sudden - free) / max(c.length, 0.1))
            differ += c.svcr != p.svcr
    assert differ > 0
    with pytest.raises(ConfigError, match="label"):
        segment_episode(record, stack, label="caused")


def test_eval_irl_ranks_by_the_robot_caused_label(tmp_path, capsys):
    for name in ("careful", "reckless"):
        collect(name, "circle_crossing", 4, tmp_path / "ds", split="val", progress=False)
    model = str(DEFAULT_MODELS["solo"])
    assert solonav_main(["eval-irl", "--model", model, "--data", str(tmp_path / "ds"), "--split", "all",
                         "--label", "robot-caused", "--bootstrap", "50", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    stack = FeatureStack(LocalGrid(3, 3, 1.0))
    labels = [s.svcr for r in DemoDataset.open(tmp_path / "ds").episodes()
              for s in segment_episode(r, stack, label="robot_caused")]
    assert result["label"] == "robot_caused" and result["samples"] == len(labels)
    assert result["mean_svcr"] == pytest.approx(np.mean(labels))
    assert 0 <= result["ranking_accuracy"] <= 1
    # Ranked by the operator: every sample carries its demonstrator's mean robot-caused rate.
    assert solonav_main(["eval-irl", "--model", model, "--data", str(tmp_path / "ds"), "--split", "all",
                         "--label", "operator", "--bootstrap", "50", "--json"]) == 0
    by_operator = json.loads(capsys.readouterr().out)
    names = [s.demonstrator for r in DemoDataset.open(tmp_path / "ds").episodes()
             for s in segment_episode(r, stack, label="robot_caused")]
    for name, figures in by_operator["demonstrators"].items():
        mine = [label for label, who in zip(labels, names, strict=True) if who == name]
        assert figures["samples"] == len(mine) and figures["mean_svcr"] == pytest.approx(np.mean(mine))
    counts = [figures["samples"] for figures in by_operator["demonstrators"].values()]
    assert by_operator["pairs"] == counts[0] * counts[1]  # two samples of one demonstrator tie: no pair


def test_train_with_another_label_records_it(tmp_path):
    for name in ("careful", "reckless"):
        collect(name, "circle_crossing", 6, tmp_path / "ds", split="val", progress=False, split_seed=3)
    digests = {}
    for label in ("svcr", "operator"):
        out = tmp_path / f"{label}.pt"
        subprocess.run([sys.executable, "-m", "solonav.cli.main", "train", "--data", str(tmp_path / "ds"), "--out",
                        str(out), "--steps", "5", "--quiet", "--label", label], check=True, capture_output=True)
        record = json.loads(out.with_suffix(".json").read_text())
        digests[label] = record["data_digest"]
        assert f"--label {label}" in record["command"]
    assert digests["svcr"] != digests["operator"]  # a checkpoint of one is never resumed as the other


def test_operator_labels_by_hand():
    samples = [segment_episode(straight_record(jolt_at=j), FeatureStack(LocalGrid(3, 3, 1.0)))[0]
               for j in (4, None, 4)]
    samples = [dataclasses.replace(s, demonstrator=who, svcr=v)
               for s, who, v in zip(samples, ("a", "b", "a"), (0.1, 0.5, 0.3), strict=True)]
    assert [s.svcr for s in operator_labels(samples)] == pytest.approx([0.2, 0.5, 0.2])


def test_info_reports_what_the_robot_caused(tmp_path, capsys):
    collect("reckless", "circle_crossing", 3, tmp_path / "hidden", split="val", visible=False, progress=False)
    hidden = dataset_info(tmp_path / "hidden", robot_caused=True)["summary"]["reckless"]
    assert hidden["robot_caused_per_m"] == 0.0 and hidden["sudden_per_step"] > 0  # changes, none of them its own
    collect("reckless", "circle_crossing", 6, tmp_path / "seen", split="val", progress=False)
    records = DemoDataset.open(tmp_path / "seen").episodes()
    caused = sum(robot_caused_changes(r) for r in records)
    metres = sum(episode_stats(r)["path_length"] for r in records)
    assert caused != 0
    seen = dataset_info(tmp_path / "seen", robot_caused=True)["summary"]["reckless"]
    assert seen["robot_caused_per_m"] == pytest.approx(caused / metres)
    assert "robot_caused_per_m" not in dataset_info(tmp_path / "seen")["summary"]["reckless"]
    assert solonav_main(["demos", "info", str(tmp_path / "seen"), "--robot-caused"]) == 0
    assert "caused/m" in capsys.readouterr().out
