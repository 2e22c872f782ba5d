"""CrowdNav value-network baselines: joint state, action space, networks, lookahead, IL, RL smoke, save/load."""

from __future__ import annotations

import json
import math
import shlex
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from torch import nn

from solonav.baselines.crowdnav_rl import (
    ValueNetworkPolicy,
    load_value_net,
    lookahead_reward,
    sarl_policy,
    save_value_net,
    value_network_policy,
)
from solonav.baselines.crowdnav_train import (
    ReplayMemory,
    RLConfig,
    collect_il_data,
    discounted_values,
    fit_value_net,
    il_world_config,
    step_reward,
    train_rl,
    training_scenario_options,
)
from solonav.baselines.joint_state import action_space, joint_state, rotate
from solonav.baselines.straight import StraightToGoal
from solonav.baselines.value_nets import VALUE_NETWORKS, CADRLNet, LSTMRLNet, SARLNet, make_value_net
from solonav.cli.main import main as solonav_main
from solonav.sim.crowdnav_reward import CROWDNAV_REWARD
from solonav.sim.policy import RobotPolicy
from solonav.sim.robot import ActionVW, ActionXY, RobotConfig
from solonav.sim.scenarios import make_scene
from solonav.sim.world import EpisodeInfo, Event, HumanStates, RobotState, World
from solonav.utils.validation import ConfigError

torch.set_num_threads(1)
E = math.e


def observation(position, velocity, heading, goal, humans=(), kinematics="holonomic", radius=0.3, v_pref=1.0):
    """A minimal observation: ``humans`` as (px, py, vx, vy, radius) rows."""
    h = np.array(humans, dtype=float).reshape(-1, 5)
    robot = RobotState(np.array(position, float), np.array(velocity, float), float(heading), np.array(goal, float),
                       radius, v_pref, kinematics)
    return SimpleNamespace(robot=robot, humans=HumanStates(np.arange(len(h)), h[:, :2], h[:, 2:4], h[:, 4]))


def info(kinematics="holonomic", v_pref=1.0):
    return EpisodeInfo(0.25, RobotConfig(v_pref=v_pref, kinematics=kinematics))


# --- joint state ------------------------------------------------------------------------------------------------
def test_rotate_hand_worked_state():
    # Robot at (1, 1) heading 0 moving +x at 0.5, goal (1, 5): the goal is along world +y, so the rotated frame's
    # x is world +y and its y is world -x. A human at (2, 3) moving (0, -1), radius 0.3.
    self_state = torch.tensor([[1.0, 1.0, 0.5, 0.0, 0.3, 1.0, 5.0, 1.0, 0.0]], dtype=torch.float64)
    humans = torch.tensor([[[2.0, 3.0, 0.0, -1.0, 0.3]]], dtype=torch.float64)
    holo = rotate(self_state, humans, "holonomic")[0, 0].numpy()
    expected = [4.0, 1.0, 0.0, 0.3, 0.0, -0.5, 2.0, -1.0, -1.0, 0.0, 0.3, math.sqrt(5), 0.6]
    np.testing.assert_allclose(holo, expected, atol=1e-12)
    uni = rotate(self_state, humans, "unicycle")[0, 0].numpy()
    np.testing.assert_allclose(uni, [*expected[:2], -math.pi / 2, *expected[3:]], atol=1e-12)


def test_joint_state_from_observation_repeats_robot_features():
    obs = observation((0, -4), (0, 1), math.pi / 2, (0, 4), [(1, 0, -1, 0, 0.3), (-2, -4, 0, 0, 0.4)])
    s = joint_state(obs)
    assert s.shape == (2, 13) and s.dtype == torch.float32
    np.testing.assert_allclose(s[:, :6].numpy(), [[8, 1, 0, 0.3, 1, 0]] * 2, atol=1e-6)
    # Goal along +y, so rotation is identity-by-90: a human at world offset (1, 4) is at (4, -1) in the frame.
    np.testing.assert_allclose(s[0, 6:].numpy(), [4, -1, 0, 1, 0.3, math.sqrt(17), 0.6], atol=1e-6)
    np.testing.assert_allclose(s[1, 6:].numpy(), [0, 2, 0, 0, 0.4, 2, 0.7], atol=1e-6)


