"""Shared test fixtures: where the shared data lives."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = SHARED / "data"
    if not path.is_dir():
        pytest.fail(f"shared data folder {path} is missing (the project expects ../shared/data beside the checkout)")
    return path


@pytest.fixture(scope="session")
def ray_local():
    """One local Ray instance for every Ray test (starting Ray costs seconds). CI sets SOLONAV_REQUIRE_RAY, so
    there a missing Ray fails instead of skipping."""
    import os

    if os.environ.get("SOLONAV_REQUIRE_RAY"):
        import ray
        import ray.tune  # noqa: F401
    else:
        ray = pytest.importorskip("ray")
        pytest.importorskip("ray.tune")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield ray
    ray.shutdown()
