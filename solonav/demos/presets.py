"""The scripted demonstrators by name: the registry :data:`DEMONSTRATORS` and its built-in presets.

A preset is one demonstrator class with default parameters (:class:`Preset`), registered with a one-line
``description`` as its info. Add a demonstrator with one class and one registration::

    DEMONSTRATORS.register("cautious", Preset("cautious", ORCADemonstrator, ORCADemoParams(safety_space=0.5)),
                           description="ORCA with a half-metre margin")
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from solonav.demos.demonstrators import Demonstrator, DemonstratorParams
from solonav.demos.orca_demonstrator import ORCADemonstrator, ORCADemoParams
from solonav.demos.reactive import ReactiveDemonstrator, ReactiveParams
from solonav.demos.social_force_demonstrator import SocialForceDemonstrator, SocialForceDemoParams
from solonav.utils.registry import Registry
from solonav.utils.validation import ConfigError


@dataclass(frozen=True)
class Preset:
    """A named demonstrator: its class and default parameters; called with a noise seed and parameter overrides."""

    name: str
    cls: type[Demonstrator]
    params: DemonstratorParams

    def __call__(self, seed: int = 0, **overrides) -> Demonstrator:
        params = self.params
        if overrides:
            known = sorted(f.name for f in dataclasses.fields(params))
            unknown = sorted(set(overrides) - set(known))
            if unknown:
                raise ConfigError(f"unknown demonstrator parameter(s) {unknown} for {self.name!r}; known: {known}")
            params = dataclasses.replace(params, **overrides)
        return self.cls(params, seed=seed, name=self.name)


PRESETS: tuple[tuple[Preset, str], ...] = (
    (Preset("careful", ORCADemonstrator, ORCADemoParams(safety_space=0.3, speed=0.8, noise_std=0.02, patience=6.0)),
     "ORCA, 0.3 m safety margin, 80% speed, a steady hand"),
    (Preset("normal", ORCADemonstrator, ORCADemoParams(safety_space=0.1, noise_std=0.05, patience=5.0)),
     "ORCA, 0.1 m safety margin, full speed"),
    (Preset("timid", ORCADemonstrator,
            ORCADemoParams(safety_space=0.35, speed=0.7, noise_std=0.03, slow_gap=1.2, stop_gap=0.4, creep=0.3,
                           hesitate_prob=0.05, hesitate_time=0.75, patience=8.0)),
     "ORCA, big margin, 70% speed, slows near people, stops for approaching ones, hesitates"),
    (Preset("hurried", ORCADemonstrator,
            ORCADemoParams(safety_space=0.01, time_horizon=0.5, time_horizon_obst=1.0, noise_std=0.05)),
     "ORCA with a 0.5 s horizon and a 1 cm margin: near-straight at full speed, cutting close"),
    (Preset("reckless", ReactiveDemonstrator, ReactiveParams(react_time=0.5, noise_std=0.03)),
     "straight at the goal at full speed, swerving only from a collision < 0.5 s away"),
    (Preset("sf_polite", SocialForceDemonstrator,
            SocialForceDemoParams(speed=0.9, relaxation_time=0.8, strength=3.0, range_b=0.7, interaction_range=5.0,
                                  anisotropy=0.4, lookahead=1.0, side_bias=0.4, noise_std=0.03, emergency_time=0.5)),
     "social force: strong long-range repulsion from people, anticipating their motion"),
    (Preset("sf_pushy", SocialForceDemonstrator,
            SocialForceDemoParams(speed=1.0, relaxation_time=0.3, strength=1.0, range_b=0.2, interaction_range=2.0,
                                  anisotropy=0.2, lookahead=0.0, side_bias=0.2, noise_std=0.03, emergency_time=0.5)),
     "social force: weak short-range repulsion, strong pull to the goal"),
    (Preset("noisy", ORCADemonstrator, ORCADemoParams(safety_space=0.15, noise_std=0.25, noise_corr=0.5)),
     "ORCA (0.15 m margin) behind a shaky joystick: strong correlated command noise"),
)
"""The built-in presets with their descriptions, in the order the docs list them and the benchmark records Table
III's demonstrations (:func:`builtin_names`)."""

DEMONSTRATORS: Registry[Preset] = Registry("demonstrator")
for _preset, _description in PRESETS:
    DEMONSTRATORS.register(_preset.name, _preset, description=_description)


def builtin_names() -> tuple[str, ...]:
    """The built-in presets' names in their listed order (not sorted: Table III records them in this order)."""
    return tuple(preset.name for preset, _ in PRESETS)


def make_demonstrator(name: str, seed: int = 0, **overrides) -> Demonstrator:
    """The demonstrator ``name`` (see :data:`DEMONSTRATORS`) with noise ``seed`` and parameter ``overrides``."""
    return DEMONSTRATORS[name](seed, **overrides)


def describe_demonstrators() -> dict[str, str]:
    """Each demonstrator's one-line description (its registration's ``description``), by name."""
    return {name: DEMONSTRATORS.info(name).get("description", "") for name in DEMONSTRATORS}