def test_empty_crowd_gets_a_far_virtual_human():
    s = joint_state(observation((0, 0), (0, 0), 0, (3, 0)))
    assert s.shape == (1, 13)
    assert s[0, 6] < -50 and s[0, 11] > 50  # far behind the robot


# --- actions ----------------------------------------------------------------------------------------------------
def test_holonomic_action_space():
    space = action_space(2.0, "holonomic")
    assert len(space) == 81
    assert space.speeds[0] == 0 and space.rotations[0] == 0
    speeds = [(math.exp(i / 5) - 1) / (E - 1) * 2.0 for i in range(1, 6)]
    np.testing.assert_allclose(np.unique(space.speeds[1:]), speeds)
    np.testing.assert_allclose(np.unique(space.rotations[1:]), np.arange(16) * 2 * np.pi / 16)
    # CrowdNav's order: rotation outer, speed inner.
    np.testing.assert_allclose(space.speeds[1:6], speeds)
    assert np.all(space.rotations[1:6] == 0) and np.all(space.rotations[6:11] == space.rotations[6])
    assert space.speeds.max() == pytest.approx(2.0)
    cmd = space.command(5 * 4 + 5, 0.25)  # heading pi/2, full speed
    assert isinstance(cmd, ActionXY)
    assert cmd.vx == pytest.approx(0, abs=1e-12) and cmd.vy == pytest.approx(2.0)


def test_unicycle_action_space():
    space = action_space(1.0, "unicycle")
    assert len(space) == 81
    rotations = np.unique(space.rotations[1:])
    assert len(rotations) == 16 and rotations[0] == pytest.approx(-np.pi / 4) and rotations[-1] == pytest.approx(
        np.pi / 4)
    cmd = space.command(80, 0.25)
    assert isinstance(cmd, ActionVW)
    assert cmd.v == pytest.approx(1.0) and cmd.w == pytest.approx(np.pi / 4 / 0.25)
    assert space.command(0, 0.25) == ActionVW(0.0, 0.0)


# --- networks ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["cadrl", "lstm_rl", "sarl"])
def test_network_shapes_and_permutation_invariance(kind):
    torch.manual_seed(0)
    net = make_value_net(kind).eval()
    states = torch.randn(7, 5, 13)
    states[:, :, :6] = states[:, :1, :6]  # the robot's features are the same in every row
    out = net(states)
    assert out.shape == (7, 1)
    perm = torch.tensor([3, 0, 4, 1, 2])
    torch.testing.assert_close(net(states[:, perm]), out, atol=1e-5, rtol=1e-5)
    assert net(torch.randn(2, 1, 13)).shape == (2, 1)
    with pytest.raises(ValueError):
        net(torch.randn(2, 5, 12))


def test_network_layer_sizes_are_crowdnavs():
    def linear_sizes(module):
        return [(m.in_features, m.out_features) for m in module.modules() if isinstance(m, nn.Linear)]

    assert linear_sizes(CADRLNet()) == [(13, 150), (150, 100), (100, 100), (100, 1)]
    lstm = LSTMRLNet()
    assert lstm.lstm.hidden_size == 50 and lstm.lstm.input_size == 13
    assert linear_sizes(lstm.mlp) == [(56, 150), (150, 100), (100, 100), (100, 1)]
    sarl = SARLNet()
    assert linear_sizes(sarl.mlp1) == [(13, 150), (150, 100)] and isinstance(sarl.mlp1[-1], nn.ReLU)
    assert linear_sizes(sarl.mlp2) == [(100, 100), (100, 50)]
    assert linear_sizes(sarl.attention) == [(200, 100), (100, 100), (100, 1)]
    assert linear_sizes(sarl.mlp3) == [(56, 150), (150, 100), (100, 100), (100, 1)]


def test_cadrl_is_min_over_humans():
    net = CADRLNet().eval()
    states = torch.randn(4, 3, 13)
    pairs = torch.stack([net.mlp(states[:, i]).squeeze(1) for i in range(3)], dim=1)
    torch.testing.assert_close(net(states).squeeze(1), pairs.min(dim=1).values)


# --- lookahead --------------------------------------------------------------------------------------------------
class GoalDistanceValue(nn.Module):
    """A hand-set value function: minus the distance to the goal."""

    kind = "hand"

    def forward(self, state):
        return -state[:, 0, 0:1]


