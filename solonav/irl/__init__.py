"""All learning of rewards: the per-cell reward network, MEDIRL and T-MEDIRL losses, training samples, pairs,
training, model files, ranking evaluation and sweeps (docs/irl.md).

- ``samples``: :class:`PathSample` (features, cell path, label) and :class:`DemoSample`, cut from recorded episodes;
- ``medirl``: the MEDIRL and ranking losses; ``pairs``: pairs of different labels without listing them;
- ``config``, ``train``, ``checkpoint``: :class:`TrainConfig` and the training loop; ``fit``: training from a
  dataset, and :func:`fit_reward`, the generic entry point for any [N, C, H, W] feature maps with paths;
- ``model``: :func:`save_reward_model` / :func:`load_reward_model` (what a planner needs);
- ``ranking``: how a reward ranks held-out demonstrations; ``sweep``: hyperparameter sweeps; ``svcr``: the label.

Names are imported on first use, so ``import solonav.irl.svcr`` loads neither torch nor the trainer.
"""

from __future__ import annotations

from solonav.utils.lazy import lazy_exports

_EXPORTS = {
    "RewardNet": "reward_net", "RewardNetConfig": "reward_net",
    "PathSample": "samples", "DemoSample": "samples", "load_samples": "samples", "segment_episode": "samples",
    "SampleBatch": "medirl", "medirl_loss": "medirl", "ranking_loss": "medirl",
    "PairIndex": "pairs", "concordant_pairs": "pairs", "ranking_pair_index": "pairs",
    "TrainConfig": "config", "TrainResult": "train", "train": "train", "evaluate": "train",
    "fit_reward": "fit", "train_on_dataset": "fit",
    "save_reward_model": "model", "load_reward_model": "model", "data_digest": "model",
    "SVCRConfig": "svcr",
}

__getattr__, __dir__, __all__ = lazy_exports(globals(), {name: f"solonav.irl.{module}"
                                                         for name, module in _EXPORTS.items()})
