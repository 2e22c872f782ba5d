"""The acceptance pipeline of the T-DIRL issue, end to end on a small run: collect, train both, rank, plan."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_irl_pipeline_collects_trains_ranks_and_plans(tmp_path):
    env = {**os.environ, "SOLONAV": str(Path(sys.executable).with_name("solonav")),
           "TRAIN_ARGS": "--rows 6 --resolution 0.5 --steps 300", "HELD_OUT": str(tmp_path / "demos")}
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "irl_pipeline.sh"), str(tmp_path), "13",
                           "circle_crossing", "2"], capture_output=True, text=True, env=env, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    manifest = json.loads((tmp_path / "demos" / "manifest.json").read_text())
    assert len(manifest["episodes"]) == 8 * 13 >= 100  # the "at least 100 demonstrations"
    assert {e["demonstrator"] for e in manifest["episodes"]} == {
        "careful", "normal", "timid", "hurried", "reckless", "sf_polite", "sf_pushy", "noisy"}
    for model in ("tdirl", "dirl"):  # TRAIN_ARGS reach both models
        record = json.loads((tmp_path / f"{model}.json").read_text())
        assert record["train_config"]["ranking"] is (model == "tdirl")
        assert (record["feature_spec"]["rows"], record["feature_spec"]["resolution"]) == (6, 0.5)
        assert record["train_config"]["steps"] == 300
    out = proc.stdout
    assert re.search(r"tdirl\.pt: accuracy \d+\.\d % .*over \d+ pairs", out)
    assert re.search(r"tdirl\.pt - .*dirl\.pt: [+-]\d+\.\d points", out)
    held_out = out.split("(held out), at their own and their best levels:")[1]
    assert len(re.findall(r"tdirl\.pt - .*dirl\.pt: [+-]\d+\.\d points", held_out)) == 2
    assert out.count("SoLo planner with") == 2 and len(re.findall(r"^svcr +\d", out, flags=re.M)) == 2
