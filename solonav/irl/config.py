"""The training configuration of a reward model (validated; recorded in every model file and checkpoint)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from solonav.irl.medirl import PAIRINGS, RANKING_GRADIENTS
from solonav.utils.validation import ConfigError, check_in, check_learning_rate, check_positive


@dataclass(frozen=True)
class TrainConfig:
    """T-MEDIRL (``ranking``) or plain MEDIRL (SoLo DIRL) training settings.

    Every step draws ``pairs_per_step`` pairs of samples with different labels. Plain MEDIRL on samples without
    labels (or all of one label) draws ``samples_per_step`` samples instead (default ``2 * pairs_per_step``).
    """

    steps: int = 1500
    pairs_per_step: int = 16
    lr: float = 3e-3
    weight_decay: float = 1e-4
    ranking: bool = True
    ranking_weight: float = 100.0
    return_gamma: float = 0.95
    hidden: tuple[int, ...] = (32, 32)
    context: bool = False
    scene_bias: bool = False
    pairing: str = "all"  # which training pairs to rank: all, case (same case) or start (first segments of one case)
    ranking_gradient: str = "autograd"  # see RANKING_GRADIENTS
    seed: int = 0
    eval_every: int = 100
    checkpoint_every: int = 250
    samples_per_step: int | None = None  # unlabelled MEDIRL only; None: 2 * pairs_per_step
    space_time: bool = False  # timed samples on the time-expanded grid (solonav.irl.timed), for the space-time planner

    def __post_init__(self) -> None:
        for name in ("steps", "pairs_per_step", "eval_every", "checkpoint_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ConfigError(f"train.{name} must be a positive integer, got {value!r}")
        if self.samples_per_step is not None and (not isinstance(self.samples_per_step, int)
                                                  or self.samples_per_step < 1):
            raise ConfigError(f"train.samples_per_step must be a positive integer, got {self.samples_per_step!r}")
        check_learning_rate("train.lr", self.lr)
        check_positive("train.weight_decay", self.weight_decay, allow_zero=True)
        check_positive("train.ranking_weight", self.ranking_weight, allow_zero=True)
        check_in("train.ranking_gradient", self.ranking_gradient, RANKING_GRADIENTS)
        if self.pairing not in PAIRINGS:
            raise ConfigError(f"train.pairing must be one of {list(PAIRINGS)}, got {self.pairing!r}")
        if self.space_time and self.ranking_gradient != "autograd":
            raise ConfigError(f"train.ranking_gradient={self.ranking_gradient!r} is the authors' time-free update; "
                              "train.space_time takes 'autograd' only")
        if not 0 < self.return_gamma <= 1:
            raise ConfigError(f"train.return_gamma must be in (0, 1], got {self.return_gamma!r}")

    @property
    def uniform_batch(self) -> int:
        """Samples per step when there are no pairs to draw (unlabelled MEDIRL)."""
        return self.samples_per_step or 2 * self.pairs_per_step

    def to_dict(self) -> dict:
        """The settings as recorded (``samples_per_step`` and ``space_time`` only when set, so earlier records stay as
        they were)."""
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        if self.samples_per_step is None:
            del d["samples_per_step"]
        if not self.space_time:
            del d["space_time"]
        return d
