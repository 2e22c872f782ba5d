"""Inverse RL: the per-cell reward network (MEDIRL and T-MEDIRL training land with the IRL issue)."""

from solonav.irl.reward_net import RewardNet, RewardNetConfig

__all__ = ["RewardNet", "RewardNetConfig"]
