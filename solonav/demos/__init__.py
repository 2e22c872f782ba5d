"""Demonstrations: demonstrators (scripted and keyboard), recording, the on-disk dataset, training samples."""

from solonav.demos.recording import DatasetError, DemoDataset, EpisodeRecord, load_episode, record_episode, save_episode

__all__ = ["DatasetError", "DemoDataset", "EpisodeRecord", "load_episode", "record_episode", "save_episode"]