def test_lookahead_drives_full_speed_at_the_goal_holonomic():
    policy = ValueNetworkPolicy(GoalDistanceValue())
    policy.reset(info())
    cmd = policy.act(observation((0, -4), (0, 0), math.pi / 2, (0, 4)))
    assert cmd.vx == pytest.approx(0, abs=1e-9) and cmd.vy == pytest.approx(1.0)
    assert policy.last_values.shape == (81,)


def test_lookahead_unicycle_full_speed_smallest_turn():
    policy = ValueNetworkPolicy(GoalDistanceValue())
    policy.reset(info("unicycle"))
    cmd = policy.act(observation((0, -4), (0, 0), math.pi / 2, (0, 4), kinematics="unicycle"))
    assert cmd.v == pytest.approx(1.0) and abs(cmd.w * 0.25) == pytest.approx(np.pi / 60)


def test_lookahead_avoids_a_collision_ahead():
    policy = ValueNetworkPolicy(GoalDistanceValue())
    policy.reset(info())
    obs = observation((0, 0), (0, 0), math.pi / 2, (0, 4), [(0, 0.75, 0, 0, 0.3)])
    values = policy.action_values(obs)
    straight_full = 5 * 4 + 5
    assert values[straight_full] < CROWDNAV_REWARD.collision + 1e-9  # would end inside the human
    cmd = policy.act(obs)
    end = np.array([cmd.vx, cmd.vy]) * 0.25
    assert np.linalg.norm(end - [0, 0.75]) > 0.6


def test_lookahead_matches_a_per_action_reference():
    torch.manual_seed(1)
    net = SARLNet().eval()
    humans = [(1.0, 0.5, -0.5, 0.2, 0.3), (-1.5, 2.0, 0.3, -0.4, 0.3), (0.2, 0.45, 0, 0, 0.3)]
    obs = observation((0.1, -0.2), (0.3, 0.4), 0.9, (0.5, 4), humans)
    policy = ValueNetworkPolicy(net)
    policy.reset(info())
    batched = policy.action_values(obs)
    space = policy.actions
    h = torch.tensor(humans, dtype=torch.float64)
    nh = torch.cat([h[:, :2] + 0.25 * h[:, 2:4], h[:, 2:]], dim=1)
    for a in (0, 7, 33, 80):
        v, r = space.speeds[a], space.rotations[a]
        vel = torch.tensor([v * math.cos(r), v * math.sin(r)], dtype=torch.float64)
        pos = torch.tensor([0.1, -0.2], dtype=torch.float64) + 0.25 * vel
        s = torch.tensor([[pos[0], pos[1], vel[0], vel[1], 0.3, 0.5, 4.0, 1.0, 0.9]], dtype=torch.float64)
        reward = lookahead_reward(pos.unsqueeze(0), torch.tensor([[0.5, 4.0]], dtype=torch.float64), 0.3, nh[:, :2],
                                  nh[:, 4], 0.25)
        with torch.no_grad():
            value = reward + 0.9 ** 0.25 * net(rotate(s, nh.unsqueeze(0)).float()).double().squeeze(1)
        assert float(batched[a]) == pytest.approx(float(value), abs=1e-5)


def test_lookahead_reward_is_crowdnavs():
    goal = torch.tensor([[0.0, 4.0]])
    humans, radii = torch.tensor([[0.0, 0.0]]), torch.tensor([0.3])
    pos = torch.tensor([[0.0, 0.5], [0.0, 0.7], [0.0, 3.9], [0.0, 2.0]])
    reward = lookahead_reward(pos, goal, 0.3, humans, radii, 0.25)
    torch.testing.assert_close(reward, torch.tensor([-0.25, (0.1 - 0.2) * 0.5 * 0.25, 1.0, 0.0]))
    assert step_reward(Event.DISCOMFORT, 0.1, 0.25) == pytest.approx(-0.0125)
    assert step_reward(Event.TIMEOUT, 1.0, 0.25) == 0.0


# --- learning ---------------------------------------------------------------------------------------------------
def test_discounted_values_hand_worked():
    values = discounted_values([0.0, -0.1, 1.0], dt=0.25, v_pref=1.0)
    g = 0.9 ** 0.25
    np.testing.assert_allclose(values, [-0.1 * g + g * g, -0.1 + g, 1.0])


