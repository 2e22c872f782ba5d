"""Saving and loading models: identical predictions after a round trip, and mismatches refused."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
import torch

from solonav.predict.models import ModelConfig, build_model
from solonav.predict.predictor import TorchPredictor, get_predictor, load_model, save_model
from solonav.utils.validation import ConfigError


def trained_like(kind: str) -> torch.nn.Module:
    torch.manual_seed(1)
    model = build_model(ModelConfig(kind=kind, hidden=16, embed=8))
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.05 * torch.randn_like(p))  # non-zero everywhere, like a trained model
    return model.eval()


def histories(n: int = 7) -> np.ndarray:
    rng = np.random.default_rng(5)
    return rng.uniform(-3, 3, (n, 1, 2)) + rng.uniform(-0.5, 0.5, (n, 1, 2)) * np.arange(8)[None, :, None]


@pytest.mark.parametrize("kind", ["social_lstm", "ego_lstm"])
def test_round_trip_gives_identical_predictions(tmp_path, kind):
    model = trained_like(kind)
    path = save_model(model, tmp_path / "m.pt", {"command": "test", "seed": 1})
    record = json.loads((tmp_path / "m.json").read_text())
    assert record["config"] == model.config.to_dict() and record["command"] == "test"
    loaded = load_model(path, obs_len=8, pred_len=12, dt=0.4, kind=kind)
    h = histories()
    np.testing.assert_array_equal(loaded.predict(h), TorchPredictor(model).predict(h))
    assert not list(tmp_path.glob(".*tmp*"))  # nothing half-written left behind


def test_expected_lengths_are_enforced(tmp_path):
    path = save_model(trained_like("social_lstm"), tmp_path / "m.pt", {})
    with pytest.raises(ConfigError, match="pred_len=12 but 8 is required"):
        load_model(path, pred_len=8)
    with pytest.raises(ConfigError, match="kind='social_lstm' but 'ego_lstm' is required"):
        load_model(path, kind="ego_lstm")


def test_record_disagreeing_with_weights_is_refused(tmp_path):
    path = save_model(trained_like("social_lstm"), tmp_path / "m.pt", {})
    record = json.loads((tmp_path / "m.json").read_text())
    record["config"]["hidden"] = 128
    (tmp_path / "m.json").write_text(json.dumps(record))
    with pytest.raises(ConfigError, match="hidden: record 128 vs weights 16"):
        load_model(path)


def test_weights_not_matching_their_config_are_refused(tmp_path):
    path = save_model(trained_like("social_lstm"), tmp_path / "m.pt", {})
    payload = torch.load(path, weights_only=True)
    payload["config"]["hidden"] = 32  # tensors are still hidden=16
    torch.save(payload, path)
    (tmp_path / "m.json").unlink()
    with pytest.raises(ConfigError, match=r"m\.pt: the predictor weights do not fit the network .*size mismatch"):
        load_model(path)


class _Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_loading_never_executes_code(tmp_path, capsys):
    path = tmp_path / "evil.pt"
    with open(path, "wb") as fh:
        pickle.dump({"format": "solonav.predict.model", "x": _Evil()}, fh, protocol=2)
    with pytest.raises(ConfigError, match=r"evil\.pt: not a readable solonav predictor file"):
        load_model(path)
    assert "must never run" not in capsys.readouterr().out
    other = tmp_path / "other.pt"
    torch.save({"state_dict": {}}, other)
    with pytest.raises(ConfigError, match="not a solonav predictor file"):
        load_model(other)


def test_get_predictor_names(tmp_path):
    assert get_predictor("cv").name == "cv" and get_predictor("linear").name == "linear"
    with pytest.raises(ConfigError, match="--model must be one of"):
        get_predictor("gpt")
    with pytest.raises(ConfigError, match=r"solonav predictor file .*none\.pt.* does not exist"):
        get_predictor(str(tmp_path / "none.pt"))
