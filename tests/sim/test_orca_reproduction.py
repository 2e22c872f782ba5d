"""The proof that our world is CrowdNav's: the ORCA robot reproduces CrowdNav's published rows on the 500 tests.

CrowdNav (Chen et al. 2019, Table I) reports for ORCA on circle crossing: invisible robot, safety space 0:
success 0.43, time 10.86 s; visible robot, safety space 0.15: success 0.99, time 12.29 s.
"""

from __future__ import annotations

import functools

import pytest

from solonav.baselines import ORCARobot
from solonav.eval import EpisodeSpec, aggregate, run_episodes
from solonav.sim.robot import RobotConfig
from solonav.sim.world import WorldConfig

SPECS = [EpisodeSpec("circle_crossing", "test", i) for i in range(500)]


@pytest.mark.parametrize(("visible", "safety", "success", "nav_time"),
                         [(False, 0.0, 0.43, 10.86), (True, 0.15, 0.99, 12.29)])
def test_orca_robot_matches_crowdnav_published_rows(visible, safety, success, nav_time):
    config = WorldConfig(robot=RobotConfig(visible=visible))
    results = run_episodes(functools.partial(ORCARobot, safety), SPECS, config)
    summary = aggregate([r.metrics for r in results])
    assert summary["success_rate"] == pytest.approx(success, abs=0.01)
    assert summary["nav_time"] == pytest.approx(nav_time, abs=0.1)
    if visible:
        assert summary["collision_rate"] == 0.0


def test_results_do_not_depend_on_worker_count():
    specs = SPECS[:40]
    serial = run_episodes(functools.partial(ORCARobot, 0.0), specs, workers=1)
    parallel = run_episodes(functools.partial(ORCARobot, 0.0), specs, workers=2)
    assert [r.metrics for r in serial] == [r.metrics for r in parallel]
    assert [r.spec for r in parallel] == specs
