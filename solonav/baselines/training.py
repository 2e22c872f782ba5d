"""Training runs of the value networks (CADRL, LSTM-RL, SARL): IL then RL, saved with their records.

:func:`train_baseline` (the whole of CrowdNav's training) and :func:`continue_training` (more RL from saved
weights) drive the pieces of :mod:`solonav.baselines.crowdnav_train` (IL data and fit, CrowdNav's sequential RL
loop) or, for any :class:`Parallel` other than the default, the fast trainer of
:mod:`solonav.baselines.vec_train`. ``solonav baselines train`` (:mod:`solonav.cli.baselines`) is their command line.
"""

from __future__ import annotations

import copy
import hashlib
import json
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from solonav.baselines.crowdnav_rl import load_value_net, save_value_net
from solonav.baselines.crowdnav_train import (
    ModelSelection,
    ReplayMemory,
    RLConfig,
    collect_il_data,
    fit_value_net,
    il_safety_space,
    il_world_config,
    train_rl,
    training_scenario_options,
)
from solonav.baselines.value_nets import make_value_net
from solonav.baselines.vec_train import Rollouts, RolloutSetting, make_rollouts, train_rl_together
from solonav.utils.validation import ConfigError

CROWDNAV_SCHEDULE = RLConfig()  # CrowdNav's train.config: 10000 RL episodes, epsilon 0.5 -> 0.1 over 4000


@dataclass(frozen=True)
class Parallel:
    """How the trainer runs: ``workers`` rollout processes (0: this process), or Ray actors at ``ray`` (``"local"``
    or a cluster address); ``episodes_per_round`` episodes stepped together between learning steps (CrowdNav's
    ``sample_episodes``); ``compile``: the SGD step through ``torch.compile``. ``Parallel()`` (the default) is
    CrowdNav's loop exactly, one episode at a time in this process (:func:`train_rl`); anything else runs
    :func:`solonav.baselines.vec_train.train_rl_together`."""

    workers: int = 0
    ray: str | None = None
    episodes_per_round: int = 1
    compile: bool = False

    @property
    def sequential(self) -> bool:
        return self.workers <= 1 and self.ray is None and self.episodes_per_round == 1 and not self.compile

    def record(self) -> dict:
        return {"workers": self.workers, "ray": self.ray, "episodes_per_round": self.episodes_per_round,
                "compile": self.compile}


def _rl_phase(net: nn.Module, rl: RLConfig, start: int, memory: ReplayMemory, seed: int, kind: str,
              lookahead: str, say: Callable[[str], None], parallel: Parallel, rollouts: Rollouts | None = None,
              checkpoint: Callable[[ModelSelection], None] | None = None, visible: bool = False) -> dict:
    """One RL phase of :func:`train_baseline` or :func:`continue_training`: run it, keep the best weights in
    ``net``, and return the phase's record (losses averaged per 100 episodes). ``checkpoint`` is called after
    every validation."""
    def progress(episode: int, result: dict) -> None:
        say(f"RL episode {episode}/{rl.episodes}: val success {result['success']:.2f} collision "
            f"{result['collision']:.2f} time {result['time']} ({result['seconds']:.0f} s)")

    scenario_options = training_scenario_options(kind)
    if rollouts is None:
        run = train_rl(net, rl, config=il_world_config(visible), start=start, memory=memory, seed=seed,
                       scenario_options=scenario_options, lookahead=lookahead, progress=progress,
                       checkpoint=checkpoint)
    else:
        run = train_rl_together(net, rollouts, rl, start=start, memory=memory, seed=seed,
                                episodes_per_round=parallel.episodes_per_round, compile=parallel.compile,
                                progress=progress, checkpoint=checkpoint)
    net.load_state_dict(run.pop("best_state"))
    losses = run.pop("losses")
    return {**run, "config": rl.__dict__, "lookahead": lookahead, "cases": [start, start + rl.episodes],
            "losses_every_100": [round(float(np.mean(losses[i:i + 100])), 6) for i in range(0, len(losses), 100)]}


def _open_rollouts(kind: str, lookahead: str, parallel: Parallel, visible: bool = False) -> Rollouts | None:
    """The rollout workers of a non-sequential ``parallel`` (None for CrowdNav's sequential loop)."""
    if parallel.sequential:
        return None
    setting = RolloutSetting(kind, scenario_options=tuple(training_scenario_options(kind).items()),
                             lookahead=lookahead, world=il_world_config(visible))
    return make_rollouts(setting, parallel.workers, parallel.ray)


