"""Reference robot policies: ORCA (CrowdNav's), straight-to-goal, and CrowdNav's value-network policies
(CADRL, LSTM-RL, SARL in :mod:`solonav.baselines.crowdnav_rl`, imported on demand since they need torch)."""

from solonav.baselines.orca import ORCARobot
from solonav.baselines.straight import StraightToGoal

__all__ = ["ORCARobot", "StraightToGoal"]
