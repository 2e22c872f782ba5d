"""The simulator's extension points: scenarios and crowd models are registries, found by name, registered
explicitly (nothing by an import's side effect), and a new one is one function or class plus one registration."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from solonav.sim.humans import HUMAN_POLICIES, CrowdState, make_human_policy
from solonav.sim.robot import ActionXY
from solonav.sim.scenarios import SCENARIOS, Scene, make_scene
from solonav.sim.world import HumanConfig, World, WorldConfig
from solonav.utils.registry import Registry
from solonav.utils.validation import ConfigError


def test_the_built_in_scenarios_and_crowd_models_are_registered_by_name():
    assert isinstance(SCENARIOS, Registry) and isinstance(HUMAN_POLICIES, Registry)
    assert list(SCENARIOS) == ["circle_crossing", "eth", "hall", "hotel", "room", "square_crossing", "univ", "zara1",
                               "zara2"]
    assert sorted(SCENARIOS) == list(SCENARIOS)  # argparse's choices=sorted(SCENARIOS)
    assert list(HUMAN_POLICIES) == ["orca", "replay", "replay_social_force", "social_force"]
    assert all(SCENARIOS.info(name)["description"] for name in SCENARIOS)
    assert all(HUMAN_POLICIES.info(name)["description"] for name in HUMAN_POLICIES)
    assert type(make_human_policy("orca")).__name__ == "ORCAHumans"
    assert make_human_policy("orca", safety_space=0.1).params.safety_space == 0.1
    with pytest.raises(ConfigError, match="unknown scenario 'moon'; known: circle_crossing, eth, hall, hotel, room"):
        make_scene("moon")
    with pytest.raises(ConfigError,
                       match="unknown human policy 'teleport'; known: orca, replay, replay_social_force, social_force"):
        make_human_policy("teleport")
    with pytest.raises(ConfigError, match=r"humans.policy must be one of \['orca', 'replay', 'replay_social_force', "
                                          r"'social_force'\], got 'teleport'"):
        HumanConfig(policy="teleport")
    with pytest.raises(ConfigError, match="unknown orca option"):
        make_human_policy("orca", speed=2.0)


def test_importing_the_scenarios_loads_neither_the_scenes_nor_a_crowd_model():
    """The room and hall are lazy entries: their module is imported when a scene is first made, not before."""
    code = ("import sys\n"
            "from solonav.sim.scenarios import SCENARIOS, make_scene\n"
            "import solonav.sim.humans\n"
            "loaded = lambda: sorted(m for m in sys.modules if m in ('solonav.sim.scenes', 'solonav.sim.orca', "
            "'solonav.sim.social_force', 'solonav.sim.world', 'pyrvo'))\n"
            "assert 'hall' in SCENARIOS and loaded() == [], loaded()\n"
            "make_scene('hall')\n"
            "assert loaded() == ['solonav.sim.scenes'], loaded()\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_new_scenario_is_one_factory_and_one_registration():
    def corridor(seed: int, human_num: int = 2) -> Scene:
        rs = np.random.RandomState(seed)
        starts = np.stack([rs.uniform(-1, 1, human_num), np.full(human_num, 3.0)], axis=1)
        return Scene("corridor", seed, np.array([0.0, -3.0]), np.array([0.0, 3.0]), np.pi / 2, starts,
                     starts * [1, -1], 0.3, 1.0)

    SCENARIOS.register("corridor", corridor, description="two people coming down a corridor")
    try:
        assert "corridor" in SCENARIOS and SCENARIOS.info("corridor")["description"].startswith("two people")
        scene = make_scene("corridor", "val", 3, human_num=3)
        assert (scene.seed, scene.n_humans) == (3, 3)
        world = World()
        world.reset(scene)
        assert not world.step(ActionXY(0.0, 1.0)).done
        with pytest.raises(ConfigError, match="already registered"):
            SCENARIOS.register("corridor", corridor)
    finally:
        SCENARIOS.unregister("corridor")
    assert "corridor" not in SCENARIOS


class StandingCrowd:
    """A crowd model in a few lines: nobody moves."""

    def __init__(self, params: object = None) -> None:
        self.resets = 0

    def reset(self, world: CrowdState) -> None:
        self.resets += 1

    def velocities(self, world: CrowdState) -> np.ndarray:
        return np.zeros_like(world.human_pos)


def test_a_new_crowd_model_is_one_class_and_one_registration():
    HUMAN_POLICIES.register("standing", StandingCrowd, description="nobody moves")
    try:
        world = World(WorldConfig(humans=HumanConfig(policy="standing")))
        assert isinstance(world.human_policy, StandingCrowd)
        scene = make_scene("circle_crossing", "test", 0)
        world.reset(scene)
        for _ in range(5):
            world.step(ActionXY(0.0, 0.0))
        assert world.human_policy.resets == 1
        np.testing.assert_array_equal(world.human_pos, scene.human_starts)
    finally:
        HUMAN_POLICIES.unregister("standing")
    with pytest.raises(ConfigError, match="humans.policy must be one of"):
        HumanConfig(policy="standing")
