"""A Gymnasium environment around :class:`~solonav.sim.world.World`: CrowdNav's task with fixed-size observations.

Observation (``observation="state"``), a Dict space:

- ``robot``: ``[px, py, vx, vy, heading, gx, gy, radius, v_pref]`` in the world frame (float32);
- ``humans``: ``(max_humans, 5)`` rows ``[px, py, vx, vy, radius]``, zero rows for absent people (float32). With
  at most ``max_humans`` people they appear in id order; with more, the ``max_humans`` nearest the robot,
  nearest first;
- ``humans_mask``: ``(max_humans,)`` int8, 1 where a row holds a person;
- ``scan`` (only with ``include_scan=True``): the LiDAR ranges (float32), a beam without return (+inf) or
  dropped (NaN) reading ``range_max`` so that the scan fits a Box.

``observation="lidar"`` gives ``robot`` and ``scan`` only. By default the people are the ground truth (what
CrowdNav's robot sees); ``use_tracker=True`` takes them from the simulated people tracker (range, noise, misses).

Action: a Box of two floats, ``(vx, vy)`` in ``[-v_pref, v_pref]`` for a holonomic robot (the world then caps
the speed at ``v_pref``), ``(v, w)`` for a unicycle (``w`` bounded by ``max_angular_speed``, or by a half turn
per step where the robot has no limit). A NaN or infinite action raises :class:`ConfigError`.

Reward, CrowdNav's (:class:`~solonav.sim.crowdnav_reward.RewardConfig`): +1 on success, -0.25 on collision,
``(gap - discomfort_dist) * 0.5 * dt`` on a discomfort step, 0 otherwise (timeout included).
``terminated`` on success or collision, ``truncated`` on timeout (CrowdNav's clock rule, ``time_limit - 1``).

Cases: ``reset(seed=s)`` runs case ``s`` of the split (CrowdNav's seeding: the scene of test case ``i`` has
seed 1000 + i; ``s`` is taken modulo the split's size); ``options={"index": i, "split": "val"}`` picks a case
explicitly (the split then stays for later resets). A reset without seed or index runs the case after the
previous one; the very first, unseeded, draws its case from ``self.np_random``.

Importing this module registers ``solonav/CrowdNav-v0`` (circle crossing, holonomic) and
``solonav/CrowdNavUnicycle-v0`` (circle crossing, unicycle) with Gymnasium. Gymnasium 1.x has no plugin
loading, so import it first, or name it in the id: ``gymnasium.make("solonav.sim.gym_env:solonav/CrowdNav-v0")``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from solonav.sim.crowdnav_reward import RewardConfig
from solonav.sim.robot import ActionVW, ActionXY
from solonav.sim.scenarios import SCENARIOS, SPLIT_SIZES, Scene, make_scene, split_size
from solonav.sim.world import Event, Observation, StepResult, World, WorldConfig, scenario_world_config
from solonav.utils.validation import ConfigError, check_in

OBSERVATION_MODES = ("state", "lidar")
ROBOT_FIELDS = ("px", "py", "vx", "vy", "heading", "gx", "gy", "radius", "v_pref")
HUMAN_FIELDS = ("px", "py", "vx", "vy", "radius")


class CrowdNavEnv(gymnasium.Env):
    """CrowdNav's navigation task as a Gymnasium environment (see the module docstring for the spaces)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, scenario: str = "circle_crossing", split: str = "train", world_config: WorldConfig | None = None,
                 *, max_humans: int = 5, observation: str = "state", include_scan: bool = False,
                 use_tracker: bool = False, kinematics: str | None = None, reward: RewardConfig | None = None,
                 scenario_options: dict[str, Any] | None = None, render_mode: str | None = None,
                 render_size: tuple[int, int] = (480, 480)) -> None:
        super().__init__()
        check_in("scenario", scenario, SCENARIOS)
        check_in("split", split, SPLIT_SIZES)
        split_size(split, scenario)  # refuses a split the scenario does not have (a recorded scene has no train)
        check_in("observation", observation, OBSERVATION_MODES)
        if render_mode is not None:
            check_in("render_mode", render_mode, self.metadata["render_modes"])
        if observation == "state" and (not isinstance(max_humans, int) or isinstance(max_humans, bool)
                                       or max_humans < 1):
            raise ConfigError(f"max_humans must be a positive integer, got {max_humans!r}")
        if (len(render_size) != 2 or not all(isinstance(v, int) and v >= 16 for v in render_size)):
            raise ConfigError(f"render_size must be (width, height) in pixels (>= 16 each), got {render_size!r}")
        config = world_config or scenario_world_config(scenario)  # the hall: social force, 55 s
        if kinematics is not None:
            config = dataclasses.replace(config, robot=dataclasses.replace(config.robot, kinematics=kinematics))
        self.scenario = scenario
        self.split = split
        self.scenario_options = dict(scenario_options or {})
        self.max_humans = int(max_humans)
        self.observation_mode = observation
        self.include_scan = bool(include_scan) or observation == "lidar"
        self.use_tracker = bool(use_tracker)
        self.reward_config = reward or RewardConfig()
        self.render_mode = render_mode
        self.render_size = tuple(render_size)
        self.world = World(config)
        self.config = config
        self.metadata = {**self.metadata, "render_fps": 1.0 / config.time_step}
        self.observation_space = self._make_observation_space()
        self.action_space = self._make_action_space()
        self.scene: Scene | None = None
        self.case_index: int | None = None
        self._next_index: int | None = None
        self._last: Observation | None = None
        self._figure = None
        self._drawer = None

    # --- spaces ------------------------------------------------------------------------------------
    def _make_observation_space(self) -> spaces.Dict:
        inf = np.inf
        robot_low = np.array([-inf, -inf, -inf, -inf, -np.pi, -inf, -inf, 0.0, 0.0], dtype=np.float32)
        robot_high = np.array([inf, inf, inf, inf, np.pi, inf, inf, inf, inf], dtype=np.float32)
        parts: dict[str, spaces.Space] = {"robot": spaces.Box(robot_low, robot_high, dtype=np.float32)}
        if self.observation_mode == "state":
            low = np.tile(np.array([-inf, -inf, -inf, -inf, 0.0], dtype=np.float32), (self.max_humans, 1))
            high = np.full((self.max_humans, 5), inf, dtype=np.float32)
            parts["humans"] = spaces.Box(low, high, dtype=np.float32)
            parts["humans_mask"] = spaces.MultiBinary(self.max_humans)
        if self.include_scan:
            lidar = self.config.lidar
            parts["scan"] = spaces.Box(0.0, lidar.range_max, shape=(lidar.beams,), dtype=np.float32)
        return spaces.Dict(parts)

    def _make_action_space(self) -> spaces.Box:
        robot = self.config.robot
        v = robot.v_pref
        if robot.kinematics == "holonomic":
            return spaces.Box(np.array([-v, -v], np.float32), np.array([v, v], np.float32), dtype=np.float32)
        w = robot.max_angular_speed if math.isfinite(robot.max_angular_speed) else math.pi / self.config.time_step
        v_min = -v if robot.allow_reverse else 0.0
        return spaces.Box(np.array([v_min, -w], np.float32), np.array([v, w], np.float32), dtype=np.float32)

    # --- episode control ---------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - {"index", "split"})
        if unknown:
            raise ConfigError(f"unknown reset option(s) {unknown}; known: index, split")
        if "split" in options:
            split = check_in("split", options["split"], SPLIT_SIZES)
            split_size(split, self.scenario)  # refused before anything changes
            self.split = split
        size = split_size(self.split, self.scenario)  # a recorded scene has its own (100 val, 100 test)
        if options.get("index") is not None:
            index = options["index"]
            if isinstance(index, bool) or not isinstance(index, int | np.integer) or not 0 <= index < size:
                raise ConfigError(f"reset option index must be an integer in [0, {size}) for split "
                                  f"{self.split!r}, got {index!r}")
            index = int(index)
        elif seed is not None:
            index = int(seed) % size
        elif self._next_index is not None:
            index = self._next_index % size
        else:
            index = int(self.np_random.integers(size))
        self.case_index = index
        self._next_index = (index + 1) % size
        self.scene = make_scene(self.scenario, self.split, index, **self.scenario_options)
        self._last = self.world.reset(self.scene)
        self._drawer = None  # a new scene needs a new drawing
        info = {"scenario": self.scenario, "split": self.split, "case": index, "scene_seed": int(self.scene.seed),
                "n_humans": int(self.scene.n_humans)}
        return self._observe(self._last), info

    def step(self, action):
        if self.scene is None:
            raise RuntimeError("CrowdNavEnv.step called before reset")
        try:
            values = np.asarray(action, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ConfigError(f"action must be 2 numbers ({self._action_names()}), got {action!r}") from None
        if values.shape != (2,):
            raise ConfigError(f"action must have 2 components ({self._action_names()}), got {action!r}")
        if not np.all(np.isfinite(values)):
            raise ConfigError(f"action must be finite ({self._action_names()}), got {action!r}")
        kind = ActionXY if self.config.robot.kinematics == "holonomic" else ActionVW
        result: StepResult = self.world.step(kind(float(values[0]), float(values[1])))
        self._last = result.observation
        event = result.event
        reward = self.reward_config.reward(event, result.min_gap, self.config.discomfort_dist, self.config.time_step)
        terminated = event in (Event.SUCCESS, Event.COLLISION)
        truncated = event is Event.TIMEOUT
        info = {"event": event.value, "min_gap": float(result.min_gap), "time": float(self.world.time),
                "case": self.case_index, **result.info}
        return self._observe(result.observation), reward, terminated, truncated, info

    def _action_names(self) -> str:
        return "vx, vy" if self.config.robot.kinematics == "holonomic" else "v, w"

    # --- observation -------------------------------------------------------------------------------
    def _observe(self, obs: Observation) -> dict[str, np.ndarray]:
        r = obs.robot
        heading = (r.heading + math.pi) % (2 * math.pi) - math.pi
        robot = np.array([r.position[0], r.position[1], r.velocity[0], r.velocity[1], heading, r.goal[0],
                          r.goal[1], r.radius, r.v_pref], dtype=np.float32)
        out: dict[str, np.ndarray] = {"robot": robot}
        if self.observation_mode == "state":
            if self.use_tracker:
                tracks = obs.people
                pos, vel = tracks.positions, tracks.velocities
                radii = obs.humans.radii[np.searchsorted(obs.humans.ids, tracks.ids)]
            else:
                pos, vel, radii = obs.humans.positions, obs.humans.velocities, obs.humans.radii
            order = np.arange(len(pos))
            if len(pos) > self.max_humans:
                dist = np.linalg.norm(pos - r.position, axis=1)
                order = np.argsort(dist, kind="stable")[: self.max_humans]
            humans = np.zeros((self.max_humans, 5), dtype=np.float32)
            mask = np.zeros(self.max_humans, dtype=np.int8)
            k = len(order)
            if k:
                humans[:k, 0:2] = pos[order]
                humans[:k, 2:4] = vel[order]
                humans[:k, 4] = radii[order]
                mask[:k] = 1
            out["humans"] = humans
            out["humans_mask"] = mask
        if self.include_scan:
            range_max = self.config.lidar.range_max
            ranges = np.nan_to_num(obs.scan.ranges, nan=range_max, posinf=range_max)
            out["scan"] = np.clip(ranges, 0.0, range_max).astype(np.float32)
        return out

    # --- rendering ---------------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("CrowdNavEnv.render called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self.scene is None:
            raise RuntimeError("CrowdNavEnv.render called before reset")
        from solonav.sim.render import FrameDrawer, FrameState, figure_to_array, new_figure

        if self._drawer is None:
            width, height = self.render_size
            self._figure, ax = new_figure(width, height, dpi=80)
            xmin, xmax, ymin, ymax = self.scene.bounds
            self._drawer = FrameDrawer(ax, self.scene, robot_radius=self.config.robot.radius,
                                       limits=(xmin, xmax, ymin, ymax))
        traj = self.world.trajectory()
        self._drawer.update(FrameState.from_trajectory(traj, len(traj.times) - 1))
        return figure_to_array(self._figure)

    def close(self) -> None:
        self._drawer = None
        self._figure = None
        super().close()


ENV_IDS = {
    "solonav/CrowdNav-v0": {"scenario": "circle_crossing", "kinematics": "holonomic"},
    "solonav/CrowdNavUnicycle-v0": {"scenario": "circle_crossing", "kinematics": "unicycle"},
}


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent: ids already registered are left as they are)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="solonav.sim.gym_env:CrowdNavEnv", kwargs=dict(kwargs))


register_envs()

__all__ = ["ENV_IDS", "HUMAN_FIELDS", "OBSERVATION_MODES", "ROBOT_FIELDS", "CrowdNavEnv",
           "register_envs"]
