"""Benchmark: T-MEDIRL training steps per second, against the same MEDIRL step through `imitation`'s MCE-IRL.

On a 3 x 3 (1 m) and a 31 x 31 (0.1 m) grid, with synthetic samples of realistic path lengths (3-5 and 20-40
cells), single core, median over repeats after a warm-up:

1. ours: the training step of ``solonav.irl.train.train`` (draw pairs with different SVCR, MEDIRL on the pair
   members + ranking loss, Adam), with 1 pair per step (the paper draws two demonstrations per step) and 16;
2. reference in the same run: the MEDIRL gradient step through the ``imitation`` library (1.0.1), which works on
   one tabular MDP at a time: per demonstration of the drawn pairs, its ``mce_partition_fh`` (finite-horizon soft
   value iteration with the dense S x A x S transition matrix) and ``mce_occupancy_measures``, then the step of
   ``MCEIRL._train_step`` (loss = (occupancy - demonstration counts) . reward, backward), one Adam step for the
   batch. Before timing, its occupancy measure is checked against our ``expected_svf`` and its parameter
   gradient against our ``medirl_loss`` gradient for the same reward network and sample.

Horizon alignment: our horizon T is the number of moves (T + 1 cells, every cell's reward in the return).
imitation's ``mce_partition_fh`` with horizon H sets Q[H-1] = r (the last action ignores where it leads, so it is
uniform) and ``mce_occupancy_measures`` counts D[0..H]. Its soft values with H = T + 1 are ours plus log(A), so
the policy for the first T moves is ours; its occupancy with H = T counts s_0..s_T as we do. So the reference
solves with horizon T + 1 and counts with horizon T (passing the policy on). ``MCEIRL._train_step`` itself uses
one horizon for both, which cannot match: it is timed too (horizon T, one Adam step per demonstration).

imitation is not installable next to this project's gymnasium, so it lives in its own venv (see
docs/benchmarks.md); without it the script prints our figures and how to get the comparison.

    .venv-imitation/bin/python benchmarks/bench_irl.py [--json] [--repeats N]
    .venv/bin/python benchmarks/bench_irl.py            # ours only
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # single core, set before numpy loads
    os.environ[_var] = "1"

import argparse  # noqa: E402
import copy  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from solonav.irl.config import TrainConfig  # noqa: E402
from solonav.irl.medirl import SampleBatch, medirl_loss  # noqa: E402
from solonav.irl.reward_net import RewardNet, RewardNetConfig  # noqa: E402
from solonav.irl.samples import DemoSample  # noqa: E402
from solonav.irl.train import batch_sampler, train_step  # noqa: E402
from solonav.mdp import GridMDP, expected_svf, soft_value_iteration  # noqa: E402

try:
    from imitation.algorithms import mce_irl  # noqa: E402
    from imitation.rewards.reward_nets import RewardNet as ImitationRewardNet  # noqa: E402
    from seals.base_envs import TabularModelPOMDP  # noqa: E402

    IMITATION_ERROR = None
except Exception as exc:  # noqa: BLE001 - any failure to import means "no comparison", with the reason
    mce_irl = None
    IMITATION_ERROR = f"{type(exc).__name__}: {exc}"

GRIDS = ((3, 1.0, (3, 5)), (31, 0.1, (20, 40)))  # size, resolution (m), path length range in cells
PAIRS_PER_STEP = (1, 16)
N_SAMPLES = 64
CHANNELS = 6
HOW_TO_GET_IMITATION = """\
python3 -m venv .venv-imitation
.venv-imitation/bin/pip install -c constraints.txt imitation
.venv-imitation/bin/pip install -c constraints.txt pyrvo matplotlib pillow pyyaml tqdm
.venv-imitation/bin/pip install -c constraints.txt --no-deps -e .
.venv-imitation/bin/python benchmarks/bench_irl.py"""


# ----------------------------------------------------------------------------------------------- samples

def random_path(mdp: GridMDP, start: int, length: int, rng: np.random.Generator) -> list[int]:
    """A self-avoiding 4-connected walk of ``length`` cells from ``start``, mostly forward (toward row 0)."""
    moves = ((-1, 0, 3.0), (0, -1, 1.0), (0, 1, 1.0), (1, 0, 0.2))
    for _ in range(1000):
        path = [start]
        while len(path) < length:
            r, c = mdp.rowcol(path[-1])
            options = [((r + dr) * mdp.width + c + dc, w) for dr, dc, w in moves
                       if 0 <= r + dr < mdp.height and 0 <= c + dc < mdp.width
                       and (r + dr) * mdp.width + c + dc not in path]
            if not options:
                break
            weights = np.array([w for _, w in options])
            path.append(options[rng.choice(len(options), p=weights / weights.sum())][0])
        if len(path) == length:
            return path
    raise RuntimeError(f"no self-avoiding path of {length} cells on {mdp.height} x {mdp.width}")


def toy_samples(size: int, lengths: tuple[int, int], n: int, seed: int) -> list[DemoSample]:
    """Random features; SVCR = mean 'social' feature (channel 5) along the path, so pairs differ."""
    rng = np.random.default_rng(seed)
    mdp = GridMDP(size, size)
    start = mdp.cell(size - 1, size // 2)
    out = []
    for _ in range(n):
        feats = rng.normal(size=(CHANNELS, size, size)).astype(np.float32)
        path = random_path(mdp, start, int(rng.integers(lengths[0], lengths[1] + 1)), rng)
        assert mdp.path_is_feasible(path)
        cost = float(feats[5].reshape(-1)[path].mean())
        out.append(DemoSample(feats, np.array(path, dtype=np.int64), max(0.0, cost + 1.0), 0, float(len(path)),
                              "bench", "toy", 0, len(path) - 1))
    return out


def drawn_members(draw, seed: int, step: int) -> np.ndarray:
    """The samples ``train`` draws at ``step`` (its generator seeded by (seed, step))."""
    return draw(np.random.default_rng([seed, step]))[0]


# ----------------------------------------------------------------------------------------------- ours

def our_step_fn(samples: list[DemoSample], mdp: GridMDP, net: RewardNet, config: TrainConfig):
    """The body of the training loop in ``solonav.irl.train.train`` (:func:`~solonav.irl.train.train_step`,
    without logging and checkpoints)."""
    succ = mdp.successors_torch()
    draw, _ = batch_sampler(samples, config)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    state = {"step": 0}

    def step() -> float:
        row = train_step(net, optimizer, mdp, samples, draw, state["step"], config, succ)
        state["step"] += 1
        return row["loss"]

    return step


# ----------------------------------------------------------------------------------------------- imitation

def dense_transitions(mdp: GridMDP) -> np.ndarray:
    """Our successor table as imitation's one-hot transition matrix T[s, a, s'] (float64, as seals builds them)."""
    succ = mdp.successors()
    dense = np.zeros((mdp.n_states, mdp.n_actions, mdp.n_states))
    dense[np.arange(mdp.n_states)[:, None], np.arange(mdp.n_actions)[None], succ] = 1.0
    return dense


if mce_irl is not None:
    class CellMLPRewardNet(ImitationRewardNet):
        """imitation's state-only reward-net interface around a copy of our per-cell MLP (same weights)."""

        def __init__(self, net: RewardNet, observation_space, action_space) -> None:
            super().__init__(observation_space, action_space, normalize_images=False)
            self.mlp = copy.deepcopy(net.mlp)

        def forward(self, state, action, next_state, done):
            return self.mlp(state).squeeze(-1)


