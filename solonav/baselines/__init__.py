"""Reference robot policies: ORCA (CrowdNav's), straight-to-goal, the social-force robot, and CrowdNav's
value-network policies (CADRL, LSTM-RL, SARL: :mod:`solonav.baselines.crowdnav_rl`, networks in
:mod:`~solonav.baselines.value_nets`, training in :mod:`~solonav.baselines.crowdnav_train`; imported on demand
since they need torch)."""

from solonav.baselines.orca import ORCARobot
from solonav.baselines.straight import StraightToGoal

__all__ = ["ORCARobot", "StraightToGoal"]
