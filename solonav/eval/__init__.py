"""Episodes, metrics and benchmark runners."""

from solonav.eval.metrics import EpisodeMetrics, aggregate, episode_metrics, invasion_count
from solonav.eval.runner import EpisodeResult, EpisodeSpec, run_episode, run_episodes

__all__ = [
    "EpisodeMetrics",
    "EpisodeResult",
    "EpisodeSpec",
    "aggregate",
    "episode_metrics",
    "invasion_count",
    "run_episode",
    "run_episodes",
]