@dataclass
class Demo:
    """One demonstration as imitation sees it: its own tabular POMDP (shared T), observations, state counts."""

    env_solve: object  # horizon T + 1: soft VI whose first T moves are ours
    env_count: object  # horizon T: occupancy over s_0..s_T
    obs: torch.Tensor  # [S, C] per-state features
    demo_om: np.ndarray  # [S] visitation counts of the path
    start: int
    moves: int


def imitation_demos(samples: list[DemoSample], mdp: GridMDP, dense: np.ndarray) -> list[Demo]:
    out = []
    for s in samples:
        init = np.zeros(mdp.n_states)
        init[s.path[0]] = 1.0
        obs = s.features.reshape(CHANNELS, -1).T.copy()
        moves = len(s.path) - 1

        def env(h: int, obs=obs, init=init):
            return TabularModelPOMDP(transition_matrix=dense, observation_matrix=obs,
                                     reward_matrix=np.zeros(mdp.n_states), horizon=h, initial_state_dist=init)

        out.append(Demo(env(moves + 1), env(moves), torch.from_numpy(obs),
                        np.bincount(s.path, minlength=mdp.n_states).astype(np.float64), int(s.path[0]), moves))
    return out


def imitation_gradient(net, demos: list[Demo]) -> None:
    """Accumulate the mean MEDIRL gradient over ``demos`` into ``net``'s .grad, through imitation's functions."""
    for d in demos:
        predicted_r = mce_irl.squeeze_r(net(d.obs, None, None, None))
        predicted_r_np = predicted_r.detach().cpu().numpy()
        _, _, pi = mce_irl.mce_partition_fh(d.env_solve, reward=predicted_r_np)
        _, visitations = mce_irl.mce_occupancy_measures(d.env_count, pi=pi)
        weights_th = torch.as_tensor(visitations - d.demo_om, dtype=net.dtype, device=net.device)
        (torch.dot(weights_th, predicted_r) / len(demos)).backward()