def test_il_data_and_loss_decreases():
    data = collect_il_data(3)
    assert data.states.shape[1:] == (5, 13) and len(data.states) == len(data.values) > 0
    assert sum(data.outcomes.values()) == 3
    assert float(data.values.max()) <= 1.0
    net = make_value_net("sarl")
    torch.manual_seed(0)
    losses = fit_value_net(net, data.states, data.values, epochs=6)
    assert losses[-1] < losses[0]


def test_rl_smoke(tmp_path):
    torch.manual_seed(0)
    net = make_value_net("cadrl")
    data = collect_il_data(2)
    fit_value_net(net, data.states, data.values, epochs=1)
    memory = ReplayMemory(10_000)
    memory.push(data.states, data.values)  # CrowdNav keeps the IL memory
    before = len(memory)
    rl = RLConfig(episodes=3, train_batches=2, batch_size=10, target_update_interval=1, evaluation_interval=2,
                  validation_cases=2)
    record = train_rl(net, rl, memory=memory)
    assert record["episodes"] == 3 and sum(record["outcomes"].values()) == 3
    assert len(record["losses"]) == 3 and all(np.isfinite(record["losses"]))
    assert record["memory"] == len(memory) >= before
    assert [e["episode"] for e in record["evaluations"]] == [0, 2, 3]  # before, every 2 episodes, at the end
    assert all(e["success"] + e["collision"] + e["timeout"] == pytest.approx(1.0) for e in record["evaluations"])
    assert set(record["best_state"]) == set(net.state_dict())


def test_replay_memory_is_a_ring_buffer():
    memory = ReplayMemory(5)
    states = torch.arange(7 * 2 * 13, dtype=torch.float32).reshape(7, 2, 13)
    memory.push(states[:3], torch.arange(3.0))
    assert len(memory) == 3
    memory.push(states[3:], torch.arange(3.0, 7.0))  # 7 pushed into 5 places: the two oldest are gone
    assert len(memory) == 5
    assert sorted(memory.values.tolist()) == [2.0, 3.0, 4.0, 5.0, 6.0]
    for value, state in zip(memory.values.tolist(), memory.states, strict=True):
        torch.testing.assert_close(state, states[int(value)])  # each state kept with its own target
    batch_states, batch_values = memory.sample(64, torch.Generator().manual_seed(0))
    assert batch_states.shape == (64, 2, 13) and set(batch_values.tolist()) <= {2.0, 3.0, 4.0, 5.0, 6.0}
    with pytest.raises(ValueError, match="shape"):
        memory.push(torch.zeros(1, 3, 13), torch.zeros(1))
    with pytest.raises(ValueError, match="empty"):
        ReplayMemory(3).sample(1, torch.Generator())


def test_replay_batches_without_replacement_are_distinct_and_uniform():
    """CrowdNav's shuffled DataLoader: every batch holds distinct pairs, each pair as likely as any other."""
    memory = ReplayMemory(10)
    memory.push(torch.zeros(10, 1, 13), torch.arange(10.0))
    generator = torch.Generator().manual_seed(0)
    counts = np.zeros(10)
    for _ in range(2000):
        _, values = memory.sample(8, generator, replacement=False)
        assert len(set(values.tolist())) == 8
        counts[values.long().numpy()] += 1
    assert counts == pytest.approx(np.full(10, 2000 * 8 / 10), rel=0.05)  # 1600 each; sd about 13
    with_replacement = [len(set(memory.sample(8, generator)[1].tolist())) for _ in range(200)]
    assert min(with_replacement) < 8  # the default repeats pairs
    with pytest.raises(ValueError, match="cannot draw 11 distinct pairs from a replay memory of 10"):
        memory.sample(11, generator, replacement=False)


def test_oracle_lookahead_sees_where_the_humans_go():
    """The oracle's next human positions are the simulator's; constant velocity differs when people turn."""
    world = World(il_world_config())
    net = make_value_net("sarl").eval()
    oracle = ValueNetworkPolicy(net, lookahead="oracle")
    cv = ValueNetworkPolicy(net, lookahead="cv")
    with pytest.raises(RuntimeError, match="bind_world"):
        oracle.reset(world.episode_info())
    oracle.bind_world(world)
    observation = world.reset(make_scene("circle_crossing", "test", 0))
    oracle.reset(world.episode_info())
    cv.reset(world.episode_info())
    # At rest, constant velocity predicts nobody moves; the humans do start walking.
    differs = not torch.allclose(oracle.action_values(observation), cv.action_values(observation))
    before = observation.humans.positions.copy()
    peeked = world.peek_human_velocities()
    result = world.step(oracle.act(observation))
    np.testing.assert_allclose(result.observation.humans.positions, before + peeked * world.time_step)
    assert differs
    assert oracle.name == "sarl-oracle" and cv.name == "sarl"


