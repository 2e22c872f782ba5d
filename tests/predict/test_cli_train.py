"""``solonav predict`` through a stand-alone parser, and training: seeds, checkpoints, resume."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from solonav.cli.main import main as solonav_main
from solonav.predict.data import load_split
from solonav.predict.models import ModelConfig
from solonav.predict.train import TrainConfig, train_model
from solonav.utils.validation import ConfigError


def run(argv: list[str]) -> int:
    return solonav_main(argv)


def test_train_then_eval_on_a_tiny_fold(tiny_data, tmp_path, capsys):
    out = tmp_path / "m" / "ego_lstm-hotel.pt"
    assert run(["predict", "train", "--fold", "hotel", "--model", "ego_lstm", "--data", str(tiny_data),
                "--epochs", "2", "--batch", "4", "--hidden", "16", "--embed", "8", "--out", str(out),
                "--checkpoint", str(tmp_path / "m" / "c.ckpt.pt"), "--flip", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    on_disk = json.loads(out.with_suffix(".json").read_text())
    for key in ("command", "data", "seed", "epochs", "wall_time_s", "metrics", "config"):
        assert key in on_disk
    assert record["fold"] == "hotel" and on_disk["data"]["digest"].startswith("sha256:")
    assert "--fold hotel" in on_disk["command"] and "--hidden 16" in on_disk["command"]
    assert "--flip" in record["command"]
    assert on_disk["train_config"]["flip"] is True
    assert not list(tmp_path.rglob("*.ckpt.pt"))  # the checkpoint goes once the model is written
    assert run(["predict", "eval", "--model", str(out), "--fold", "hotel", "--data", str(tiny_data), "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["held_out"] is True
    assert ev["ade"] == pytest.approx(on_disk["metrics"]["test"]["sgan"]["ade"])
    assert ev["all"]["tracks"] == on_disk["data"]["counts"]["test"]["tracks_all"]


def test_train_bad_values_are_clear_errors(tiny_data, tmp_path, capsys):
    assert run(["predict", "train", "--fold", "hotel", "--data", str(tiny_data), "--epochs", "0",
                "--out", str(tmp_path / "x.pt")]) == 2
    assert "train.epochs" in capsys.readouterr().err
    assert run(["predict", "train", "--fold", "hotel", "--data", str(tmp_path / "nope")]) == 2
    assert "--data" in capsys.readouterr().err
    assert run(["predict", "train", "--fold", "hotel", "--data", str(tiny_data), "--out", str(tmp_path / "x.bin")]) == 2
    assert "--out must end in .pt" in capsys.readouterr().err


def test_table_prints_published_rows_beside_ours(capsys):
    assert run(["predict", "table", "--models", "cv,linear", "--protocol", "all"]) == 0
    text = capsys.readouterr().out
    assert "| Social-LSTM (published) | 1.09/2.35 |" in text
    assert "| Linear (published) |" in text and "| constant velocity (last step) (published) |" in text
    # our constant velocity on all windows reproduces the published constant-velocity row
    assert "| cv (ours) | 1.08/2.28 | 0.32/0.61 | 0.52/1.17 | 0.43/0.95 | 0.32/0.72 |" in text
    assert "| linear (ours) |" in text


def test_plot_writes_a_picture(tmp_path, capsys):
    out = tmp_path / "p.png"
    assert run(["predict", "plot", "--fold", "hotel", "--model", "cv,linear", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"


def test_flip_mirrors_whole_windows():
    from solonav.predict.train import flip_windows

    obs = np.ones((6, 8, 2), np.float32)
    fut = np.ones((6, 12, 2), np.float32)
    o, f = flip_windows(obs, fut, np.array([1, 2, 3]), np.random.default_rng(0))
    assert (o[..., 0] == 1).all() and (f[..., 0] == 1).all()
    signs = o[:, 0, 1]
    assert set(signs[1:3]) in ({1.0}, {-1.0}) and set(signs[3:]) in ({1.0}, {-1.0})  # a window flips as a whole
    assert (f[:, :, 1] == signs[:, None]).all()


def _train(tiny_data, ckpt=None, resume=False, epochs=2):
    mc = ModelConfig(kind="social_lstm", hidden=8, embed=4)
    tc = TrainConfig(epochs=epochs, batch_windows=8, seed=3)
    tr, va = load_split(tiny_data, "hotel", "train"), load_split(tiny_data, "hotel", "val")
    return train_model(mc, tc, tr, va, checkpoint=ckpt, resume=resume)


def test_training_is_reproducible_and_resumes_exactly(tiny_data, tmp_path):
    torch.set_num_threads(1)
    a, b = _train(tiny_data), _train(tiny_data)
    for k, v in a.model.state_dict().items():
        assert torch.equal(v, b.model.state_dict()[k])
    ckpt = tmp_path / "c.pt"
    # an interrupted run: the checkpoint after epoch 1 of 2, then resumed
    import solonav.predict.train as train_mod

    full = _train(tiny_data, ckpt=tmp_path / "full.pt")
    state = torch.load(tmp_path / "full.pt", weights_only=True)
    assert state["epoch"] == 2
    one = _train(tiny_data, ckpt=ckpt, epochs=2)  # writes epochs 1 and 2; rebuild an epoch-1 checkpoint
    del one
    ckpt.unlink()
    mc = ModelConfig(kind="social_lstm", hidden=8, embed=4)
    tr, va = load_split(tiny_data, "hotel", "train"), load_split(tiny_data, "hotel", "val")

    class Stop(Exception):
        pass

    def stop_after_first_epoch(epoch, batch, n, loss):
        if epoch == 1:
            raise Stop

    with pytest.raises(Stop):
        train_mod.train_model(mc, TrainConfig(epochs=2, batch_windows=8, seed=3), tr, va, checkpoint=ckpt,
                              progress=stop_after_first_epoch)
    assert torch.load(ckpt, weights_only=True)["epoch"] == 1
    resumed = _train(tiny_data, ckpt=ckpt, resume=True)
    assert resumed.epochs_run == 1 and resumed.best_epoch == full.best_epoch
    for k, v in full.model.state_dict().items():
        assert torch.equal(v, resumed.model.state_dict()[k])
    assert [h["val_ade"] for h in resumed.history] == [h["val_ade"] for h in full.history]
    np.testing.assert_equal(len(resumed.history), 2)
    with pytest.raises(ConfigError, match="another model/train config"):
        train_model(ModelConfig(kind="social_lstm", hidden=16, embed=4), TrainConfig(epochs=2, batch_windows=8,
                    seed=3), tr, va, checkpoint=ckpt, resume=True)
