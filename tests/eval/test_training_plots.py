"""Training curves drawn from value-network records."""

from __future__ import annotations

import pytest

from solonav.eval.training_plots import load_records, training_curves, validation_curve
from solonav.utils.validation import ConfigError


def _evaluation(episode: int, success: float) -> dict:
    return {"episode": episode, "success": success, "collision": 1 - success, "timeout": 0.0, "time": 10.0}


def record() -> dict:
    kept = _evaluation(4, 0.9)
    again = _evaluation(0, 0.9)
    later = _evaluation(2, 0.95)
    return {"reinforcement_learning": {"episodes": 4, "cases": [10, 14],
                                       "evaluations": [_evaluation(0, 0.1), _evaluation(2, 0.5), kept], "kept": kept},
            "continued": [{"episodes": 2, "cases": [14, 16], "evaluations": [again, later], "kept": later}]}


def test_validation_curve_counts_episodes_across_phases():
    points = validation_curve(record())
    assert [p["episode"] for p in points] == [0, 2, 4, 6]  # the continued phase's re-validation is not repeated
    assert [p["kept"] for p in points] == [False, False, True, True]


def test_a_stopped_run_continued_is_drawn_where_it_stopped():
    """A run planned for 10 episodes, stopped after its validation at 4, then continued: the continuation's
    episodes follow episode 4 (its training cases), not the 10 planned."""
    stopped = record()
    stopped["reinforcement_learning"].update(episodes=10, cases=[10, 20], partial=True)
    stopped["continued"][0]["cases"] = [14, 16]
    assert [p["episode"] for p in validation_curve(stopped)] == [0, 2, 4, 6]


def test_training_curves_writes_a_png(tmp_path):
    path = training_curves({"a": record(), "b": record()}, tmp_path / "curves.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ConfigError, match="at least one"):
        training_curves({}, tmp_path / "none.png")
    with pytest.raises(ConfigError, match="no reinforcement_learning"):
        validation_curve({})
    with pytest.raises(ConfigError, match="missing.json"):
        load_records({"x": tmp_path / "missing.pt"})
