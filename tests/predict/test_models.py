"""Predictors: baselines on straight lines, the pooling grid by hand, Social-LSTM against a per-person loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from solonav.predict.models import (
    EgoLSTM,
    ModelConfig,
    SocialLSTM,
    build_model,
    grid_cells,
    scene_pairs,
    social_lstm_reference,
    social_pool,
)
from solonav.predict.predictor import ConstantVelocity, LinearFit, TorchPredictor
from solonav.utils.validation import ConfigError


def straight_lines(n: int = 5, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    start = rng.uniform(-5, 5, (n, 1, 2))
    vel = rng.uniform(-0.6, 0.6, (n, 1, 2))
    t = np.arange(20)[None, :, None]
    track = start + vel * t
    return track[:, :8], track[:, 8:]


@pytest.mark.parametrize("cls", [ConstantVelocity, LinearFit])
def test_baselines_are_exact_on_straight_lines(cls):
    obs, fut = straight_lines()
    pred = cls().predict(obs)
    assert pred.shape == (5, 12, 2)
    assert np.linalg.norm(pred - fut, axis=-1).mean() < 1e-9  # ADE = 0


def test_cv_uses_the_last_step_and_linear_the_fit():
    obs = np.zeros((1, 8, 2))
    obs[0, :, 0] = [0, 1, 2, 3, 4, 5, 6, 8]  # speeds up at the end
    cv = ConstantVelocity().predict(obs)
    np.testing.assert_allclose(cv[0, :, 0], 8 + 2 * np.arange(1, 13))
    lin = LinearFit().predict(obs)
    slope, icpt = np.polyfit(np.arange(8), obs[0, :, 0], 1)
    np.testing.assert_allclose(lin[0, :, 0], icpt + slope * np.arange(8, 20))


def test_predict_checks_shapes():
    with pytest.raises(ConfigError, match=r"\(N, 8, 2\)"):
        ConstantVelocity().predict(np.zeros((3, 6, 2)))
    with pytest.raises(ConfigError, match="mask must have shape"):
        ConstantVelocity().predict(np.zeros((3, 8, 2)), np.ones((3, 7), bool))
    assert ConstantVelocity().predict(np.zeros((0, 8, 2))).shape == (0, 12, 2)


def test_scene_pairs_stay_within_scenes():
    ii, jj = scene_pairs(np.array([0, 3, 4, 6]))
    pairs = set(zip(ii.tolist(), jj.tolist(), strict=True))
    assert pairs == {(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1), (4, 5), (5, 4)}


def test_pooling_grid_hand_worked_three_people():
    # grid 4 x 4 over a 4 m square: cells 1 m; cell (cx, cy) covers x in [-2 + cx, -1 + cx), flat index 4 cx + cy.
    pos = torch.tensor([[0.0, 0.0], [0.5, 0.5], [-1.5, 1.9]])  # A, B, C
    h = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])  # hidden size 2
    ii, jj = scene_pairs(np.array([0, 3]))
    cells, inside = grid_cells(pos[jj] - pos[ii], grid=4, neighborhood=4.0)
    pooled = social_pool(cells, inside, ii, h[jj], 3, 4).view(3, 16, 2)
    expected = torch.zeros(3, 16, 2)
    expected[0, 4 * 2 + 2] = h[1]  # A sees B at (0.5, 0.5): cell (2, 2)
    expected[0, 4 * 0 + 3] = h[2]  # A sees C at (-1.5, 1.9): cell (0, 3)
    expected[1, 4 * 1 + 1] = h[0]  # B sees A at (-0.5, -0.5): cell (1, 1)
    expected[1, 4 * 0 + 3] = h[2]  # B sees C at (-2.0, 1.4): x = -2 is the grid's closed edge, cell (0, 3)
    expected[2, 4 * 3 + 0] = h[0]  # C sees A at (1.5, -1.9): cell (3, 0); B at (2.0, -1.4) is outside
    torch.testing.assert_close(pooled, expected)


def test_pooling_sums_neighbours_in_one_cell():
    pos = torch.tensor([[0.0, 0.0], [0.2, 0.3], [0.7, 0.9]])
    h = torch.tensor([[5.0], [1.0], [2.0]])
    ii, jj = scene_pairs(np.array([0, 3]))
    cells, inside = grid_cells(pos[jj] - pos[ii], 4, 4.0)
    pooled = social_pool(cells, inside, ii, h[jj], 3, 4).view(3, 16)
    assert pooled[0, 10] == 3.0 and pooled[0].sum() == 3.0


def crowd(n: int, seed: int) -> torch.Tensor:
    rng = np.random.default_rng(seed)
    start = rng.uniform(-1.5, 1.5, (n, 1, 2))
    vel = rng.uniform(-0.4, 0.4, (n, 1, 2))
    return torch.tensor(start + vel * np.arange(8)[None, :, None] + rng.normal(0, 0.03, (n, 8, 2)),
                        dtype=torch.float32)


def test_social_lstm_vectorised_equals_per_person_loop():
    torch.manual_seed(0)
    model = SocialLSTM(ModelConfig(kind="social_lstm", hidden=16, embed=8, grid=4, neighborhood=2.0)).eval()
    obs = crowd(6, 1)
    with torch.no_grad():
        fast = model(obs, scene_pairs(np.array([0, 6])))
        slow = social_lstm_reference(model, obs)
    torch.testing.assert_close(fast, slow, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("kind", ["social_lstm", "ego_lstm"])
def test_people_permute_and_scenes_do_not_interact(kind):
    torch.manual_seed(0)
    model = build_model(ModelConfig(kind=kind, hidden=16, embed=8, neighborhood=8.0)).eval()
    if kind == "ego_lstm":  # make the (zero-initialised) decoder matter
        torch.nn.init.normal_(model.decoder[-1].weight, std=0.1)
    a, b = crowd(4, 2), crowd(3, 3)
    with torch.no_grad():
        both = model(torch.cat([a, b]), scene_pairs(np.array([0, 4, 7])))
        alone_a = model(a, scene_pairs(np.array([0, 4])))
        perm = torch.tensor([2, 0, 3, 1])
        permuted = model(a[perm], scene_pairs(np.array([0, 4])))
    torch.testing.assert_close(both[:4], alone_a, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(permuted, alone_a[perm], rtol=1e-5, atol=1e-6)
    assert not torch.allclose(both[4:], model(b, scene_pairs(np.array([0, 1, 2, 3]))).detach())  # social


def test_untrained_ego_lstm_is_constant_velocity_and_rotation_invariant():
    torch.manual_seed(0)
    model = EgoLSTM(ModelConfig(kind="ego_lstm", hidden=16, embed=8)).eval()
    obs = crowd(5, 4).double().numpy()
    pred = TorchPredictor(model).predict(obs)
    np.testing.assert_allclose(pred, ConstantVelocity().predict(obs), atol=1e-5)
    torch.nn.init.normal_(model.decoder[-1].weight, std=0.1)
    theta = 0.7
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    p = TorchPredictor(model)
    np.testing.assert_allclose(p.predict(obs @ rot.T), p.predict(obs) @ rot.T, atol=2e-5)


def test_residual_social_lstm_starts_as_constant_velocity():
    model = SocialLSTM(ModelConfig(kind="social_lstm", hidden=16, embed=8, residual=True)).eval()
    obs = crowd(5, 6).double().numpy()
    np.testing.assert_allclose(TorchPredictor(model).predict(obs), ConstantVelocity().predict(obs), atol=1e-5)


def test_config_validation_names_the_field():
    with pytest.raises(ConfigError, match="model.hidden"):
        ModelConfig(hidden=0)
    with pytest.raises(ConfigError, match="model.kind"):
        ModelConfig(kind="transformer")
    with pytest.raises(ConfigError, match="unknown field"):
        ModelConfig.from_dict({"kind": "social_lstm", "hiden": 3})
