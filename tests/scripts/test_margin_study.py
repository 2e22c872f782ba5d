"""scripts/irl_margin_study.py, the source of docs/studies/irl_margin.md's figures, on a tiny dataset (part 8)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from solonav.sim.recording import DemoDataset
from tests.sim.test_recording import straight_record

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "irl_margin_study.py"


def test_part_8_ranks_a_held_out_dataset_and_levels_every_reward(tmp_path):
    data = DemoDataset.open(tmp_path / "demos", create=True)
    held_out = DemoDataset.open(tmp_path / "held_out", create=True)
    for k in range(16):  # cases of two demonstrations each, a calm one and a jolting one
        record = straight_record(jolt_at=(3 + k % 5) if k % 2 else None, episode_id=f"e{k:02d}")
        record.meta.update(scenario="straight", split="train", index=k // 2)
        if k < 12:
            data.add(record, "train" if k < 8 else "val")
        else:
            held_out.add(record, "test")
    out = tmp_path / "study.json"
    subprocess.run([sys.executable, str(SCRIPT), "--data", str(tmp_path / "demos"), "--held-out",
                    str(tmp_path / "held_out"), "--parts", "8", "--json", str(out)], check=True, capture_output=True)
    report = json.loads(out.read_text())["per_cell"]
    for key in ("linear_ranker", "sample_linear", "sample_mlp64"):
        assert all(0 <= run["test"] <= 100 for run in report[key])
    assert 0 <= report["path_length_alone"] <= 100
    own, best = report["own_level"]["models"], report["best_level"]["models"]
    assert set(report["best_level"]["reward_levels"]) == {"tdirl", "dirl"}
    for name in ("tdirl", "dirl"):  # level 0 is among those tried
        assert best[name]["accuracy"] >= own[name]["accuracy"] - 1e-12


def test_part_9_relabels_by_what_the_robot_caused(tmp_path):
    from solonav.demos.collect import collect

    for name in ("careful", "reckless"):
        collect(name, "circle_crossing", 8, tmp_path / "recorded", split="val", progress=False)
    data = DemoDataset.open(tmp_path / "demos", create=True)
    held_out = DemoDataset.open(tmp_path / "held_out", create=True)
    for record in DemoDataset.open(tmp_path / "recorded").episodes():
        index = record.meta["index"]  # every case keeps its two demonstrations together
        (held_out if index >= 6 else data).add(record, "test" if index >= 6 else "train" if index < 4 else "val")
    out = tmp_path / "study.json"
    subprocess.run([sys.executable, str(SCRIPT), "--data", str(tmp_path / "demos"), "--held-out",
                    str(tmp_path / "held_out"), "--parts", "9", "--episodes", "1", "--json", str(out)], check=True,
                   capture_output=True)
    report = json.loads(out.read_text())["robot_caused"]
    assert set(report["demonstrators"]) == {"careful", "reckless"}
    assert sum(d["samples"] for d in report["demonstrators"].values()) > 0
    assert 0 <= report["svcr_ranks_robot_caused"] <= 100
    quality = report["operator_quality"]
    for key in ("trained_on_svcr_3x3", "trained_on_operator_3x3", "trained_on_operator_6x6"):
        assert all(0 <= m["accuracy"] <= 1 for m in quality[key]["models"].values())
        assert "tdirl - dirl" in quality[key]["differences"]
    assert set(quality["trained_on_operator_6x6"]["closed_loop"]) == {"tdirl", "dirl"}