def test_value_policy_refuses_a_network_of_another_kind(tmp_path):
    path = save_value_net(make_value_net("cadrl"), tmp_path / "net.pt")
    with pytest.raises(ConfigError, match="cadrl network, not sarl"):
        sarl_policy(weights=path)
    with pytest.raises(ConfigError, match="lookahead"):
        ValueNetworkPolicy(make_value_net("sarl"), lookahead="psychic")


def test_value_nets_without_a_fitting_record_are_refused(tmp_path):
    path = save_value_net(make_value_net("sarl"), tmp_path / "net.pt")
    path.with_suffix(".json").write_text(json.dumps({"kind": "cadrl"}))
    with pytest.raises(ConfigError, match=r"net\.pt: the cadrl value network weights do not fit .*Missing key"):
        load_value_net(path)
    path.with_suffix(".json").write_text(json.dumps({"kind": "gpt"}))
    with pytest.raises(ConfigError, match=r"net\.pt: unknown value network 'gpt'; known: cadrl, lstm_rl, sarl"):
        load_value_net(path)
    path.with_suffix(".json").unlink()
    with pytest.raises(ConfigError, match=r"net\.json: no readable record naming the network kind of net\.pt"):
        load_value_net(path)
    assert load_value_net(path, "sarl").kind == "sarl"
    with pytest.raises(ConfigError, match=r"value network file .*none\.pt.* does not exist"):
        load_value_net(tmp_path / "none.pt", "sarl")


def test_save_load_round_trip(tmp_path):
    torch.manual_seed(0)
    states = torch.randn(3, 4, 13)
    for kind in ("cadrl", "lstm_rl", "sarl"):
        net = make_value_net(kind).eval()
        path = save_value_net(net, tmp_path / f"{kind}.pt", {"note": "test"})
        assert json.loads(path.with_suffix(".json").read_text()) == {"kind": kind, "note": "test"}
        loaded = load_value_net(path)
        assert type(loaded) is type(net)
        torch.testing.assert_close(loaded(states), net(states))
        assert isinstance(torch.load(path, weights_only=True), dict)


def test_train_command_and_policy_from_weights(tmp_path, capsys):
    out = tmp_path / "sarl.pt"
    assert train(["sarl", "--il-episodes", "2", "--il-epochs", "2", "--rl-episodes", "2", "--sequential",
                 "--evaluation-interval", "1", "--validation-cases", "2", "--out", str(out)]) == 0
    record = json.loads(out.with_suffix(".json").read_text())
    il, rl = record["imitation_learning"], record["reinforcement_learning"]
    assert record["kind"] == "sarl" and il["cases"] == [0, 2] and len(il["outcomes"]) >= 1
    assert rl["cases"] == [2, 4] and rl["lookahead"] == "oracle" and len(rl["evaluations"]) == 3
    assert rl["kept"] in rl["evaluations"] and "--rl-episodes 2" in record["command"]
    printed = capsys.readouterr().out
    assert "IL fit" in printed and "RL episode 2/2" in printed and '"kept"' in printed
    assert training_scenario_options("sarl") == {} and training_scenario_options("cadrl") == {"human_num": 1}
    policy = value_network_policy(out)
    assert isinstance(policy, RobotPolicy) and policy.name == "sarl"
    policy.reset(info())
    cmd = policy.act(observation((0, -4), (0, 0), math.pi / 2, (0, 4), [(2, 0, -1, 0, 0.3)]))
    assert isinstance(cmd, ActionXY) and math.hypot(*cmd) <= 1.0 + 1e-9


