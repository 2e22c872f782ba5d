"""The robot-policy protocol: the simulator knows nothing of planners, only ``act(observation) -> command``."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from solonav.sim.robot import Command
from solonav.sim.world import EpisodeInfo, Observation


@runtime_checkable
class RobotPolicy(Protocol):
    """Anything that turns an observation into a command; ``reset`` is called once per episode."""

    name: str

    def reset(self, info: EpisodeInfo) -> None: ...

    def act(self, observation: Observation) -> Command: ...