def imitation_step_fn(samples, demos: list[Demo], net, config: TrainConfig):
    """MEDIRL through imitation: the drawn pairs' members, one MDP at a time, one Adam step for the batch."""
    draw, _ = batch_sampler(samples, config)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    state = {"step": 0}

    def step() -> None:
        members = drawn_members(draw, config.seed, state["step"])
        state["step"] += 1
        optimizer.zero_grad()
        imitation_gradient(net, [demos[k] for k in members])
        optimizer.step()

    return step


def mceirl_train_step_fn(samples, demos: list[Demo], net, config: TrainConfig):
    """``MCEIRL._train_step`` unchanged (its own horizon = T, one Adam step per demonstration)."""
    draw, _ = batch_sampler(samples, config)
    algo = mce_irl.MCEIRL(demos[0].demo_om, demos[0].env_count, net, rng=np.random.default_rng(0),
                          optimizer_kwargs={"lr": config.lr, "weight_decay": config.weight_decay}, log_interval=None)
    state = {"step": 0}

    def step() -> None:
        members = drawn_members(draw, config.seed, state["step"])
        state["step"] += 1
        for k in members:
            algo.env, algo.demo_state_om = demos[k].env_count, demos[k].demo_om
            algo._train_step(demos[k].obs)

    return step