def train_baseline(kind: str, out: str | Path | None = None, il_episodes: int = 3000, il_epochs: int = 50,
                   il_lr: float = 0.01, rl: RLConfig | None = CROWDNAV_SCHEDULE, lookahead: str = "oracle",
                   seed: int = 0, log: Callable[[str], None] | None = None, command: str | None = None,
                   parallel: Parallel = Parallel(), visible: bool = False, snapshots: bool = False,
                   il_on_memory: bool = False) -> tuple[nn.Module, dict, ReplayMemory]:
    """CrowdNav's whole training of a ``kind`` network: IL from ORCA episodes, then RL (``rl=None``: IL only).

    IL runs train cases ``0 .. il_episodes - 1``, RL the cases after them, so no case is seen twice. CADRL's cases
    have one human (CrowdNav's ``multiagent_training = False``), the others CrowdNav's five; the robot is
    holonomic and invisible to the humans (CrowdNav's ``env.config``), or with ``visible`` seen by them in IL, RL
    and validation alike, with the ORCA demonstrator's safety space 0 (CrowdNav's ``train.py``). The saved weights
    are RL's best on validation (success rate, then time, every ``rl.evaluation_interval`` episodes), the record
    says which. ``command``, the command line that ran this (``solonav baselines train ...``), is kept in the
    record. ``parallel`` says how the work is spread (:class:`Parallel`; the default is CrowdNav's loop, one
    episode at a time). ``snapshots`` also saves the weights of every validation, not only the best, as
    ``OUT_epN.pt`` (:func:`snapshot_path`), with the record of the run so far: CrowdNav keeps its last weights, not
    its best, and these let the two be held against each other. ``il_on_memory`` fits IL on what the replay
    memory holds after the IL pairs are pushed (the last ``capacity`` of them), as CrowdNav's ``train.py`` does,
    instead of on all of them (the default, the shipped weights' setting).
    """
    say = log or (lambda message: None)
    torch.manual_seed(seed)
    net = make_value_net(kind)
    options = training_scenario_options(kind)
    rollouts = _open_rollouts(kind, lookahead, parallel, visible)
    try:
        return _train_baseline(kind, net, options, rollouts, out, il_episodes, il_epochs, il_lr, rl, lookahead, seed,
                               say, command, parallel, visible, snapshots, il_on_memory)
    finally:
        if rollouts is not None:
            rollouts.close()


def _train_baseline(kind: str, net: nn.Module, options: dict, rollouts: Rollouts | None, out: str | Path | None,
                    il_episodes: int, il_epochs: int, il_lr: float, rl: RLConfig | None, lookahead: str, seed: int,
                    say: Callable[[str], None], command: str | None, parallel: Parallel, visible: bool,
                    snapshots: bool = False, il_on_memory: bool = False) -> tuple[nn.Module, dict, ReplayMemory]:
    t0 = time.perf_counter()
    world = il_world_config(visible)
    data = (collect_il_data(il_episodes, config=world, scenario_options=options) if rollouts is None
            else rollouts.collect_il(range(il_episodes)))
    collect_seconds = time.perf_counter() - t0
    say(f"IL data: {len(data.states)} transitions from {il_episodes} ORCA episodes {data.outcomes} "
        f"({collect_seconds:.0f} s)")
    capacity = rl.capacity if rl is not None else RLConfig().capacity
    memory = ReplayMemory(capacity)
    if len(data.states):
        memory.push(data.states, data.values)  # CrowdNav keeps the IL pairs in the replay memory
    fit_states, fit_values = ((memory.states[:len(memory)], memory.values[:len(memory)])
                              if il_on_memory and len(memory) else (data.states, data.values))
    t1 = time.perf_counter()
    losses = fit_value_net(net, fit_states, fit_values, epochs=il_epochs, lr=il_lr, seed=seed,
                           compile=parallel.compile)
    fit_seconds = time.perf_counter() - t1
    say(f"IL fit: {il_epochs} epochs on {len(fit_states)} transitions, MSE {losses[0]:.4f} -> {losses[-1]:.4f} "
        f"({fit_seconds:.0f} s)")
    record: dict = {
        "kind": kind, "seed": seed, "scenario": "circle_crossing", "scenario_options": options,
        "world": f"holonomic robot, {'visible' if visible else 'invisible'} to the humans, ORCA humans "
                 f"(CrowdNav env.config{', robot visible = true' if visible else ''})",
        "robot_visible": visible,
        "torch_threads": torch.get_num_threads(), "torch": torch.__version__, "parallel": parallel.record(),
        "imitation_learning": {
            "demonstrator": f"orca (safety_space {il_safety_space(world):g}, robot "
                            f"{'visible' if visible else 'invisible'})", "split": "train",
            "cases": [0, il_episodes], "epochs": il_epochs, "lr": il_lr, "transitions": len(data.states),
            "fit_on": "replay memory" if il_on_memory else "all transitions", "fit_transitions": len(fit_states),
            "outcomes": data.outcomes, "collect_seconds": round(collect_seconds, 2),
            "fit_seconds": round(fit_seconds, 2), "losses": [round(loss, 6) for loss in losses]},
    }
    if command is not None:
        record["command"] = command

    def checkpoint(selection: ModelSelection) -> None:
        """The best weights so far, saved at ``out`` with a partial record: a run cut short leaves them."""
        best = copy.deepcopy(net)
        best.load_state_dict(selection.best_state)
        partial = {"partial": True, "config": rl.__dict__, "cases": [il_episodes, il_episodes + rl.episodes],
                   "evaluations": selection.evaluations, "kept": selection.kept}
        save_value_net(best, out, {**record, "reinforcement_learning": partial})
        if snapshots:
            latest = selection.evaluations[-1]
            save_value_net(net, snapshot_path(out, latest["episode"]),
                           {**record, "reinforcement_learning": {**partial, "snapshot": latest}})

    if rl is not None and rl.episodes > 0:
        record["reinforcement_learning"] = _rl_phase(net, rl, il_episodes, memory, seed, kind, lookahead, say,
                                                     parallel, rollouts, checkpoint if out is not None else None,
                                                     visible)
    if out is not None:
        save_value_net(net, out, record)
    return net.eval(), record, memory


