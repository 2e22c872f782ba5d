"""Feature layers as plug-ins: a fifth layer is one class plus one registration, a model records its layers'
names and parameters, ``FeatureStack.from_spec`` rebuilds that stack, and any parameter difference is refused."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from solonav.features import (
    DEFAULT_LAYERS,
    LAYERS,
    FeatureInput,
    FeatureLayer,
    FeatureSpec,
    FeatureStack,
    GridPose,
    LocalGrid,
    PredictionLayer,
    PredictionLayerConfig,
    default_layers,
)
from solonav.irl.model import load_reward_model, save_reward_model
from solonav.irl.reward_net import RewardNet, RewardNetConfig
from solonav.utils.validation import ConfigError, check_positive

SHIPPED = Path(__file__).resolve().parents[2] / "solonav" / "data" / "models"
GRID3 = LocalGrid(3, 3, 1.0)
GRID5 = LocalGrid(5, 5, 0.5)


class PeopleSpeedLayer(FeatureLayer):
    """Each cell: the speed of the fastest person within ``radius`` of its centre over ``v_max``, in [0, 1]."""

    name = "people_speed"
    channels = ("people_speed",)

    def __init__(self, radius: float = 1.0, v_max: float = 2.0) -> None:
        self.radius = check_positive("people_speed.radius", radius)
        self.v_max = check_positive("people_speed.v_max", v_max)

    def config(self) -> dict:
        return {"radius": self.radius, "v_max": self.v_max}

    def compute(self, grid: LocalGrid, inputs: FeatureInput) -> np.ndarray:
        out = np.zeros(grid.n_cells)
        if len(inputs.people):
            near = np.linalg.norm(inputs.cell_centers(grid)[:, None] - inputs.people[None], axis=-1) <= self.radius
            speed = np.linalg.norm(inputs.people_velocities, axis=1)
            out = np.where(near, speed[None], 0.0).max(axis=1) / self.v_max
        return np.clip(out, 0.0, 1.0).reshape(1, *grid.shape).astype(np.float32)


@pytest.fixture
def speed_layer():
    LAYERS.register(PeopleSpeedLayer.name, PeopleSpeedLayer, description="people's speed near each cell")
    yield PeopleSpeedLayer
    LAYERS.unregister(PeopleSpeedLayer.name)


def one_person(speed: float = 1.2) -> FeatureInput:
    """The grid at the origin facing +x; one person 1 m ahead walking left at ``speed``."""
    return FeatureInput(GridPose(0.0, 0.0, 0.0), 0.0, np.array([[2.0, 0.0]]), people=np.array([[1.0, 0.0]]),
                        people_velocities=np.array([[0.0, speed]]))


def save_model(path: Path, stack: FeatureStack) -> Path:
    torch.manual_seed(0)
    save_reward_model(path, RewardNet(RewardNetConfig(in_channels=len(stack.channels))), stack.spec)
    return path


def test_the_built_in_layers_are_registered_under_their_own_names():
    assert list(LAYERS) == sorted([*DEFAULT_LAYERS, "arrival_conflict"])  # the paper's four and one of ours
    assert [layer.name for layer in default_layers()] == list(DEFAULT_LAYERS)
    for name in LAYERS:
        assert LAYERS[name].name == name and LAYERS.info(name)["description"]


def test_a_fifth_layer_is_saved_with_a_model_and_rebuilt_from_its_spec(tmp_path, speed_layer):
    stack = FeatureStack(GRID5, [*default_layers(), speed_layer(radius=0.3, v_max=1.5)])
    path = save_model(tmp_path / "five.pt", stack)
    record = json.loads(path.with_suffix(".json").read_text())
    assert record["feature_spec"]["layer_config"]["people_speed"] == {"radius": 0.3, "v_max": 1.5}
    _, loaded = load_reward_model(path, expected=stack.spec)
    rebuilt = FeatureStack.from_spec(FeatureSpec.from_dict(loaded["feature_spec"]))
    assert [layer.name for layer in rebuilt.layers] == [*DEFAULT_LAYERS, "people_speed"]
    assert rebuilt.grid == GRID5 and rebuilt.channels == stack.channels and len(rebuilt.channels) == 7
    assert isinstance(rebuilt.layers[4], PeopleSpeedLayer) and rebuilt.layers[4].config() == {"radius": 0.3,
                                                                                              "v_max": 1.5}
    phi = rebuilt.compute(one_person())
    np.testing.assert_array_equal(phi, stack.compute(one_person()))
    # The person stands on cell (2, 2), 1 m ahead of the robot's cell (4, 2); only that cell is within 0.3 m.
    expected = np.zeros((5, 5), np.float32)
    expected[2, 2] = np.float32(1.2 / 1.5)
    np.testing.assert_array_equal(phi[6], expected)


def test_the_planner_plans_with_a_five_layer_model(tmp_path, speed_layer):
    from solonav.planning.local_planner import SoloPlanner
    from solonav.sim.scenarios import make_scene
    from solonav.sim.world import World

    path = save_model(tmp_path / "five.pt", FeatureStack(GRID5, [*default_layers(), speed_layer(radius=2.0)]))
    planner = SoloPlanner.from_file(path)
    assert planner.stack.layers[4].config() == {"radius": 2.0, "v_max": 2.0} and planner.grid == GRID5
    world = World()
    obs = world.reset(make_scene("circle_crossing", "test", 0))
    planner.reset(world.episode_info())
    for _ in range(4):
        command = planner.act(obs)
        assert np.all(np.isfinite(command))
        obs = world.step(command).observation
    assert planner.last.features.shape == (7, 5, 5)
    speed = PeopleSpeedLayer(radius=2.0).compute(GRID5, planner.last.inputs)[0]
    np.testing.assert_array_equal(planner.last.features[6], speed)
    assert speed.max() > 0  # people within 2 m of some cell: the layer took part


def test_a_fifth_layer_with_other_parameters_is_refused_naming_both(tmp_path, speed_layer):
    path = save_model(tmp_path / "five.pt", FeatureStack(GRID5, [*default_layers(), speed_layer(radius=0.3)]))
    other = FeatureStack(GRID5, [*default_layers(), speed_layer(radius=0.8)])
    with pytest.raises(ConfigError, match=r"layer 'people_speed' parameter 'radius' 0\.3 vs 0\.8 \(model five\.pt"):
        load_reward_model(path, expected=other.spec)
    with pytest.raises(ConfigError, match="layers"):  # four layers where the model has five
        load_reward_model(path, expected=FeatureStack(GRID5).spec)


def test_a_model_whose_prediction_layer_has_other_parameters_is_refused_naming_both(tmp_path):
    odd = [*default_layers()]
    odd[2] = PredictionLayer(PredictionLayerConfig(gamma=0.5, clip=1.0))
    path = save_model(tmp_path / "odd.pt", FeatureStack(GRID3, odd))
    with pytest.raises(ConfigError) as refused:
        load_reward_model(path, expected=FeatureStack(GRID3).spec)
    message = str(refused.value)
    assert "layer 'predicted_trajectories' parameter 'gamma' 0.5 vs 0.9" in message
    assert "layer 'predicted_trajectories' parameter 'clip' 1.0 vs 3.0" in message
    assert "channels" not in message  # the same channels: only the parameters differ
    # Its own stack, rebuilt from its spec, has its parameters (the planner plans with these).
    _, record = load_reward_model(path)
    own = FeatureStack.from_spec(FeatureSpec.from_dict(record["feature_spec"]))
    assert own.layers[2].config() == {"gamma": 0.5, "clip": 1.0, "horizon": 4.8, "dt": 0.4}


def test_the_shipped_models_rebuild_the_default_stack():
    for name in ("solo_tdirl.json", "solo_dirl.json"):
        data = json.loads((SHIPPED / name).read_text())["feature_spec"]
        spec = FeatureSpec.from_dict(data)
        assert spec == FeatureStack(GRID3).spec and spec.to_dict() == data  # same record, same data digests
        own = FeatureStack.from_spec(spec)
        np.testing.assert_array_equal(own.compute(one_person()), FeatureStack(GRID3).compute(one_person()))


def test_a_spec_without_layer_parameters_means_each_layers_defaults():
    data = FeatureStack(GRID3).spec.to_dict()
    del data["layer_config"]
    spec = FeatureSpec.from_dict(data)
    assert all(layer.params is None for layer in spec.layers)
    FeatureStack(GRID3).spec.check_compatible(spec)
    assert [la.config() for la in FeatureStack.from_spec(spec).layers] == [la.config() for la in default_layers()]
    partial = {**data, "layer_config": {"predicted_trajectories": {"gamma": 0.5}}}
    rebuilt = FeatureStack.from_spec(FeatureSpec.from_dict(partial))
    assert rebuilt.layers[2].config() == {"gamma": 0.5, "clip": 3.0, "horizon": 4.8, "dt": 0.4}
    with pytest.raises(ConfigError, match=r"parameter 'gamma' 0\.5 vs 0\.9"):
        FeatureStack(GRID3).spec.check_compatible(FeatureSpec.from_dict(partial))


def test_bad_layer_records_are_refused_by_name():
    with pytest.raises(ConfigError, match=r"layer 'predicted_trajectories': unknown parameter\(s\) 'gama'; known: "
                                          r"clip, dt, gamma, horizon"):
        PredictionLayer.from_config({"gama": 0.5})
    with pytest.raises(ConfigError, match="prediction.gamma must be a number, got 'x'"):
        PredictionLayer.from_config({"gamma": "x"})
    with pytest.raises(ConfigError, match="social_layer.count_robot must be true or false, got 'yes'"):
        LAYERS["social_distance"].from_config({"count_robot": "yes"})
    data = FeatureStack(GRID3).spec.to_dict()
    unknown = {**data, "layers": [*data["layers"], ["people_speed", ["people_speed"]]]}
    with pytest.raises(ConfigError, match="unknown feature layer 'people_speed'; known: arrival_conflict, goal_dist"):
        FeatureStack.from_spec(FeatureSpec.from_dict(unknown))
    stray = {**data, "layer_config": {**data["layer_config"], "speed": {}}}
    with pytest.raises(ConfigError, match="layer_config must map the spec's layers"):
        FeatureSpec.from_dict(stray)
    renamed = {**data, "layers": [["goal_distance", ["goal"]], *data["layers"][1:]]}
    with pytest.raises(ConfigError, match=r"channels \['goal', .* vs \['goal_distance', "):  # the layer's own differ
        FeatureStack.from_spec(FeatureSpec.from_dict(renamed))


def test_a_layer_registered_under_another_name_is_refused(speed_layer):
    LAYERS.register("speed", speed_layer)
    try:
        spec = FeatureSpec.from_dict({**FeatureStack(GRID3).spec.to_dict(), "layers": [["speed", ["people_speed"]]],
                                      "layer_config": {}})
        with pytest.raises(ConfigError, match=r"layers \['speed'\] vs \['people_speed'\]"):
            FeatureStack.from_spec(spec)
    finally:
        LAYERS.unregister("speed")


def test_the_grid_owns_its_cell_centres():
    grid = LocalGrid(4, 3, 0.5)
    centres = grid.cell_centers_local()
    assert centres is grid.cell_centers_local() and not centres.flags.writeable
    assert LocalGrid(4, 3, 0.5).cell_centers_local() is not centres  # each grid its own, no module-level cache
    np.testing.assert_array_equal(centres[0, 0], [1.5, 0.5])
    sent = pickle.dumps(grid)  # to a worker: the geometry only, the centres rebuilt read-only there
    assert len(sent) < centres.nbytes and not pickle.loads(sent).cell_centers_local().flags.writeable


def test_importing_the_features_loads_only_light_modules():
    code = ("import json, sys, solonav.features; print(json.dumps(sorted(m for m in sys.modules if m.startswith("
            "('solonav.', 'torch', 'matplotlib', 'scipy', 'pyrvo', 'rvo2')))))")
    loaded = set(json.loads(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                                           text=True).stdout))
    sim = {m for m in loaded if m.startswith("solonav.sim")}
    assert sim <= {"solonav.sim", "solonav.sim.sensors", "solonav.sim.social", "solonav.sim.obstacles",
                   "solonav.sim.geometry"}, sim
    assert "solonav.sim.sensors" in sim  # the layers do read the sensors' helpers, lightly
    assert {m for m in loaded if not m.startswith(("solonav.features", "solonav.sim", "solonav.utils"))} == set()


def test_the_features_ahead_in_time_are_each_slices_own_and_a_new_layer_is_recomputed_per_slice(speed_layer):
    """compute_ahead: the same as computing every slice from the inputs moved ahead; the goal and obstacle layers,
    which the people's positions cannot change, once; a plug-in layer (depends_on_people by default) per slice."""
    rng = np.random.default_rng(0)
    angles = np.linspace(-np.pi, np.pi, 90, endpoint=False)
    people = [[1.5, 0.5], [0.5, 1.5], [2.0, -1.0], [-0.5, 0.0]]  # on and around the grid
    inputs = FeatureInput(GridPose(0.5, -0.2, 0.3), 0.1, np.array([[6.0, 1.0]]), scan_ranges=rng.uniform(0.5, 4, 90),
                          scan_angles=angles, scan_range_max=5.0, people=people,
                          people_velocities=rng.uniform(-1, 1, (4, 2)))
    stack = FeatureStack(GRID5, [*default_layers(), speed_layer(radius=1.0)])
    seconds = [0.0, 0.5, 1.0, 2.5]
    ahead = stack.compute_ahead(inputs, seconds)
    assert ahead.shape == (4, len(stack.channels), *GRID5.shape)
    for k, t in enumerate(seconds):
        np.testing.assert_array_equal(ahead[k], stack.compute(inputs.advanced(t)))
    assert [layer.depends_on_people for layer in stack.layers] == [False, False, True, True, True]
    assert not np.array_equal(ahead[0], ahead[-1])  # the people moved