def check_alignment(mdp: GridMDP, samples, demos: list[Demo], net: RewardNet, their_net) -> dict:
    """imitation's occupancy and gradient against ours for the same rewards; returns the horizon facts found."""
    succ = mdp.successors_torch()
    worst_natural, worst_single = 0.0, 0.0
    for s, d in zip(samples[:8], demos[:8], strict=True):
        with torch.no_grad():
            r = net(torch.from_numpy(s.features)).double()
        r_np = r.reshape(-1).numpy()
        ours = expected_svf(mdp, soft_value_iteration(mdp, r, horizon=d.moves, successors=succ), d.start,
                            successors=succ)[0].numpy()
        v, _, pi = mce_irl.mce_partition_fh(d.env_solve, reward=r_np)
        _, theirs = mce_irl.mce_occupancy_measures(d.env_count, pi=pi)
        np.testing.assert_allclose(theirs, ours, rtol=1e-9, atol=1e-9, err_msg="aligned occupancy differs")
        ours_v = soft_value_iteration(mdp, r, horizon=d.moves, successors=succ).value[0].numpy()
        np.testing.assert_allclose(v[0], ours_v + np.log(mdp.n_actions), atol=1e-9, err_msg="V_0 differs")
        # imitation's own convention (one horizon for both): H = T ignores r(s_T) in the last move ...
        _, natural = mce_irl.mce_occupancy_measures(d.env_count, reward=r_np)
        worst_natural = max(worst_natural, float(np.abs(natural - ours).max()))
        # ... and H = T + 1 counts one state too many: D[0..T] is ours.
        occ, cum = mce_irl.mce_occupancy_measures(d.env_solve, reward=r_np)
        np.testing.assert_allclose(cum - occ[-1], ours, atol=1e-9)
        worst_single = max(worst_single, float(np.abs(cum - ours).max()))
    # The parameter gradient of the whole MEDIRL term for a batch, both ways.
    batch_samples = samples[:4]
    batch = SampleBatch.from_samples(batch_samples)
    loss, _ = medirl_loss(mdp, net(batch.features), batch, succ)
    ours_grad = torch.autograd.grad(loss, list(net.mlp.parameters()))
    their_net.zero_grad()
    imitation_gradient(their_net, demos[:4])
    for g_ours, p in zip(ours_grad, their_net.mlp.parameters(), strict=True):
        torch.testing.assert_close(p.grad, g_ours, rtol=1e-4, atol=1e-6)
    their_net.zero_grad()
    return {"occupancy_matches": True, "gradient_matches": True,
            "max_abs_diff_imitation_horizon_T": worst_natural, "max_abs_diff_imitation_horizon_T_plus_1": worst_single}


# ----------------------------------------------------------------------------------------------- timing

def interleaved_steps_per_s(fns: dict, rounds: int, warmup: int = 1) -> dict[str, float]:
    """Steps/s (1 / median step time) of each ``name: (step, calls per round)``, the rounds alternating between
    them so that all see the same load on a shared machine."""
    for fn, _ in fns.values():
        for _ in range(warmup):
            fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(rounds):
        for name, (fn, calls) in fns.items():
            for _ in range(calls):
                t0 = time.perf_counter()
                fn()
                times[name].append(time.perf_counter() - t0)
    return {name: 1.0 / statistics.median(t) for name, t in times.items()}


