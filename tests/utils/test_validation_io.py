"""Config parsing and atomic writes."""

from __future__ import annotations

import dataclasses

import pytest

from solonav.sim.world import WorldConfig
from solonav.utils.io import atomic_path, atomic_write_text
from solonav.utils.validation import ConfigError, check_finite, config_from_dict


def test_config_from_dict_nested_and_unknown():
    config = config_from_dict(WorldConfig, {"time_step": 0.1, "robot": {"radius": 0.35, "visible": True}})
    assert config.time_step == 0.1 and config.robot.radius == 0.35 and config.robot.visible
    with pytest.raises(ConfigError, match="robot.radiu"):
        config_from_dict(WorldConfig, {"robot": {"radiu": 0.3}})
    with pytest.raises(ConfigError, match="robot.radius must be > 0"):
        config_from_dict(WorldConfig, {"robot": {"radius": -1}})
    assert dataclasses.asdict(config_from_dict(WorldConfig, None)) == dataclasses.asdict(WorldConfig())


def test_check_finite_names_field():
    with pytest.raises(ConfigError, match="speed must be finite, got nan"):
        check_finite("speed", float("nan"))
    with pytest.raises(ConfigError, match="speed must be a number"):
        check_finite("speed", "fast")


def test_atomic_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "sub" / "out.txt"
    atomic_write_text(target, "hello")
    assert target.read_text() == "hello"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash mid-write")
    assert target.read_text() == "hello"
    assert [p.name for p in target.parent.iterdir()] == ["out.txt"]


def test_figures_are_written_in_the_format_of_their_suffix_or_refused(tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from solonav.utils.io import picture_format, save_figure

    fig = Figure()
    FigureCanvasAgg(fig)
    fig.add_subplot().plot([0, 1], [1, 0])
    assert save_figure(fig, tmp_path / "a.png").read_bytes().startswith(b"\x89PNG")
    assert b"<svg" in save_figure(fig, tmp_path / "a.SVG").read_bytes()
    assert save_figure(fig, tmp_path / "plain").read_bytes().startswith(b"\x89PNG")  # no suffix: PNG
    assert picture_format("x.pdf") == "pdf"
    with pytest.raises(ConfigError, match=r"--out: cannot write a picture as 'txt' \('.*a\.txt'\); use a suffix of"):
        save_figure(fig, tmp_path / "a.txt", "--out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.SVG", "a.png", "plain"]


def test_a_world_config_survives_its_json_record():
    import json
    import math

    from solonav.demos.recording import _jsonable
    from solonav.sim.world import WorldConfig
    from solonav.utils.validation import config_from_dict

    config = WorldConfig()
    assert any(isinstance(v, float) and math.isinf(v)
               for v in dataclasses.asdict(config.robot).values())  # the case that needs the string form
    data = json.loads(json.dumps(_jsonable(dataclasses.asdict(config))))
    assert config_from_dict(WorldConfig, data) == config
