"""Demonstrations: demonstrators (scripted and keyboard) and collection (datasets live in solonav.sim.recording)."""

from solonav.demos.presets import DEMONSTRATORS, make_demonstrator
from solonav.demos.teleop import KeyboardPolicy

__all__ = ["DEMONSTRATORS", "KeyboardPolicy", "make_demonstrator"]
