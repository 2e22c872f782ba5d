"""The SoLo local planner: features -> learned reward -> grid MDP -> cell path -> local target -> PID.

Every control step it places the local grid at the robot (facing the next waypoint, or the robot's heading),
computes the feature layers from the robot's LiDAR scan, people tracks and local waypoints, evaluates the
reward network on every cell, solves the grid MDP by the configured objective (the cheapest path to the grid's
exit by default; through the predicted scene in time with ``objective="space_time"``; docs/planning.md), and steers
toward a point on the path with the PID controller; the safety check has the last word.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from solonav.features import FeatureInput, FeatureStack, SocialDistanceLayer, inputs_from_observation
from solonav.features.stack import FeatureSpec
from solonav.irl.model import load_reward_model
from solonav.irl.reward_net import NumpyRewardFunction, RewardNet
from solonav.mdp.planning import GridPlan, plan_in_space_time, plan_on_grid, plan_to_exit
from solonav.planning.controller import Controller, ControllerConfig
from solonav.planning.safety import SafetyConfig, safe_command
from solonav.sim.world import EpisodeInfo, Observation
from solonav.utils.validation import ConfigError, check_in, check_positive

MODELS = Path(__file__).resolve().parents[1] / "data" / "models"
DEFAULT_MODELS = {"solo": MODELS / "solo_tdirl.pt", "solo-dirl": MODELS / "solo_dirl.pt"}


OBJECTIVES = ("exit", "horizon", "space_time")


@dataclass(frozen=True)
class LocalPlannerConfig:
    frame: str = "waypoint"  # the grid faces the next waypoint ("waypoint") or the robot's heading ("heading")
    lookahead: float = 2.0  # m: the local target is the path cell this far ahead (in whole cells), or its end
    goal_tolerance: float | None = None  # within this of the goal, steer at the goal itself (default: one cell)
    objective: str = "exit"  # "exit": cheapest path to the grid's far edge (or the goal's cell); "horizon": old;
    # "space_time": the exit objective through the scene as predicted ahead, one slice per cell's travel time
    step_cost: float = 0.5  # "exit"/"space_time": each step's cost, in reward standard deviations (docs/planning.md)
    time_horizon: float = 4.0  # s: "space_time" plans this far ahead in time (slices of one cell at v_pref each)
    diagonals: bool = False  # "exit"/"space_time": diagonal moves too (a space-time model learned with them)
    use_tracker: bool = True
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)

    def __post_init__(self) -> None:
        check_in("planner.frame", self.frame, ("waypoint", "heading"))
        check_in("planner.objective", self.objective, OBJECTIVES)
        check_positive("planner.step_cost", self.step_cost)
        check_positive("planner.time_horizon", self.time_horizon)
        check_positive("planner.lookahead", self.lookahead)


class TrackPredictor:
    """Keeps the people's track histories and predicts their paths with a trained predictor (solonav.predict).

    ``predict_tracks(time, tracks)`` returns (N, T, 2) world points in the order of ``tracks.ids``, what the
    predicted-trajectory layer takes; without it the layer uses constant velocity.

    ``threads`` (default 1): torch's intra-op threads while the predictor runs (restored afterwards). One scene of
    a few people is far too small to gain from more, and in parallel evaluation workers (one process per core)
    torch's default of one thread per core oversubscribes the CPUs: 2 workers on 2 cores took ~30 ms per step
    instead of ~2.5 ms. None leaves torch's setting alone.
    """

    def __init__(self, predictor=None, threads: int | None = 1) -> None:
        from solonav.predict import TrackHistory, default_predictor

        self.predictor = predictor if predictor is not None else default_predictor()
        self.history = TrackHistory.for_predictor(self.predictor)
        self.threads = threads

    def reset(self) -> None:
        self.history.reset()

    def predict_tracks(self, time: float, tracks) -> np.ndarray:
        self.history.update(time, tracks)
        if self.threads is None:
            return self.history.predict(self.predictor).points_for(tracks.ids)
        import torch

        before = torch.get_num_threads()
        if before != self.threads:
            torch.set_num_threads(self.threads)
        try:
            return self.history.predict(self.predictor).points_for(tracks.ids)
        finally:
            if before != self.threads:
                torch.set_num_threads(before)


@dataclass
class PlanStep:
    """What one planning cycle decided (kept for plots and diagnostics)."""

    features: np.ndarray
    reward: np.ndarray
    plan: GridPlan
    target: np.ndarray
    yaw: float
    safety: str
    inputs: FeatureInput | None = None


class SoloPlanner:
    """A robot policy (``act(observation) -> command``) driven by a learned reward on the local grid."""

    def __init__(self, net: RewardNet | None, spec: FeatureSpec, config: LocalPlannerConfig | None = None,
                 name: str = "solo", predictor=None, reward_fn=None) -> None:
        """``net``: the learned reward; or ``reward_fn`` (features (C, H, W) -> reward (H, W)) with ``net`` None."""
        self.name = name
        self.config = config or LocalPlannerConfig()
        if (net is None) == (reward_fn is None):
            raise ConfigError(f"the {name} planner needs exactly one of a reward network and a reward function")
        if net is not None and net.config.in_channels != len(spec.channels):
            raise ConfigError(f"the {name} model's reward network takes {net.config.in_channels} channels but its "
                              f"feature spec has {len(spec.channels)}: {list(spec.channels)}")
        if self.config.objective == "space_time" and predictor is not None:
            raise ConfigError(f"the {name} planner's objective 'space_time' moves people ahead at constant velocity; "
                              "it cannot take a learned trajectory predictor (learned_prediction) yet")
        self.stack = FeatureStack.from_spec(spec)  # the model's own layers and parameters, by name
        self.grid = self.stack.grid
        self.lookahead_cells = max(1, round(self.config.lookahead / self.grid.resolution))  # 2 at 1 m, 20 at 0.1 m
        self.reward_fn = NumpyRewardFunction(net) if net is not None else reward_fn
        self.controller = Controller(self.config.controller)
        self.predictor = predictor
        self.waypoints: np.ndarray | None = None
        self.info: EpisodeInfo | None = None
        self.last: PlanStep | None = None
        self.steps = 0  # this episode's act calls, and how many of their commands the safety check changed
        self.safety_overrides = 0

    @classmethod
    def from_file(cls, path: str | Path | None = None, name: str = "solo", config: LocalPlannerConfig | None = None,
                  *, safety: bool = True, objective: str | None = None, **kwargs) -> SoloPlanner:
        """Load a trained reward model (the shipped default for ``name`` when no path is given).

        Without ``config`` the planner takes the settings the model records it was learned for (a space-time
        model: ``objective="space_time"`` with diagonal moves; none: the defaults); ``safety`` and ``objective``
        then apply as :func:`with_options` says.
        """
        if path is None:
            if name not in DEFAULT_MODELS:
                raise ConfigError(f"no default model for policy {name!r}; give a model path")
            path = DEFAULT_MODELS[name]
        net, record = load_reward_model(path)
        config = with_options(config or model_planner_config(record, path), safety, objective)
        return cls(net, FeatureSpec.from_dict(record["feature_spec"]), config=config, name=name, **kwargs)

    def set_waypoints(self, waypoints: np.ndarray | None) -> None:
        """The global path's waypoints (world frame); None means "the goal itself"."""
        self.waypoints = None if waypoints is None else np.asarray(waypoints, dtype=float).reshape(-1, 2)

    def reset(self, info: EpisodeInfo) -> None:
        self.info = info
        self.steps = self.safety_overrides = 0
        self.controller.reset()
        if self.predictor is not None and hasattr(self.predictor, "reset"):
            self.predictor.reset()

    def _local_waypoints(self, observation: Observation) -> np.ndarray:
        robot = observation.robot
        if self.waypoints is None or len(self.waypoints) == 0:
            return robot.goal[None]
        # Drop waypoints already reached (within one cell) except the last.
        d = np.linalg.norm(self.waypoints - robot.position, axis=1)
        ahead = np.flatnonzero(d > self.grid.resolution)
        first = int(ahead[0]) if len(ahead) else len(self.waypoints) - 1
        self.waypoints = self.waypoints[first:]
        return self.waypoints[: 3]

    def act(self, observation: Observation):
        if self.info is None:
            raise RuntimeError(f"{self.name}.act called before reset")
        robot = observation.robot.check_finite()
        waypoints = self._local_waypoints(observation)
        to_next = waypoints[0] - robot.position
        if self.config.frame == "waypoint" and np.hypot(*to_next) > 1e-6:
            yaw = math.atan2(to_next[1], to_next[0])
        else:
            yaw = robot.heading
        predictions = None
        if self.predictor is not None:
            tracks = observation.people if self.config.use_tracker else observation.humans
            predictions = self.predictor.predict_tracks(observation.time, tracks)
        inputs = inputs_from_observation(observation, waypoints, yaw=yaw, predictions=predictions,
                                         use_tracker=self.config.use_tracker)
        features, reward, plan = self.plan(inputs, waypoints[0], robot.v_pref)
        target = inputs.pose.to_world(self.grid.cell_to_local(self.target_cell(plan.path)))
        tolerance = self.config.goal_tolerance or self.grid.resolution
        goal_distance = float(np.hypot(*(robot.goal - robot.position)))
        near = len(waypoints) == 1 and goal_distance <= 1.5 * tolerance and len(plan.path) > 1
        if goal_distance <= tolerance or near:
            target = robot.goal
        command = self.controller.command(robot, target, self.info.robot, self.info.time_step)
        report = safe_command(command, observation, self.info.time_step, self.config.safety,
                              robot_config=self.info.robot)
        self.last = PlanStep(features, reward, plan, target, yaw, report.reason, inputs)
        self.steps += 1
        self.safety_overrides += report.command != command
        return report.command

    def episode_stats(self) -> dict[str, int]:
        """This episode's figures that only the policy knows: steps and safety-check overrides so far."""
        return {"policy_steps": self.steps, "safety_overrides": self.safety_overrides}

    def plan(self, inputs: FeatureInput, waypoint: np.ndarray, speed: float
              ) -> tuple[np.ndarray, np.ndarray, GridPlan]:
        """This step's features and reward (the present's) and the cell path, by the configured objective
        (docs/planning.md)."""
        features = self.stack.compute(inputs)
        reward = self.reward_fn(features)
        if self.config.objective == "horizon":
            return features, reward, plan_on_grid(reward, self.grid.robot_cell)
        exits, rest = self._exits(inputs.pose, waypoint)
        if self.config.objective == "exit":
            plan = plan_to_exit(reward, self.grid.robot_cell, exits, step_cost=self.config.step_cost, exit_cost=rest,
                                diagonals=self.config.diagonals)
            return features, reward, plan
        step_time = self.grid.resolution / max(speed, 1e-6)  # one cell's travel at the robot's preferred speed
        slices = max(1, round(self.config.time_horizon / step_time))
        ahead = self.stack.compute_ahead(inputs, [k * step_time for k in range(1, slices + 1)])
        rewards = np.stack([reward] + [self.reward_fn(phi) for phi in ahead])
        plan = plan_in_space_time(rewards, self.grid.robot_cell, exits, step_cost=self.config.step_cost,
                                  exit_cost=rest, diagonals=self.config.diagonals)
        return features, reward, plan

    def target_cell(self, path: list[tuple[int, int]]) -> tuple[int, int]:
        """The path cell to steer at: ``lookahead`` ahead (or the path's end); a space-time plan that waits first
        steers at the robot's own cell, i.e. holds."""
        if len(path) > 1 and path[1] == path[0]:
            return path[0]
        return path[min(self.lookahead_cells, len(path) - 1)]

    def _exits(self, pose, waypoint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The exit cells (the waypoint's cell if it is on the grid, else the far edge, and the sides when the grid
        faces the robot's heading instead of the waypoint) and what leaving from each cell still costs: the
        straight-line rest of the way at the step cost per cell."""
        grid = self.grid
        exits = np.zeros(grid.shape, dtype=bool)
        cell = grid.local_to_cell(pose.to_local(waypoint[None]))[0]
        if grid.inside(cell[None])[0]:
            exits[tuple(cell)] = True
        else:
            exits[0] = True  # the far edge: in the "waypoint" frame the grid faces the waypoint
            if self.config.frame == "heading":
                exits[:, 0] = exits[:, -1] = True
        rest = np.linalg.norm(grid.cell_centers_world(pose) - waypoint, axis=-1) / grid.resolution
        return exits, self.config.step_cost * rest.reshape(grid.shape)

    def social_distances(self, inputs: FeatureInput) -> np.ndarray:
        """Each person's resilient social distance (m, equation 7) as this planner's social layer sees them."""
        for layer in self.stack.layers:
            if isinstance(layer, SocialDistanceLayer):
                return layer.social_distances(inputs)
        return SocialDistanceLayer().social_distances(inputs)


PLANNER_RECORD_FIELDS = ("objective", "diagonals")  # what a model's record may say about the planner


def model_planner_config(record: dict, path: str | Path = "model") -> LocalPlannerConfig:
    """The planner defaults with the settings a model's record names (``record["planner"]``, e.g. a space-time
    model's objective and moves); an unknown setting is refused by name."""
    settings = record.get("planner") or {}
    unknown = sorted(set(settings) - set(PLANNER_RECORD_FIELDS)) if isinstance(settings, dict) else settings
    if unknown:
        raise ConfigError(f"{path}: the record's planner settings may name {list(PLANNER_RECORD_FIELDS)}, got "
                          f"{unknown!r}")
    if not isinstance(settings.get("diagonals", False), bool):
        raise ConfigError(f"{path}: the record's planner.diagonals must be true or false, got "
                          f"{settings['diagonals']!r}")
    return LocalPlannerConfig(**settings)


def with_options(config: LocalPlannerConfig | None, safety: bool = True,
                 objective: str | None = None) -> LocalPlannerConfig:
    """``config`` (default: the defaults) with the safety check on or off (``--no-safety``) and, when given, the
    planning objective (``--objective``)."""
    config = config or LocalPlannerConfig()
    if safety != config.safety.enabled:
        config = replace(config, safety=replace(config.safety, enabled=safety))
    if objective is not None and objective != config.objective:
        config = replace(config, objective=objective)
    return config


def solo_policy(model: str | Path | None = None, *, learned_prediction: bool = False, safety: bool = True,
                objective: str | None = None, config: LocalPlannerConfig | None = None, **kwargs) -> SoloPlanner:
    """The ``solo`` policy: SoLo T-DIRL, the shipped T-MEDIRL model unless ``model`` is given.

    ``learned_prediction`` feeds the predicted-trajectory layer with the shipped trajectory predictor instead of
    constant velocity (the shipped reward models were trained with constant-velocity features); ``safety=False``
    switches the safety check off (``--no-safety``), to measure what the learned reward does on its own;
    ``objective`` picks the planning objective (``--objective``, docs/planning.md).
    """
    if learned_prediction:
        kwargs["predictor"] = TrackPredictor()
    return SoloPlanner.from_file(model, "solo", config, safety=safety, objective=objective, **kwargs)


def solo_dirl_policy(model: str | Path | None = None, *, safety: bool = True, objective: str | None = None,
                     config: LocalPlannerConfig | None = None, **kwargs) -> SoloPlanner:
    """The ``solo-dirl`` policy: SoLo DIRL, the shipped MEDIRL model unless ``model`` is given."""
    return SoloPlanner.from_file(model, "solo-dirl", config, safety=safety, objective=objective, **kwargs)


__all__ = ["DEFAULT_MODELS", "LocalPlannerConfig", "PlanStep", "SoloPlanner", "TrackPredictor", "model_planner_config",
           "solo_dirl_policy", "solo_policy", "with_options"]
