"""Loading saved weights: bad files, mismatched and non-finite weights are refused, naming the file and tensor."""

from __future__ import annotations

import pickle

import pytest
import torch
from torch import nn

from solonav.utils.validation import ConfigError
from solonav.utils.weights import load_state_into, load_weights_file


class _Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_a_good_file_loads_into_its_network(tmp_path):
    net = nn.Linear(3, 2)
    torch.save(net.state_dict(), tmp_path / "w.pt")
    other = nn.Linear(3, 2)
    load_state_into(other, load_weights_file(tmp_path / "w.pt"), tmp_path / "w.pt")
    torch.testing.assert_close(other.weight, net.weight)


def test_missing_unreadable_and_code_running_files_are_refused(tmp_path, capsys):
    with pytest.raises(ConfigError, match=r"value network file '.*none\.pt' does not exist"):
        load_weights_file(tmp_path / "none.pt", "value network")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ConfigError, match=r"junk\.pt: not a readable predictor file"):
        load_weights_file(tmp_path / "junk.pt", "predictor")
    with open(tmp_path / "evil.pt", "wb") as fh:
        pickle.dump({"x": _Evil()}, fh, protocol=2)
    with pytest.raises(ConfigError, match=r"evil\.pt: not a readable"):
        load_weights_file(tmp_path / "evil.pt")
    assert "must never run" not in capsys.readouterr().out


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_weights_are_refused_naming_the_tensor(tmp_path, value):
    state = nn.Linear(3, 2).state_dict()
    state["bias"][1] = value
    net = nn.Linear(3, 2)
    before = net.bias.detach().clone()
    with pytest.raises(ConfigError, match=r"m\.pt: the reward model weight 'bias' holds NaN or infinite values"):
        load_state_into(net, state, tmp_path / "m.pt", "reward model")
    torch.testing.assert_close(net.bias.detach(), before)  # nothing was loaded


def test_weights_that_do_not_fit_are_refused(tmp_path):
    with pytest.raises(ConfigError, match=r"m\.pt: the model weights do not fit .*size mismatch for weight"):
        load_state_into(nn.Linear(3, 2), nn.Linear(4, 2).state_dict(), tmp_path / "m.pt")
    with pytest.raises(ConfigError, match=r"do not fit .*Missing key\(s\) in state_dict: \"bias\""):
        load_state_into(nn.Linear(3, 2), {"weight": torch.zeros(2, 3)}, tmp_path / "m.pt")
    with pytest.raises(ConfigError, match=r"do not fit .*Unexpected key\(s\)"):
        load_state_into(nn.Linear(3, 2), {**nn.Linear(3, 2).state_dict(), "extra": torch.zeros(1)},
                        tmp_path / "m.pt")
    with pytest.raises(ConfigError, match=r"m\.pt: the model weights are a list, not a state dict"):
        load_state_into(nn.Linear(3, 2), [1, 2], tmp_path / "m.pt")