def measure_grid(size: int, res: float, lengths: tuple[int, int], repeats: int) -> dict:
    mdp = GridMDP(size, size)
    samples = toy_samples(size, lengths, N_SAMPLES, seed=size)
    base = TrainConfig()
    torch.manual_seed(0)
    net0 = RewardNet(RewardNetConfig(in_channels=CHANNELS, hidden=tuple(base.hidden)))
    row: dict = {"grid": f"{size}x{size}", "resolution_m": res, "states": mdp.n_states, "actions": mdp.n_actions,
                 "path_cells": list(lengths), "samples": len(samples), "runs": []}
    demos = None
    if mce_irl is not None:
        dense = dense_transitions(mdp)
        row["dense_transition_mb"] = dense.nbytes / 1e6
        demos = imitation_demos(samples, mdp, dense)
        space = demos[0].env_count

        def their_net():
            return CellMLPRewardNet(net0, space.observation_space, space.action_space)

        row["alignment"] = check_alignment(mdp, samples, demos, net0, their_net())
    for pairs in PAIRS_PER_STEP:
        config = TrainConfig(pairs_per_step=pairs)
        ours_calls = max(1, repeats // 4)  # our steps per round; imitation's as many at 3 x 3, else one
        their_calls = ours_calls if size <= 8 else 1
        fns = {"ours": (our_step_fn(samples, mdp, copy.deepcopy(net0), config), ours_calls),
               "ours_medirl_only": (our_step_fn(samples, mdp, copy.deepcopy(net0),
                                                TrainConfig(pairs_per_step=pairs, ranking=False)), ours_calls)}
        if demos is not None:
            fns["imitation"] = (imitation_step_fn(samples, demos, their_net(), config), their_calls)
            fns["imitation_mceirl_train_step"] = (mceirl_train_step_fn(samples, demos, their_net(), config),
                                                  their_calls)
        # A round costs one imitation step per variant: fewer rounds where that takes seconds (31 x 31, 16 pairs).
        rounds = max(3, repeats // 4 // (pairs if demos is not None and size > 8 else 1))
        rates = interleaved_steps_per_s(fns, rounds)
        run: dict = {"pairs_per_step": pairs, "rounds": rounds, "ours_calls_per_round": ours_calls}
        run.update({f"{name}_steps_per_s": rate for name, rate in rates.items()})
        if demos is not None:
            run["ratio"] = run["ours_steps_per_s"] / run["imitation_steps_per_s"]
            run["ratio_medirl_only"] = run["ours_medirl_only_steps_per_s"] / run["imitation_steps_per_s"]
        draw, _ = batch_sampler(samples, config)
        run["demos_per_step_mean"] = float(np.mean([len(drawn_members(draw, base.seed, k)) for k in range(20)]))
        row["runs"].append(run)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=40,
                        help="rounds = repeats / 4 (fewer where imitation takes seconds a step), "
                             "each with repeats / 4 of our steps (and of imitation's at 3 x 3, else one)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    report = {"imitation": None if mce_irl is not None else IMITATION_ERROR,
              "grids": [measure_grid(size, res, lengths, args.repeats) for size, res, lengths in GRIDS]}
    if mce_irl is not None:
        import imitation

        report["imitation"] = f"imitation {imitation.__version__}"
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print("T-MEDIRL training steps/s (MEDIRL on the pair members + ranking, Adam), single core, median:")
    for g in report["grids"]:
        extra = f", dense T {g['dense_transition_mb']:.1f} MB" if "dense_transition_mb" in g else ""
        print(f"  {g['grid']:>5} @ {g['resolution_m']:.1f} m (S={g['states']}, A={g['actions']}, paths "
              f"{g['path_cells'][0]}-{g['path_cells'][1]} cells{extra}):")
        for r in g["runs"]:
            line = (f"    {r['pairs_per_step']:>2} pair(s)/step (~{r['demos_per_step_mean']:.1f} demos): ours "
                    f"{r['ours_steps_per_s']:8.1f} steps/s (MEDIRL only {r['ours_medirl_only_steps_per_s']:8.1f})")
            if "ratio" in r:
                line += (f"; imitation MCE-IRL {r['imitation_steps_per_s']:7.2f} steps/s "
                         f"(MCEIRL._train_step as is {r['imitation_mceirl_train_step_steps_per_s']:.2f}) "
                         f"-> {r['ratio']:.1f}x ({r['ratio_medirl_only']:.1f}x MEDIRL only)")
            print(line)
        if "alignment" in g:
            a = g["alignment"]
            print(f"    checked: imitation's occupancy == our expected_svf and its gradient == ours (solve with "
                  f"horizon T+1, count with T); one horizon for both differs by up to "
                  f"{a['max_abs_diff_imitation_horizon_T']:.3f} (H=T) / "
                  f"{a['max_abs_diff_imitation_horizon_T_plus_1']:.3f} (H=T+1) visits")
    if mce_irl is None:
        print(f"\nno comparison: imitation is not importable here ({IMITATION_ERROR}). It needs gymnasium 0.29, "
              "so it gets its own venv; from the repository root:\n" + HOW_TO_GET_IMITATION)
    else:
        print(f"reference: {report['imitation']} (dense S x A x S transition matrix, one MDP per demonstration)")


if __name__ == "__main__":
    main()
