"""The shipped CADRL / LSTM-RL / SARL weights: records, safe loading, and behaviour on validation cases."""

from __future__ import annotations

import json

import pytest
import torch

from solonav.baselines.crowdnav_rl import load_value_net, shipped_weights
from solonav.baselines.shipped import SHIPPED_DIR
from solonav.baselines.training import cases_used_until
from solonav.eval.metrics import aggregate
from solonav.eval.runner import EpisodeSpec, run_episodes
from solonav.policies import policy_factory

KINDS = {"cadrl": "cadrl", "lstm_rl": "lstm-rl", "sarl": "sarl"}
SETTINGS = [(kind, visible) for kind in sorted(KINDS) for visible in (False, True)
            if not visible or (SHIPPED_DIR / f"{kind}_visible.pt").is_file()]  # each kind's shipped settings


@pytest.mark.parametrize(("kind", "visible"), SETTINGS)
def test_shipped_weights_have_their_record(kind, visible):
    path = shipped_weights(kind, visible)
    record = json.loads(path.with_suffix(".json").read_text())
    assert record["kind"] == kind and record.get("robot_visible", False) is visible
    assert record["command"].startswith((f"python -m solonav.baselines.crowdnav_rl {kind}",  # the trainer's old home
                                         f"solonav baselines train {kind}"))
    il, phases = record["imitation_learning"], [record["reinforcement_learning"], *record.get("continued", [])]
    assert il["cases"][1] == phases[0]["cases"][0]  # RL runs on cases IL never saw, each phase after the last
    assert all(cases_used_until(a) == b["cases"][0] for a, b in zip(phases, phases[1:], strict=False))
    for phase in phases:
        if phase.get("partial"):  # stopped after a validation: the record is the checkpoint written then
            assert phase["evaluations"][-1]["episode"] < phase["cases"][1] - phase["cases"][0]
    last = phases[-1]
    assert last["kept"] in last["evaluations"]
    assert last["kept"]["success"] == max(e["success"] for e in last["evaluations"])
    state = torch.load(path, weights_only=True)  # plain tensors: loading runs no code
    assert all(isinstance(v, torch.Tensor) for v in state.values())
    assert load_value_net(path).kind == kind


@pytest.mark.parametrize(("kind", "visible"), SETTINGS)
def test_shipped_policies_reach_the_goal_on_validation_cases(kind, visible):
    """A floor far below their measured rates (docs/baselines.md), but far above an untrained network's; the
    policy in the visible setting runs the weights trained there."""
    from solonav.sim.robot import RobotConfig
    from solonav.sim.world import WorldConfig

    torch.set_num_threads(1)
    specs = [EpisodeSpec("circle_crossing", "val", i) for i in range(20)]
    policy = policy_factory(KINDS[kind], visible=visible)
    assert policy().net.kind == kind
    results = run_episodes(policy, specs, WorldConfig(robot=RobotConfig(visible=visible)), workers=1)
    summary = aggregate([r.metrics for r in results])
    assert summary["success_rate"] >= 0.5, summary


def test_missing_weights_are_named(monkeypatch, tmp_path):
    from solonav.baselines import crowdnav_rl, shipped
    from solonav.utils.validation import ConfigError

    monkeypatch.setattr(shipped, "SHIPPED_DIR", tmp_path)
    with pytest.raises(ConfigError, match="no shipped sarl weights at .*sarl.pt; train them with"):
        crowdnav_rl.shipped_weights("sarl")
    with pytest.raises(ConfigError, match="no shipped sarl weights at .*sarl.pt"):  # no visible ones either
        crowdnav_rl.shipped_weights("sarl", visible=True)
    (tmp_path / "sarl.pt").write_bytes(b"")
    assert crowdnav_rl.shipped_weights("sarl", visible=True) == tmp_path / "sarl.pt"  # the invisible-trained ones
    (tmp_path / "sarl_visible.pt").write_bytes(b"")
    assert crowdnav_rl.shipped_weights("sarl", visible=True) == tmp_path / "sarl_visible.pt"
    assert crowdnav_rl.shipped_weights("sarl") == tmp_path / "sarl.pt"
    assert SHIPPED_DIR.name == "baselines"