def test_continue_training_extends_the_record(tmp_path, capsys):
    first = tmp_path / "cadrl.pt"
    assert train(["cadrl", "--il-episodes", "2", "--il-epochs", "1", "--rl-episodes", "2", "--evaluation-interval", "2",
                 "--validation-cases", "1", "--sequential", "--out", str(first)]) == 0
    more = tmp_path / "more.pt"
    assert train(["cadrl", "--continue-from", str(first), "--rl-episodes", "2", "--epsilon-start", "0.1",
                 "--epsilon-decay", "1", "--evaluation-interval", "1", "--validation-cases", "1", "--sequential",
                 "--out", str(more)]) == 0
    record = json.loads(more.with_suffix(".json").read_text())
    phase = record["continued"][0]
    assert record["kind"] == "cadrl" and phase["cases"] == [4, 6]  # after IL's 0-1 and the first RL's 2-3
    assert [e["episode"] for e in phase["evaluations"]] == [0, 1, 2] and phase["kept"] in phase["evaluations"]
    first_command, more_command = record["command"].split(" && ")
    assert first_command.startswith("solonav baselines train cadrl --il-episodes 2 --il-epochs 1")
    assert more_command.startswith("solonav baselines train cadrl --il-episodes 3000")  # every option written out
    assert f"--continue-from {first}" in more_command and load_value_net(more).kind == "cadrl"
    capsys.readouterr()


def test_continuing_a_stopped_run_starts_after_its_last_validation(tmp_path, capsys):
    """Weights a run left when stopped (a partial record) continue on the cases after its last validation, the
    cases the uninterrupted run would have gone on with."""
    first = tmp_path / "cadrl.pt"
    assert train(["cadrl", "--il-episodes", "2", "--il-epochs", "1", "--rl-episodes", "2", "--evaluation-interval", "1",
                 "--validation-cases", "1", "--sequential", "--out", str(first)]) == 0
    record = json.loads(first.with_suffix(".json").read_text())
    rl = record["reinforcement_learning"]
    record["reinforcement_learning"] = {**rl, "partial": True, "cases": [2, 12],  # as if planned for 10, stopped at 2
                                        "evaluations": rl["evaluations"][:3]}
    first.with_suffix(".json").write_text(json.dumps(record))
    more = tmp_path / "more.pt"
    assert train(["cadrl", "--continue-from", str(first), "--rl-episodes", "1", "--evaluation-interval", "1",
                 "--validation-cases", "1", "--sequential", "--out", str(more)]) == 0
    assert json.loads(more.with_suffix(".json").read_text())["continued"][0]["cases"] == [4, 5]
    capsys.readouterr()


def test_visible_training_lets_the_humans_see_the_robot(tmp_path, capsys):
    """--visible: the humans see the robot in IL (whose ORCA demonstrator then keeps no safety space, CrowdNav's
    rule) and in RL; the record says so, a continuation keeps the setting and refuses another."""
    from solonav.baselines.crowdnav_train import collect_il_data, il_safety_space, il_world_config

    assert il_safety_space(il_world_config(True)) == 0.0 and il_safety_space(il_world_config(False)) == 0.15
    seen, unseen = collect_il_data(3, config=il_world_config(True)), collect_il_data(3)
    assert not torch.equal(seen.states[:50], unseen.states[:50])  # the humans make room for a robot they see
    out = tmp_path / "cadrl.pt"
    assert train(["cadrl", "--il-episodes", "2", "--il-epochs", "1", "--rl-episodes", "1", "--evaluation-interval",
                  "1", "--validation-cases", "1", "--workers", "1", "--episodes-per-round", "1", "--no-compile",
                  "--visible", "--out", str(out)]) == 0
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["robot_visible"] is True and "visible to the humans" in record["world"]
    assert record["imitation_learning"]["demonstrator"] == "orca (safety_space 0, robot visible)"
    assert record["command"].endswith(f"--visible --out {out}")
    more = tmp_path / "more.pt"
    assert train(["cadrl", "--continue-from", str(out), "--rl-episodes", "1", "--evaluation-interval", "1",
                  "--validation-cases", "1", "--sequential", "--out", str(more)]) == 0
    assert json.loads(more.with_suffix(".json").read_text())["robot_visible"] is True
    invisible = tmp_path / "invisible.pt"
    assert train(["cadrl", "--il-episodes", "2", "--il-epochs", "1", "--rl-episodes", "0", "--sequential",
                  "--out", str(invisible)]) == 0
    assert json.loads(invisible.with_suffix(".json").read_text())["robot_visible"] is False
    capsys.readouterr()
    assert train(["cadrl", "--continue-from", str(invisible), "--rl-episodes", "1", "--visible", "--sequential"]) == 2
    assert "differs from the setting" in capsys.readouterr().err


