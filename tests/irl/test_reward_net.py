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
