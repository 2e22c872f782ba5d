"""Loading saved torch weights without executing code, and refusing bad ones with a message naming the file.

Every model file of the project (reward models, trajectory predictors, the baselines' value networks, training
checkpoints) comes through here, so a missing, foreign, truncated or mismatched file, and weights that hold NaN
or infinite values, all get the same kind of :class:`~solonav.utils.validation.ConfigError` instead of a torch
traceback or a planner that silently computes NaN.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from solonav.utils.validation import ConfigError


def load_weights_file(path: str | Path, what: str = "model") -> Any:
    """``torch.load(path, weights_only=True)`` on the CPU; a missing or unreadable file raises ConfigError."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} file {str(path)!r} does not exist")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure is a bad file, whatever torch raises
        raise ConfigError(f"{path}: not a readable {what} file ({type(exc).__name__}: {exc})") from None


def load_state_into(module: Any, state_dict: Any, path: str | Path, what: str = "model") -> None:
    """``module.load_state_dict(state_dict, strict=True)``, refusing weights that do not fit the module (missing,
    unexpected or differently shaped tensors) or that hold NaN or infinite values, with a ConfigError naming
    ``path`` and the tensor."""
    import torch

    if not isinstance(state_dict, dict):
        raise ConfigError(f"{path}: the {what} weights are a {type(state_dict).__name__}, not a state dict")
    for name, tensor in state_dict.items():
        if torch.is_tensor(tensor) and tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise ConfigError(f"{path}: the {what} weight {name!r} holds NaN or infinite values")
    try:
        module.load_state_dict(state_dict, strict=True)
    except (RuntimeError, KeyError, TypeError, ValueError) as exc:
        lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
        raise ConfigError(f"{path}: the {what} weights do not fit the network their record describes: "
                          + " ".join(lines[:4])) from None