def train(argv: list[str]) -> int:
    """``solonav baselines train ARGV``: the trainer's one command line."""
    return solonav_main(["baselines", "train", *argv])


def test_the_recorded_command_reproduces_the_options():
    """The record's command line parses back to the same options (defaults written out), and runs the trainer."""
    from solonav.cli.baselines import command_line
    from solonav.cli.main import build_parser

    parser = build_parser()
    args = parser.parse_args(["baselines", "train", "lstm_rl", "--rl-episodes", "5", "--epsilon-decay", "2.5",
                              "--out", "a b/c.pt"])
    command = command_line(args.command_parser, args)
    assert command.startswith("solonav baselines train lstm_rl --il-episodes 3000 ") and "'a b/c.pt'" in command
    assert "--continue-from" not in command  # unset
    again = parser.parse_args(shlex.split(command)[1:])
    assert vars(again) == vars(args)
    assert "--epsilon-decay 4000 " in command_line(args.command_parser, parser.parse_args(["baselines", "train",
                                                                                           "sarl"]))


def test_bad_kind_or_lookahead_is_refused_by_name(capsys):
    assert train(["gpt", "--il-episodes", "1"]) == 2
    assert "unknown value network 'gpt'; known: cadrl, lstm_rl, sarl" in capsys.readouterr().err
    assert train(["sarl", "--lookahead", "psychic"]) == 2
    assert "--lookahead must be one of ['cv', 'oracle', 'env'], got 'psychic'" in capsys.readouterr().err
    assert VALUE_NETWORKS.names() == ["cadrl", "lstm_rl", "sarl"]
    assert not VALUE_NETWORKS.info("cadrl")["multiagent_training"] and VALUE_NETWORKS.info("sarl")["description"]


def test_step_lookahead_reward_is_the_simulators(kinematics="holonomic"):
    """The env lookahead's reward of every action is what World.step gives that action (CrowdNav's
    onestep_lookahead), in situations with near misses and contacts."""
    from solonav.baselines.crowdnav_rl import step_lookahead_reward
    from solonav.baselines.joint_state import full_states

    config = il_world_config()
    config = type(config)(robot=RobotConfig(visible=False, kinematics=kinematics))
    world = World(config)
    policy = ValueNetworkPolicy(make_value_net("sarl").eval(), lookahead="env")
    policy.bind_world(world)
    driver = StraightToGoal()  # walks into people whatever the network's initial weights
    checked = {CROWDNAV_REWARD.collision: 0, "discomfort": 0}
    for case in range(3):
        scene = make_scene("circle_crossing", "test", case, human_num=10)
        observation = world.reset(scene)
        policy.reset(world.episode_info())
        driver.reset(world.episode_info())
        actions = policy.actions
        history = []
        for step in range(32):
            if step % 2 == 1:  # every action's reward from a replayed copy of the world, stepped once more
                self_state, humans = full_states(observation)
                s, h = torch.as_tensor(self_state)[None], torch.as_tensor(humans)[None]
                heading = torch.as_tensor(actions.rotations) + (s[0, 8] if kinematics == "unicycle" else 0.0)
                speeds = torch.as_tensor(actions.speeds)
                vel = torch.stack([speeds * torch.cos(heading), speeds * torch.sin(heading)], dim=1)[None]
                rewards = step_lookahead_reward(s, h, vel, world.time_step)[0]
                for a in range(0, len(actions), 3):
                    trial = World(config)
                    trial.reset(scene)
                    for command in history:
                        trial.step(command)
                    result = trial.step(actions.command(a, world.time_step))
                    truth = step_reward(result.event, result.min_gap, world.time_step)
                    assert float(rewards[a]) == pytest.approx(truth, abs=1e-9), (case, step, a, result.event)
                    if truth == CROWDNAV_REWARD.collision:
                        checked[truth] += 1
                    elif truth < 0:
                        checked["discomfort"] += 1
            policy.act(observation)  # the policy's own scoring runs too (its env lookahead steps a world copy)
            command = driver.act(observation)
            history.append(command)
            result = world.step(command)
            if result.done:
                break
            observation = result.observation
    assert checked[CROWDNAV_REWARD.collision] > 0 and checked["discomfort"] > 0
    assert policy.name == "sarl-env"
