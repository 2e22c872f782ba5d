"""The fast value-network trainer (solonav.baselines.vec_train) against CrowdNav's sequential loop."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from torch import nn

from solonav.baselines.crowdnav_rl import ValueNetworkPolicy
from solonav.baselines.crowdnav_train import (
    ReplayMemory,
    RLConfig,
    collect_il_data,
    il_world_config,
    run_value_episode,
    td_targets,
)
from solonav.baselines.value_nets import make_value_net
from solonav.baselines.vec_train import (
    EpisodeTask,
    LocalRollouts,
    ProcessRollouts,
    RolloutSetting,
    _chunks,
    make_rollouts,
    run_episodes_together,
    train_rl_together,
    validate_together,
)
from solonav.cli.main import main as solonav_main
from solonav.sim.scenarios import make_scene
from solonav.sim.world import World
from solonav.utils.validation import ConfigError


def il_net(kind: str = "sarl", seed: int = 0) -> nn.Module:
    """A network with a little imitation learning, so its episodes are not all alike."""
    torch.manual_seed(seed)
    net = make_value_net(kind)
    from solonav.baselines.crowdnav_train import fit_value_net

    data = collect_il_data(4)
    fit_value_net(net, data.states, data.values, epochs=2)
    return net.eval()


@pytest.mark.parametrize("lookahead", ["oracle", "cv"])
def test_episodes_stepped_together_equal_the_policy_run_one_by_one(lookahead):
    """Four episodes stepped together (one batched forward per step) give the states, rewards, ends and times of
    ValueNetworkPolicy run on each alone, exploration included (each episode's own generator)."""
    net = il_net()
    setting = RolloutSetting("sarl", lookahead=lookahead)
    tasks = [EpisodeTask("train", 100 + i, eps, 7) for i, eps in enumerate([0.0, 0.3, 0.0, 0.6])]
    together = run_episodes_together([setting.make_world() for _ in tasks], net, tasks, setting)
    world = World(il_world_config())
    for task, rollout in zip(tasks, together, strict=True):
        policy = ValueNetworkPolicy(net, epsilon=task.epsilon, lookahead=lookahead)
        policy.rng = np.random.default_rng([task.seed, task.case])
        states, rewards, event, seconds = run_value_episode(world, policy, make_scene("circle_crossing", "train",
                                                                                      task.case))
        assert rollout.event == event.value and rollout.seconds == pytest.approx(seconds)
        np.testing.assert_allclose(rollout.rewards, rewards, rtol=1e-6, atol=1e-7)
        torch.testing.assert_close(rollout.states, torch.stack(states))


def test_rollouts_do_not_depend_on_the_number_of_workers():
    net = il_net("cadrl")
    setting = RolloutSetting("cadrl", scenario_options=(("human_num", 1),))
    tasks = [EpisodeTask("train", i, 0.4, 3) for i in range(6)]
    alone = LocalRollouts(setting).run(net, tasks)
    with ProcessRollouts(setting, 2) as rollouts:
        split = rollouts.run(net, tasks)
        il = rollouts.collect_il(range(5))
    assert [r.event for r in split] == [r.event for r in alone]
    for a, b in zip(alone, split, strict=True):
        torch.testing.assert_close(a.states, b.states)
    reference = collect_il_data(5, scenario_options={"human_num": 1})
    torch.testing.assert_close(il.states, reference.states)
    torch.testing.assert_close(il.values, reference.values)
    assert il.outcomes == reference.outcomes


def test_td_targets_hand_worked():
    """A network that returns 2 everywhere: targets r_t + 0.5 * 2, the last step's just r."""

    class Two(nn.Module):
        def forward(self, state):
            return torch.full((len(state), 1), 2.0)

    episodes = [torch.zeros(4, 5, 13), torch.zeros(2, 1, 13)]
    targets = td_targets(Two(), episodes, [[0.0, -0.1, 1.0], [-0.25]], 0.5)
    torch.testing.assert_close(targets[0], torch.tensor([1.0, 0.9, 1.0]))
    torch.testing.assert_close(targets[1], torch.tensor([-0.25]))


def test_chunks_cover_everything_in_order():
    assert _chunks(list(range(7)), 3) == [[0, 1], [2, 3, 4], [5, 6]]
    assert _chunks([1], 4) == [[1]]


def test_train_together_learns_and_keeps_the_best():
    net = il_net("cadrl")
    setting = RolloutSetting("cadrl", scenario_options=(("human_num", 1),))
    rl = RLConfig(episodes=20, train_batches=5, batch_size=20, evaluation_interval=10, validation_cases=4,
                  target_update_interval=10)
    memory = ReplayMemory(10_000)
    il = collect_il_data(4, scenario_options={"human_num": 1})
    memory.push(il.states, il.values)  # as CrowdNav keeps the IL pairs
    before = {k: v.clone() for k, v in net.state_dict().items()}
    record = train_rl_together(net, LocalRollouts(setting), rl, start=50, memory=memory, episodes_per_round=5)
    assert sum(record["outcomes"].values()) == 20 and record["memory"] == len(memory) >= len(il.states)
    assert [e["episode"] for e in record["evaluations"]] == [0, 10, 20]
    assert record["kept"] in record["evaluations"] and len(record["losses"]) == 20
    assert record["timing"]["episodes_per_round"] == 5
    assert any(not torch.equal(before[k], v) for k, v in net.state_dict().items())
    net.load_state_dict(record["best_state"])
    assert validate_together(LocalRollouts(setting), net, 4) == {k: v for k, v in record["kept"].items()
                                                                 if k in ("success", "collision", "timeout",
                                                                          "time", "cases")}


def test_a_round_must_divide_the_target_update_and_evaluation_intervals():
    net = make_value_net("cadrl")
    rollouts = LocalRollouts(RolloutSetting("cadrl"))
    with pytest.raises(ConfigError, match="episodes_per_round"):
        train_rl_together(net, rollouts, RLConfig(episodes=2), episodes_per_round=7)
    with pytest.raises(ConfigError, match="evaluation_interval"):
        train_rl_together(net, rollouts, RLConfig(episodes=2, evaluation_interval=25), episodes_per_round=10)
    with pytest.raises(ConfigError, match="workers"):
        make_rollouts(RolloutSetting("cadrl"), workers=-1)
    with pytest.raises(ConfigError, match="lookahead"):
        make_rollouts(RolloutSetting("cadrl", lookahead="psychic"), workers=0)


def _train(tmp_path, name: str, *extra: str) -> dict:
    out = tmp_path / f"{name}.pt"
    assert solonav_main(["baselines", "train", "cadrl", "--il-episodes", "4", "--il-epochs", "1", "--rl-episodes",
                         "4", "--evaluation-interval", "2", "--validation-cases", "2", "--episodes-per-round", "2",
                         "--no-compile", "--out", str(out), *extra]) == 0
    return json.loads(out.with_suffix(".json").read_text()) | {"weights": torch.load(out, weights_only=True)}


def test_the_command_line_trains_in_workers_reproducibly(tmp_path, capsys):
    first = _train(tmp_path, "a", "--workers", "2")
    again = _train(tmp_path, "b", "--workers", "2")
    assert first["parallel"] == {"workers": 2, "ray": None, "episodes_per_round": 2, "compile": False}
    rl = first["reinforcement_learning"]
    assert rl["cases"] == [4, 8] and [e["episode"] for e in rl["evaluations"]] == [0, 2, 4]
    assert rl["timing"]["workers"] == 2 and "--workers 2" in first["command"] and "--no-compile" in first["command"]
    for key, value in first["weights"].items():
        torch.testing.assert_close(value, again["weights"][key], rtol=0, atol=0)
    capsys.readouterr()


def test_compiled_sgd_matches_eager():
    """torch.compile changes how the SGD step is computed, not what: the same weights after 20 steps."""
    from solonav.baselines.crowdnav_train import SGDStep

    torch.manual_seed(0)
    eager_net = make_value_net("sarl")
    compiled_net = make_value_net("sarl")
    compiled_net.load_state_dict(eager_net.state_dict())
    eager, compiled = SGDStep(eager_net, 0.01), SGDStep(compiled_net, 0.01, compile=True)
    generator = torch.Generator().manual_seed(1)
    for _ in range(20):
        states, values = torch.randn(100, 5, 13, generator=generator), torch.randn(100, generator=generator)
        assert compiled(states, values) == pytest.approx(eager(states, values), rel=1e-4, abs=1e-6)
    for key, value in eager_net.state_dict().items():
        torch.testing.assert_close(compiled_net.state_dict()[key], value, rtol=1e-4, atol=1e-5)


def test_ray_actors_train_like_processes(tmp_path, capsys, ray_local):
    by_ray = _train(tmp_path, "ray", "--ray", "local", "--workers", "2")
    by_processes = _train(tmp_path, "processes", "--workers", "2")
    assert by_ray["parallel"]["ray"] == "local"
    for key, value in by_processes["weights"].items():
        torch.testing.assert_close(by_ray["weights"][key], value, rtol=0, atol=0)
    capsys.readouterr()


def test_every_validation_leaves_the_best_weights_so_far(tmp_path):
    """A run cut short leaves usable weights: after each validation the best so far are saved with a partial
    record; the finished run's record is whole."""
    from solonav.baselines.crowdnav_rl import load_value_net
    from solonav.baselines.training import Parallel, train_baseline

    out = tmp_path / "cadrl.pt"
    seen = []

    def log(message: str) -> None:
        if message.startswith("RL episode 2/"):  # the checkpoint of the validation before this one is on disk
            seen.append(json.loads(out.with_suffix(".json").read_text()))
            load_value_net(out)

    rl = RLConfig(episodes=4, train_batches=2, evaluation_interval=2, validation_cases=2)
    train_baseline("cadrl", out, il_episodes=3, il_epochs=1, rl=rl, log=log, command="x",
                   parallel=Parallel(workers=0, episodes_per_round=2))
    assert len(seen) == 1 and seen[0]["reinforcement_learning"]["partial"] is True
    assert [e["episode"] for e in seen[0]["reinforcement_learning"]["evaluations"]] == [0]
    final = json.loads(out.with_suffix(".json").read_text())
    assert "partial" not in final["reinforcement_learning"] and final["command"] == "x"
    assert [e["episode"] for e in final["reinforcement_learning"]["evaluations"]] == [0, 2, 4]


def test_snapshots_keep_every_validated_weights(tmp_path):
    """With ``snapshots`` every validation's weights are saved, each with its own evaluation in the record; the one
    of the kept episode holds exactly the kept weights."""
    from solonav.baselines.crowdnav_rl import load_value_net
    from solonav.baselines.training import Parallel, snapshot_path, snapshot_paths, train_baseline

    out = tmp_path / "cadrl.pt"
    rl = RLConfig(episodes=4, train_batches=2, evaluation_interval=2, validation_cases=2)
    train_baseline("cadrl", out, il_episodes=3, il_epochs=1, rl=rl, parallel=Parallel(workers=0, episodes_per_round=2),
                   snapshots=True)
    final = json.loads(out.with_suffix(".json").read_text())["reinforcement_learning"]
    assert snapshot_path(out, 2) == tmp_path / "cadrl_ep2.pt"
    assert snapshot_paths(out) == [(e, snapshot_path(out, e)) for e in (0, 2, 4)]  # every one, in episode order
    states = {}
    for episode in (0, 2, 4):
        record = json.loads(snapshot_path(out, episode).with_suffix(".json").read_text())
        assert record["reinforcement_learning"]["snapshot"]["episode"] == episode
        states[episode] = load_value_net(snapshot_path(out, episode)).state_dict()
    assert any(not torch.equal(states[0][k], states[4][k]) for k in states[0])  # they are the weights of the time
    kept = load_value_net(out).state_dict()
    assert all(torch.equal(kept[k], states[final["kept"]["episode"]][k]) for k in kept)


def test_snapshots_need_an_output_file_and_il_on_memory_an_il_phase(capsys):
    assert solonav_main(["baselines", "train", "cadrl", "--snapshots", "--rl-episodes", "0"]) == 2
    assert "--snapshots needs --out" in capsys.readouterr().err
    assert solonav_main(["baselines", "train", "cadrl", "--continue-from", "w.pt", "--il-on-memory"]) == 2
    assert "--il-on-memory is an IL setting" in capsys.readouterr().err


def test_il_on_memory_fits_what_the_replay_memory_keeps():
    """CrowdNav fits IL on its replay memory, which keeps only the last ``capacity`` pairs; the default fits all."""
    from solonav.baselines.training import train_baseline

    rl = RLConfig(episodes=0, capacity=50)
    _, plain, memory = train_baseline("cadrl", None, il_episodes=3, il_epochs=1, rl=rl)
    _, on_memory, _ = train_baseline("cadrl", None, il_episodes=3, il_epochs=1, rl=rl, il_on_memory=True)
    il, il_memory = plain["imitation_learning"], on_memory["imitation_learning"]
    assert il["transitions"] == il_memory["transitions"] > 50 == len(memory)
    assert (il["fit_on"], il["fit_transitions"]) == ("all transitions", il["transitions"])
    assert (il_memory["fit_on"], il_memory["fit_transitions"]) == ("replay memory", 50)
    assert il["losses"] != il_memory["losses"]
