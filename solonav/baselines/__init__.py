"""Reference robot policies: ORCA (CrowdNav's), straight-to-goal; later SARL, CADRL, LSTM-RL."""

from solonav.baselines.orca import ORCARobot
from solonav.baselines.straight import StraightToGoal

__all__ = ["ORCARobot", "StraightToGoal"]
