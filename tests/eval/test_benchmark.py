"""The benchmark: Wilson intervals, resumable results files, tables, Figure 5, Table III, and Ray."""

from __future__ import annotations

import csv
import json

import pytest

from solonav.eval.benchmark import BenchmarkConfig, run_benchmark, wilson_interval
from solonav.eval.results import GroupFile, file_digest
from solonav.utils.validation import ConfigError


def test_wilson_interval_hand_worked():
    # p = 0.5, n = 10, z = 1.96: centre 0.5, half = 1.96 sqrt(0.025 + 0.0096) / 1.384 = 0.2634
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(0, 10)  # zero successes: the interval still has width, z^2 / (n + z^2) = 0.2775
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    assert wilson_interval(500, 500)[0] == pytest.approx(0.99237, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def small(tmp_path, **kw) -> BenchmarkConfig:
    options = dict(out=str(tmp_path / "bench"), episodes=3, methods=("orca", "social-force"),
                   settings=("invisible",), scenarios=("circle_crossing",), workers=1, table3=False)
    options.update(kw)
    return BenchmarkConfig(**options)


def _lines(path):
    return path.read_text().splitlines()


def test_benchmark_writes_tables_and_resumes(tmp_path):
    first = run_benchmark(small(tmp_path, episodes=2), log=lambda m: None)
    assert first["episodes_run"] == 4 and first["episodes_reused"] == 0
    out = tmp_path / "bench"
    group = out / "episodes" / "circle_crossing__invisible__orca.jsonl"
    assert len(_lines(group)) == 3  # header + 2 episodes
    # A run killed while writing leaves a torn last line: it is dropped and that episode runs again.
    with group.open("a") as f:
        f.write('{"index": 2, "outcome": "succ')
    second = run_benchmark(small(tmp_path, episodes=3), log=lambda m: None)
    assert second["episodes_run"] == 2 and second["episodes_reused"] == 4
    rows = [json.loads(line) for line in _lines(group)]
    assert [r["index"] for r in rows[1:]] == [0, 1, 2] and rows[0]["header"]["options"] == {"safety_space": 0.0}
    assert rows[0]["header"]["audit_safety"] is True and all(r["safety_audits"] >= 0 for r in rows[1:])
    third = run_benchmark(small(tmp_path, episodes=3), log=lambda m: None)
    assert third["episodes_run"] == 0
    assert [r["success_rate"] for r in third["rows"]] == [r["success_rate"] for r in second["rows"]]

    table = (out / "table2.md").read_text()
    assert "| ORCA | ours |" in table and "| ORCA | CrowdNav | 0.43 | 0.57 |" in table
    assert "| Social force | ours |" in table and "[95% CI]" in table
    with (out / "table2.csv").open() as f:
        records = list(csv.DictReader(f))
    ours = [r for r in records if r["source"] == "ours"]
    assert {r["method"] for r in ours} == {"ORCA", "Social force"} and all(r["episodes"] == "3" for r in ours)
    assert all(0 <= float(r["safety_audit_rate"]) <= 1 and r["safety_override_rate"] == "" for r in ours)
    assert 0 <= float(ours[0]["success_ci_low"]) <= float(ours[0]["success_rate"]) <= float(ours[0]["success_ci_high"])
    assert (out / "figure5.png").stat().st_size > 10_000
    assert json.loads((out / "summary.json").read_text())["episodes_run"] == 0


def test_benchmark_refuses_results_of_another_configuration(tmp_path):
    run_benchmark(small(tmp_path, episodes=1, methods=("orca",)), log=lambda m: None)
    group = tmp_path / "bench" / "episodes" / "circle_crossing__invisible__orca.jsonl"
    lines = _lines(group)
    header = json.loads(lines[0])
    header["header"]["options"] = {"safety_space": 0.3}
    group.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    with pytest.raises(ConfigError, match="circle_crossing__invisible__orca.jsonl holds results of another"):
        run_benchmark(small(tmp_path, episodes=1, methods=("orca",)), log=lambda m: None)


def test_rerun_changed_runs_again_only_the_groups_whose_configuration_changed(tmp_path):
    config = small(tmp_path, episodes=1)
    run_benchmark(config, log=lambda m: None)
    episodes = tmp_path / "bench" / "episodes"
    group = episodes / "circle_crossing__invisible__orca.jsonl"
    lines = _lines(group)
    header = json.loads(lines[0])
    header["header"]["weights_sha256"] = "0" * 64  # as if the weights had been retrained since
    group.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    said = []
    again = run_benchmark(small(tmp_path, episodes=1, rerun_changed=True), log=said.append)
    assert again["episodes_run"] == 1 and again["episodes_reused"] == 1  # orca ran again, social force reused
    assert "circle_crossing__invisible__orca.jsonl: its configuration changed (weights_sha256); running the group " \
           "again" in said
    assert json.loads(_lines(group)[0])["header"]["weights_sha256"] != "0" * 64


def test_group_file_refuses_garbage_in_the_middle(tmp_path):
    path = tmp_path / "g.jsonl"
    path.write_text('{"header": {"a": 1}}\nnot json\n{"index": 0}\n')
    with pytest.raises(ConfigError, match="line 2 is not JSON"):
        GroupFile.open(path, {"a": 1})


def test_benchmark_config_names_bad_values(tmp_path):
    with pytest.raises(ConfigError, match="method must be one of .*'teleport'"):
        BenchmarkConfig(methods=("teleport",))
    with pytest.raises(ConfigError, match="episodes must be a positive integer, got 0"):
        BenchmarkConfig(episodes=0)
    with pytest.raises(ConfigError, match="setting"):
        BenchmarkConfig(settings=("half-visible",))


def test_table3_ranks_fresh_test_demonstrations(tmp_path):
    summary = run_benchmark(small(tmp_path, episodes=1, methods=("solo", "solo-dirl"), settings=("visible",),
                                  table3=True, demo_cases=2), log=lambda m: None)
    table, margin = summary["table3"]["methods"], summary["table3"]["margin"]
    assert set(table) == {"SoLo T-DIRL", "SoLo DIRL", "Human"}
    assert 0.0 <= table["SoLo T-DIRL"]["accuracy"] <= 1.0 and table["SoLo T-DIRL"]["pairs"] > 0
    low, high = table["SoLo T-DIRL"]["accuracy_ci"]
    assert low <= table["SoLo T-DIRL"]["accuracy"] <= high
    assert margin["value"] == pytest.approx(table["SoLo T-DIRL"]["accuracy"] - table["SoLo DIRL"]["accuracy"])
    assert table["Human"]["episodes"] == 16  # two test cases for each of the 8 demonstrators
    text = (tmp_path / "bench" / "table3.md").read_text()
    assert "| SoLo T-DIRL |" in text and "60.6%" in text  # the paper's figure beside ours
    assert "T-DIRL - DIRL:" in text and "95 % interval" in text
    assert "Note: only 2 cases: intervals from fewer than 10 are rough." in text
    # Level 0 is among the levels tried: at its best level no reward ranks worse than at its own.
    for label in ("SoLo T-DIRL", "SoLo DIRL"):
        assert table[label]["accuracy_best_level"] >= table[label]["accuracy"] - 1e-12
    assert "--best-level" in text and "level" in text


def test_table3_writes_no_interval_where_one_case_cannot_give_one(tmp_path):
    from solonav.eval.benchmark import _pct_interval
    from solonav.utils.io import nan_to_null

    assert _pct_interval([0.5, 0.75]) == "[50.0, 75.0]" and _pct_interval([-0.01, 0.02], "+") == "[-1.0, +2.0]"
    assert _pct_interval([float("nan")] * 2) == "no interval" and _pct_interval(None) == "-"
    assert nan_to_null({"ci": [float("nan"), 0.5], "n": (1, float("nan"))}) == {"ci": [None, 0.5], "n": [1, None]}


def test_benchmark_on_a_local_ray_instance_matches_processes(tmp_path, ray_local):
    local = run_benchmark(small(tmp_path / "a", episodes=4), log=lambda m: None)
    distributed = run_benchmark(small(tmp_path / "b", episodes=4, ray_address="local"), log=lambda m: None)
    assert distributed["episodes_run"] == 8
    keys = ("success_rate", "collision_rate", "nav_time", "path_length", "invasion_rate", "svcr")
    assert [[r[k] for k in keys] for r in distributed["rows"]] == [[r[k] for k in keys] for r in local["rows"]]


def test_value_networks_run_and_digest_the_weights_trained_in_each_setting():
    """A value network's visible groups run (and their headers digest) the weights trained with the robot seen,
    where shipped; its invisible groups the invisible-trained ones."""
    from solonav.baselines.shipped import shipped_path
    from solonav.eval.benchmark import default_methods, group_header

    for key, kind in (("cadrl", "cadrl"), ("sarl-oracle", "sarl")):
        method = default_methods()[key]
        for setting in ("visible", "invisible"):
            weights = shipped_path(kind, setting == "visible")
            assert method.weights_for(setting) == str(weights)
            assert method.factory(setting).keywords["visible"] is (setting == "visible")
            header = group_header(method, setting, "circle_crossing", "test")
            assert header["weights_sha256"] == file_digest(str(weights)) and "visible" not in header["options"]
