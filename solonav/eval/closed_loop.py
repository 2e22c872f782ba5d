"""Closed-loop scoring of sweep trials: plan with each trial's model on validation cases (``solonav sweep
--closed-loop``). It lives in ``eval`` (it runs episodes); :func:`solonav.irl.sweep.run_sweep` takes it as a scorer."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from solonav.utils.validation import ConfigError, check_in

# The scorer's figures: the sweep's cl_* columns from the benchmark's metric names.
_CLOSED_LOOP_METRICS = {"cl_success": "success_rate", "cl_time": "nav_time", "cl_svcr": "svcr",
                        "cl_invasion": "invasion_rate", "cl_overrides": "safety_override_rate"}
# ... and from the same cases without the safety check: what the learned reward does on its own.
_UNCHECKED_METRICS = {"cl_unchecked": "success_rate"}


@dataclass(frozen=True)
class ClosedLoop:
    """Score each trial's model by planning with it: ``episodes`` validation cases of ``scenario`` (robot visible,
    as the demonstrations are recorded), in the trial's own process, with the safety check and again without it
    (``cl_unchecked``: the success rate of the learned reward alone, the criterion the shipped models were chosen
    by, docs/planning.md)."""

    episodes: int
    scenario: str = "circle_crossing"

    def __post_init__(self) -> None:
        from solonav.sim.scenarios import SCENARIOS

        if not isinstance(self.episodes, int) or self.episodes < 1:
            raise ConfigError(f"closed_loop.episodes must be a positive integer, got {self.episodes!r}")
        check_in("closed_loop.scenario", self.scenario, sorted(SCENARIOS))

    def score(self, model: str | Path) -> dict:
        import dataclasses

        from solonav.eval.metrics import aggregate
        from solonav.eval.runner import EpisodeSpec, run_episodes
        from solonav.policies import policy_factory
        from solonav.sim.world import scenario_world_config

        config = scenario_world_config(self.scenario)  # the world `solonav demos collect` records in
        config = dataclasses.replace(config, robot=dataclasses.replace(config.robot, visible=True))
        specs = [EpisodeSpec(self.scenario, "val", i) for i in range(self.episodes)]
        scores = {}
        for safety, metrics in ((True, _CLOSED_LOOP_METRICS), (False, _UNCHECKED_METRICS)):
            factory = policy_factory("solo", model=str(model), safety=safety)
            summary = aggregate([r.metrics for r in run_episodes(factory, specs, config, workers=1)])
            scores.update({key: summary[name] for key, name in metrics.items()})
        return scores
