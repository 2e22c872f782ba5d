"""Where the shipped value-network weights live, without importing torch (the benchmark lists them to digest)."""

from __future__ import annotations

from pathlib import Path

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "data" / "models" / "baselines"


def shipped_path(kind: str, visible: bool = False) -> Path:
    """``<kind>.pt``, trained with the robot invisible to the humans; for a robot the humans see (``visible``)
    ``<kind>_visible.pt``, trained so, where it is shipped (else the invisible-trained weights)."""
    seen = SHIPPED_DIR / f"{kind}_visible.pt"
    return seen if visible and seen.is_file() else SHIPPED_DIR / f"{kind}.pt"