def snapshot_path(out: str | Path, episode: int) -> Path:
    """Where ``train_baseline(..., snapshots=True)`` saves the weights validated after ``episode`` RL episodes."""
    out = Path(out)
    return out.with_name(f"{out.stem}_ep{episode}{out.suffix}")


def snapshot_paths(out: str | Path) -> list[tuple[int, Path]]:
    """The snapshots saved beside ``out`` (:func:`snapshot_path`), as (RL episode, path) in episode order."""
    out = Path(out)
    name = re.compile(rf"{re.escape(out.stem)}_ep(\d+){re.escape(out.suffix)}")
    return sorted((int(m.group(1)), path) for path in out.parent.glob(f"{out.stem}_ep*{out.suffix}")
                  if (m := name.fullmatch(path.name)))


def cases_used_until(phase: dict) -> int:
    """The first training case after those an RL phase ran: its planned end, or for a run cut short (a partial
    record) the case after its last validation, so a continuation picks up where the stopped run was."""
    if phase.get("partial"):
        return int(phase["cases"][0]) + max(int(e["episode"]) for e in phase["evaluations"])
    return int(phase["cases"][1])


def continue_training(weights: str | Path, out: str | Path | None, rl: RLConfig, lookahead: str = "oracle",
                      seed: int = 0, log: Callable[[str], None] | None = None, command: str | None = None,
                      parallel: Parallel = Parallel(), visible: bool | None = None) -> tuple[nn.Module, dict]:
    """More RL from saved weights, on the training cases after those the earlier phases used (for weights a
    stopped run left, the cases after its last validation).

    The replay memory starts empty (the earlier run's is not saved); the robot is visible to the humans or not as
    in the earlier run (its record's ``robot_visible``; a ``visible`` given that differs is refused); the first
    validation scores the starting weights, so the kept weights are never worse on validation than those given.
    The record is the earlier one with this phase appended under ``continued``, and ``command`` (this run's command
    line) appended to its ``command`` after `` && ``.
    """
    say = log or (lambda message: None)
    weights = Path(weights)
    record = json.loads(weights.with_suffix(".json").read_text())
    kind = record["kind"]
    trained_visible = bool(record.get("robot_visible", False))
    if visible is not None and visible != trained_visible:
        raise ConfigError(f"visible={visible} differs from the setting {weights} were trained in "
                          f"(robot_visible={trained_visible}); continue them in their own setting")
    visible = trained_visible
    phases = [phase for phase in (record.get("reinforcement_learning"), *record.get("continued", [])) if phase]
    start = cases_used_until(phases[-1]) if phases else int(record["imitation_learning"]["cases"][1])
    torch.manual_seed(seed)
    net = load_value_net(weights, kind)
    rollouts = _open_rollouts(kind, lookahead, parallel, visible)
    try:
        phase = _rl_phase(net, rl, start, ReplayMemory(rl.capacity), seed, kind, lookahead, say, parallel, rollouts,
                          visible=visible)
    finally:
        if rollouts is not None:
            rollouts.close()
    phase["from_sha256"] = hashlib.sha256(weights.read_bytes()).hexdigest()
    record.setdefault("continued", []).append(phase)
    if command is not None:
        record["command"] = f"{record['command']} && {command}" if record.get("command") else command
    if out is not None:
        save_value_net(net, out, {k: v for k, v in record.items() if k != "kind"})
    return net.eval(), record
