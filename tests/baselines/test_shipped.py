"""The shipped CADRL / LSTM-RL / SARL weights: records, safe loading, and behaviour on validation cases."""

from __future__ import annotations

import json

import pytest
import torch

from solonav.baselines.crowdnav_rl import SHIPPED_DIR, load_value_net, shipped_weights
from solonav.eval.metrics import aggregate
from solonav.eval.runner import EpisodeSpec, run_episodes
from solonav.policies import policy_factory

KINDS = {"cadrl": "cadrl", "lstm_rl": "lstm-rl", "sarl": "sarl"}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_shipped_weights_have_their_record(kind):
    path = shipped_weights(kind)
    record = json.loads(path.with_suffix(".json").read_text())
    assert record["kind"] == kind
    assert record["command"].startswith((f"python -m solonav.baselines.crowdnav_rl {kind}",  # the trainer's old home
                                         f"solonav baselines train {kind}"))
    il, phases = record["imitation_learning"], [record["reinforcement_learning"], *record.get("continued", [])]
    assert il["cases"][1] == phases[0]["cases"][0]  # RL runs on cases IL never saw, each phase after the last
    assert all(a["cases"][1] == b["cases"][0] for a, b in zip(phases, phases[1:], strict=False))
    last = phases[-1]
    if last.get("partial"):  # stopped after a validation: the record is the checkpoint written then
        assert last["evaluations"][-1]["episode"] < last["cases"][1] - last["cases"][0]
    assert last["kept"] in last["evaluations"]
    assert last["kept"]["success"] == max(e["success"] for e in last["evaluations"])
    state = torch.load(path, weights_only=True)  # plain tensors: loading runs no code
    assert all(isinstance(v, torch.Tensor) for v in state.values())
    assert load_value_net(path).kind == kind


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_shipped_policies_reach_the_goal_on_validation_cases(kind):
    """A floor far below their measured rates (docs/baselines.md), but far above an untrained network's."""
    torch.set_num_threads(1)
    specs = [EpisodeSpec("circle_crossing", "val", i) for i in range(20)]
    results = run_episodes(policy_factory(KINDS[kind]), specs, workers=1)
    summary = aggregate([r.metrics for r in results])
    assert summary["success_rate"] >= 0.5, summary


def test_missing_weights_are_named(monkeypatch, tmp_path):
    from solonav.baselines import crowdnav_rl
    from solonav.utils.validation import ConfigError

    monkeypatch.setattr(crowdnav_rl, "SHIPPED_DIR", tmp_path)
    with pytest.raises(ConfigError, match="no shipped sarl weights at .*sarl.pt; train them with"):
        crowdnav_rl.shipped_weights("sarl")
    assert SHIPPED_DIR.name == "baselines"
