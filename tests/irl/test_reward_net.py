"""The per-cell reward network."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from solonav.irl import RewardNet, RewardNetConfig
from solonav.irl.reward_net import NumpyRewardFunction
from solonav.utils.validation import ConfigError


@pytest.mark.parametrize("activation", ["relu", "tanh", "elu"])
def test_numpy_forward_equals_torch(activation):
    torch.manual_seed(0)
    net = RewardNet(RewardNetConfig(in_channels=6, hidden=(16, 8), activation=activation))
    phi = torch.randn(6, 7, 5)
    with torch.no_grad():
        expected = net(phi).numpy()
    np.testing.assert_allclose(NumpyRewardFunction(net)(phi.numpy()), expected, atol=1e-5)


def test_same_mlp_on_every_cell_any_grid():
    torch.manual_seed(1)
    net = RewardNet()
    phi = torch.randn(2, 6, 4, 4)
    r = net(phi)
    assert r.shape == (2, 4, 4)
    # A cell's reward depends only on its own feature vector.
    one = net(phi[:1, :, 1:2, 2:3])
    assert torch.allclose(one[0, 0, 0], r[0, 1, 2])
    assert net(torch.randn(6, 31, 31)).shape == (31, 31)


def test_three_linear_layers_and_bad_config():
    net = RewardNet()
    assert sum(isinstance(m, torch.nn.Linear) for m in net.mlp) == 3
    with pytest.raises(ConfigError, match="reward_net.hidden"):
        RewardNetConfig(hidden=(0,))
    with pytest.raises(ConfigError, match="features must be"):
        net(torch.randn(5, 3, 3))


def test_context_input_sees_the_whole_grid():
    torch.manual_seed(0)
    net = RewardNet(RewardNetConfig(in_channels=3, hidden=(8, 8), context=True)).eval()
    assert net.mlp[0].in_features == 6  # each cell's 3 features and the grid's 3 means
    x = torch.rand(2, 3, 4, 5)
    y = x.clone()
    y[:, :, 0, 0] += 1.0  # change one far cell only
    with torch.no_grad():
        a, b = net(x), net(y)
        plain = RewardNet(RewardNetConfig(in_channels=3, hidden=(8, 8)))
        c, d = plain(x), plain(y)
    assert not torch.allclose(a[:, 3, 4], b[:, 3, 4])  # with context, another cell's reward moves
    torch.testing.assert_close(c[:, 3, 4], d[:, 3, 4])  # per cell, it does not
    # By hand: the same MLP on [phi(s), mean phi].
    cell = torch.cat([x[0, :, 2, 1], x[0].mean(dim=(1, 2))])
    torch.testing.assert_close(net(x[0])[2, 1], net.mlp(cell).squeeze())
    np.testing.assert_allclose(NumpyRewardFunction(net)(x[0].numpy()), net(x[0]).detach().numpy(), atol=1e-5)
    with pytest.raises(ConfigError, match="context"):
        RewardNetConfig(context="yes")


def test_context_model_round_trips(tmp_path):
    from solonav.features.grid import LocalGrid
    from solonav.features.stack import FeatureStack
    from solonav.irl.model import load_reward_model, save_reward_model

    spec = FeatureStack(LocalGrid(3, 3, 1.0)).spec
    net = RewardNet(RewardNetConfig(in_channels=len(spec.channels), hidden=(4, 4), context=True)).eval()
    save_reward_model(tmp_path / "m.pt", net, spec)
    loaded, record = load_reward_model(tmp_path / "m.pt")
    assert loaded.config.context and record["reward_net"]["context"] is True
    x = torch.rand(len(spec.channels), 3, 3)
    torch.testing.assert_close(loaded(x), net(x))


def test_scene_bias_adds_one_level_per_grid_that_the_planner_leaves_out(tmp_path):
    from solonav.features.grid import LocalGrid
    from solonav.features.stack import FeatureStack
    from solonav.irl.model import load_reward_model, save_reward_model

    torch.manual_seed(0)
    net = RewardNet(RewardNetConfig(in_channels=3, hidden=(8, 8), scene_bias=True)).eval()
    x = torch.rand(3, 4, 5)
    with torch.no_grad():
        full = net(x)
        cells = net.mlp(x.permute(1, 2, 0)).squeeze(-1)
        level = net.scene(x.mean(dim=(1, 2))).squeeze()
    torch.testing.assert_close(full, cells + level)  # r = f(phi(s)) + g(mean phi), the same g on every cell
    np.testing.assert_allclose(NumpyRewardFunction(net)(x.numpy()), cells.numpy(), atol=1e-5)  # planner: f only
    spec = FeatureStack(LocalGrid(3, 3, 1.0)).spec
    net6 = RewardNet(RewardNetConfig(in_channels=len(spec.channels), hidden=(4, 4), scene_bias=True)).eval()
    save_reward_model(tmp_path / "m.pt", net6, spec)
    loaded, _ = load_reward_model(tmp_path / "m.pt")
    y = torch.rand(len(spec.channels), 3, 3)
    assert loaded.config.scene_bias
    torch.testing.assert_close(loaded(y), net6(y))
