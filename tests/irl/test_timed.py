"""Learning on the time-expanded grid (solonav.irl.timed, TrainConfig(space_time=True), solonav train --space-time):
the reward is recovered from demonstrations sampled from a known one, the timed cut follows the recorded robot, and a
space-time model tells the planner how to plan with it."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from solonav.cli.main import main
from solonav.features import FeatureStack, LocalGrid
from solonav.irl.config import TrainConfig
from solonav.irl.fit import generic_spec
from solonav.irl.model import load_reward_model, save_reward_model
from solonav.irl.reward_net import RewardNet, RewardNetConfig
from solonav.irl.samples import PathSample, load_samples, segment_inputs
from solonav.irl.timed import space_time_mdp, timed_samples
from solonav.irl.train import train
from solonav.mdp.space_time import timed_path_log_likelihoods
from solonav.planning import SoloPlanner
from solonav.planning.local_planner import LocalPlannerConfig
from solonav.sim.recording import DemoDataset
from solonav.utils.validation import ConfigError
from tests.sim.test_recording import straight_record

TRUE_WEIGHTS = np.array([1.0, -3.0])  # reward = 1 * goal-ness - 3 * "someone is here at this step"


def maxent_samples(n: int, seed: int, steps: int = 4) -> list[PathSample]:
    """Timed paths drawn from the MaxEnt distribution of TRUE_WEIGHTS on a 3 x 3 grid (wait, 4 + 4 moves), with
    one person mark per slice, moving; sampled forward with the soft policy, written out here in numpy."""
    rng = np.random.default_rng(seed)
    succ = space_time_mdp(3, 3).successors()
    goalness = np.repeat(np.linspace(1.0, 0.0, 3), 3)  # the top row is best
    out = []
    for _ in range(n):
        person = np.zeros((steps, 9))
        cell = rng.integers(9)
        for t in range(steps):
            person[t, cell] = 1.0
            cell = rng.choice(succ[cell])
        reward = TRUE_WEIGHTS[0] * goalness[None] + TRUE_WEIGHTS[1] * person  # (K, S)
        onward = [None] * steps  # W_t for t = K-1 .. 0
        w = reward[-1]
        onward[-1] = w
        for t in range(steps - 2, -1, -1):
            w = reward[t] + np.log(np.exp(w[succ]).sum(-1))
            onward[t] = w
        path = [int(rng.integers(9))]
        for t in range(1, steps):
            logits = onward[t][succ[path[-1]]]
            p = np.exp(logits - logits.max())
            path.append(int(succ[path[-1]][rng.choice(len(p), p=p / p.sum())]))
        features = np.stack([np.broadcast_to(goalness, (steps, 9)), person], 1).reshape(steps, 2, 3, 3)
        out.append(PathSample(features.astype(np.float32), np.array(path)))
    return out


def true_nll(samples: list[PathSample]) -> float:
    mdp = space_time_mdp(3, 3)
    feats = torch.from_numpy(np.stack([s.features for s in samples])).double()
    reward = torch.einsum("bkchw,c->bkhw", feats, torch.from_numpy(TRUE_WEIGHTS))
    paths = torch.from_numpy(np.stack([s.path for s in samples]))
    lengths = torch.full((len(samples),), paths.shape[1])
    return float(-timed_path_log_likelihoods(mdp, reward, paths, lengths).sum() / (lengths - 1).sum())


def test_space_time_maxent_recovers_the_penalty_of_where_someone_will_be(tmp_path):
    spec = generic_spec(2, 3, 3)
    config = TrainConfig(steps=300, ranking=False, space_time=True, hidden=(16,), lr=1e-2, eval_every=100,
                         samples_per_step=64)
    val = maxent_samples(200, 1)
    untrained = RewardNet(RewardNetConfig(in_channels=2, hidden=(16,)))
    result = train(maxent_samples(600, 0), val, spec, config, tmp_path / "st.pt", progress=False)
    with torch.no_grad():
        grid = torch.tensor([[g, p] for g in (0.0, 0.5, 1.0) for p in (0.0, 1.0)], dtype=torch.float32)
        r = result.net(grid.reshape(6, 2, 1, 1)).reshape(3, 2).numpy()
    penalty = r[:, 1] - r[:, 0]  # reward on someone's cell minus a free cell, at each goal-ness
    slope = r[2, 0] - r[0, 0]
    assert np.all(penalty < -2.0) and np.all(penalty > -4.5), penalty
    assert 0.5 < slope < 1.6, slope
    # Its likelihood of held-out paths is near the true reward's, and far above an untrained network's.
    nll, truth = result.metrics["val_nll_per_move"], true_nll(val)
    assert nll < truth + 0.05
    from solonav.irl.medirl import SampleBatch
    from solonav.irl.train import evaluate

    assert evaluate(untrained, space_time_mdp(3, 3), SampleBatch.from_samples(val), 0.95)["nll_per_move"] > nll + 0.1


def test_timed_training_refuses_what_does_not_fit():
    timed, plain = maxent_samples(4, 0), [PathSample(np.zeros((2, 3, 3), np.float32), np.array([0, 1]))]
    spec = generic_spec(2, 3, 3)
    with pytest.raises(ConfigError, match="train.space_time is False but the samples are timed"):
        train(timed, [], spec, TrainConfig(steps=1, ranking=False), progress=False)
    with pytest.raises(ConfigError, match="train.space_time is True but the samples are time-free"):
        train(plain, [], spec, TrainConfig(steps=1, ranking=False, space_time=True), progress=False)
    with pytest.raises(ConfigError, match="train.space_time takes 'autograd' only"):
        TrainConfig(space_time=True, ranking_gradient="broadcast_up")


def recorded_dataset(tmp_path, episodes: int = 3) -> DemoDataset:
    dataset = DemoDataset.open(tmp_path / "ds", create=True)
    for k in range(episodes):
        dataset.add(straight_record(steps=24, jolt_at=4 + 3 * k, episode_id=f"e{k}"), "train")
    return DemoDataset.open(tmp_path / "ds")


def test_the_timed_cut_follows_the_robot_one_cell_per_second_through_the_predicted_scene(tmp_path):
    dataset = recorded_dataset(tmp_path)
    stack = FeatureStack(LocalGrid(3, 3, 1.0))
    plain = load_samples(dataset, stack, splits=("train",))
    timed = timed_samples(dataset, stack, plain)["train"]
    assert 0 < len(timed) <= len(plain["train"])
    records = {rec.episode_id: rec for rec in dataset.episodes("train")}
    from solonav.features.grid import grid_segments

    by_key = {(s.episode_id, s.t_start): s for s in plain["train"]}
    for sample in timed:
        rec = records[sample.episode_id]
        seg = next(g for g in grid_segments(stack.grid, rec.robot_pos, rec.robot_goal, rec.robot_heading, "goal")
                   if g.start == sample.t_start)
        # One cell per second: the robot drives 1 m/s along +y, straight up the grid's middle column.
        frames = sample.t_start + 4 * np.arange(len(sample.path))
        cells = stack.grid.state_of(stack.grid.world_to_cell(rec.robot_pos[frames], seg.pose))
        np.testing.assert_array_equal(sample.path, cells)
        assert sample.features.shape == (len(sample.path), len(stack.spec.channels), 3, 3)
        # Slice k is the scene with the people k seconds ahead; slice 0 is the time-free sample's map.
        np.testing.assert_allclose(sample.features[0], by_key[(sample.episode_id, sample.t_start)].features)
        inputs = segment_inputs(rec, seg)
        for k in range(len(sample.path)):
            np.testing.assert_allclose(sample.features[k], stack.compute(inputs.advanced(float(k))), atol=1e-6)
        assert sample.svcr == by_key[(sample.episode_id, sample.t_start)].svcr


def test_a_grid_whose_cell_travel_is_no_whole_number_of_frames_is_refused(tmp_path):
    # 0.33 m at 1 m/s is 1.32 frames of 0.25 s: the planner's slices (0.33 s) would not be the ones learned on.
    dataset = recorded_dataset(tmp_path, episodes=1)
    stack = FeatureStack(LocalGrid(9, 9, 0.33))
    with pytest.raises(ConfigError, match=r"resolution 0.33 m / v_pref 1.0 m/s = 0.33 s\) to be a whole number"):
        timed_samples(dataset, stack, load_samples(dataset, stack, splits=("train",)))


def test_a_space_time_model_tells_the_planner_to_plan_in_space_time(tmp_path):
    dataset = recorded_dataset(tmp_path)
    out = tmp_path / "st.pt"
    assert main(["train", "--data", str(dataset.root), "--out", str(out), "--space-time", "--no-ranking",
                 "--steps", "3", "--quiet"]) == 0
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["planner"] == {"objective": "space_time", "diagonals": True}
    assert record["train_config"]["space_time"] is True
    planner = SoloPlanner.from_file(out)
    assert planner.config.objective == "space_time" and planner.config.diagonals
    assert SoloPlanner.from_file(out, objective="exit").config.objective == "exit"  # --objective overrides it
    assert SoloPlanner.from_file(out, config=LocalPlannerConfig()).config.objective == "exit"  # as given
    # A time-free model says nothing: the defaults.
    assert main(["train", "--data", str(dataset.root), "--out", str(tmp_path / "free.pt"), "--no-ranking",
                 "--steps", "3", "--quiet"]) == 0
    free = json.loads((tmp_path / "free.json").read_text())
    assert "planner" not in free and "space_time" not in free["train_config"]
    assert free["data_digest"] != record["data_digest"]
    assert SoloPlanner.from_file(tmp_path / "free.pt").config.objective == "exit"
    # A record naming a planner setting the planner does not know is refused by name.
    net, rec = load_reward_model(out)
    from solonav.features.stack import FeatureSpec

    save_reward_model(tmp_path / "odd.pt", net, FeatureSpec.from_dict(rec["feature_spec"]), planner={"speed": 2})
    with pytest.raises(ConfigError, match=r"odd.pt: the record's planner settings may name .* got \['speed'\]"):
        SoloPlanner.from_file(tmp_path / "odd.pt")
    spec = FeatureSpec.from_dict(rec["feature_spec"])
    for planner, message in (({"objective": "sideways"}, "planner.objective must be one of"),
                             ({"diagonals": "yes"}, "planner.diagonals must be true or false, got 'yes'")):
        save_reward_model(tmp_path / "odd.pt", net, spec, planner=planner)
        with pytest.raises(ConfigError, match=message):
            SoloPlanner.from_file(tmp_path / "odd.pt")


def test_space_time_training_reads_each_episode_file_once(tmp_path, monkeypatch):
    import solonav.sim.recording as recording

    dataset = recorded_dataset(tmp_path)
    reads = []
    load = recording.load_episode
    monkeypatch.setattr(recording, "load_episode", lambda path, *a, **k: reads.append(path) or load(path, *a, **k))
    assert main(["train", "--data", str(dataset.root), "--out", str(tmp_path / "st.pt"), "--space-time",
                 "--no-ranking", "--steps", "2", "--quiet"]) == 0
    assert len(reads) == len(set(reads)) == 3
