"""Demonstrations: demonstrators (scripted and keyboard), recording, the on-disk dataset, training samples."""

from solonav.demos.demonstrators import DEMONSTRATORS, make_demonstrator
from solonav.demos.recording import DatasetError, DemoDataset, EpisodeRecord, load_episode, record_episode, save_episode
from solonav.demos.teleop import KeyboardPolicy

__all__ = ["DEMONSTRATORS", "DatasetError", "DemoDataset", "EpisodeRecord", "KeyboardPolicy", "load_episode",
           "make_demonstrator", "record_episode", "save_episode"]
