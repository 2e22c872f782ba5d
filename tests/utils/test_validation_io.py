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

    from solonav.sim.recording import _jsonable
    from solonav.sim.world import WorldConfig
    from solonav.utils.validation import config_from_dict

    config = WorldConfig()
    assert any(isinstance(v, float) and math.isinf(v)
               for v in dataclasses.asdict(config.robot).values())  # the case that needs the string form
    data = json.loads(json.dumps(_jsonable(dataclasses.asdict(config))))
    assert config_from_dict(WorldConfig, data) == config


@pytest.mark.parametrize(("text", "field", "expected"), [
    ("time_step: 25e-2", "time_step", 0.25),  # PyYAML (YAML 1.1) reads a number without a dot as a string
    ("discomfort_dist: 5e-1", "discomfort_dist", 0.5),
    ("time_step: .5", "time_step", 0.5),
    ("time_step: '0.1'", "time_step", 0.1),
    ("time_limit: 30", "time_limit", 30.0),
    ("time_limit: '1_000'", "time_limit", 1000.0),
    ("time_limit: 0x20", "time_limit", 32.0),
])
def test_config_from_dict_takes_numbers_in_every_yaml_spelling(text, field, expected):
    import yaml

    config = config_from_dict(WorldConfig, yaml.safe_load(text))
    value = getattr(config, field)
    assert type(value) is float and value == expected


def test_config_from_dict_converts_nested_numbers_by_field_type():
    import yaml

    data = yaml.safe_load("robot: {radius: 35e-2, max_angular_speed: 'inf'}\n"
                          "humans: {orca: {max_neighbors: 1e1, time_horizon: 4e0}}\nlidar: {beams: '0x10'}")
    config = config_from_dict(WorldConfig, data)
    assert type(config.robot.radius) is float and config.robot.radius == 0.35
    assert config.robot.max_angular_speed == float("inf")
    assert type(config.humans.orca.max_neighbors) is int and config.humans.orca.max_neighbors == 10
    assert config.humans.orca.time_horizon == 4.0
    assert type(config.lidar.beams) is int and config.lidar.beams == 16
    assert config_from_dict(WorldConfig, {"robot": None}) == WorldConfig()  # an empty section: its defaults


@pytest.mark.parametrize(("data", "message"), [
    ({"time_step": "abc"}, "time_step must be a number, got 'abc'"),
    ({"time_step": True}, "time_step must be a number, got True"),
    ({"time_step": float("nan")}, "time_step must be a number, got nan"),
    ({"time_step": [0.25]}, r"time_step must be a number, got \[0.25\]"),
    ({"lidar": {"beams": 10.5}}, "lidar.beams must be an integer, got 10.5"),
    ({"lidar": {"beams": "many"}}, "lidar.beams must be an integer, got 'many'"),
    ({"robot": 5}, "robot must be a mapping of RobotConfig fields, got 5"),
    ({"humans": [1, 2]}, r"humans must be a mapping of HumanConfig fields, got \[1, 2\]"),
    ({"humans": {"orca": "fast"}}, "humans.orca must be a mapping of ORCAParams fields, got 'fast'"),
    ({"robot": {"visible": "yes please"}}, "robot.visible must be true or false"),
    ({"robot": {"kinematics": 3}}, "robot.kinematics must be a string, got 3"),
    ({"humans": {"orca": {"max_neighbors": 0}}}, "orca.max_neighbors must be a positive integer, got 0"),
    ({1: 2}, "unknown field"),
])
def test_config_from_dict_refuses_wrong_kinds_by_name(data, message):
    with pytest.raises(ConfigError, match=message):
        config_from_dict(WorldConfig, data)


def test_a_learning_rate_above_one_is_refused_by_name():
    from solonav.irl.config import TrainConfig
    from solonav.predict.train import TrainConfig as PredictTrainConfig
    from solonav.utils.validation import check_learning_rate

    assert check_learning_rate("lr", "1e-3") == 1e-3 and check_learning_rate("lr", 1) == 1.0
    for config in (TrainConfig, PredictTrainConfig):
        with pytest.raises(ConfigError, match=r"train.lr must be at most 1 \(Adam .*\), got 1000000.0"):
            config(lr=1e6)
        with pytest.raises(ConfigError, match="train.lr must be > 0"):
            config(lr=0.0)


def test_write_checks_refuse_unwritable_paths_and_leave_nothing(tmp_path):
    from solonav.utils.io import check_writable

    (tmp_path / "file").write_text("")
    assert check_writable(tmp_path / "new" / "deeper" / "x.png") == tmp_path / "new" / "deeper" / "x.png"
    with pytest.raises(ConfigError, match=r"--out: cannot write '.*file/x.png': '.*file' is not a folder"):
        check_writable(tmp_path / "file" / "x.png", "--out")
    with pytest.raises(ConfigError, match="--out: '.*' is a folder, not a file"):
        check_writable(tmp_path, "--out")
    assert [p.name for p in tmp_path.iterdir()] == ["file"]
