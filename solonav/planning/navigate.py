"""The paper's three-layer stack in the simulator: goal ordering, the Voronoi global planner, the SoLo local planner.

``navigate(map, start, goals)`` orders the goals (shortest total travel over roadmap path lengths), then for each
leg plans a global path on the map and drives the local planner along its waypoints through social-force
pedestrians, in a world whose static obstacles are the map's occupied cells (merged into rectangles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solonav.planning.global_planner import Path, VoronoiPlanner
from solonav.planning.local_planner import PlanStep, SoloPlanner
from solonav.planning.maps import OccupancyMap
from solonav.sim.obstacles import ObstacleSet, PolygonObstacle
from solonav.sim.robot import RobotConfig
from solonav.sim.scenarios import GoalRegion, Scene
from solonav.sim.world import HumanConfig, Trajectory, World, WorldConfig
from solonav.utils.validation import ConfigError


def map_obstacles(occupancy_map: OccupancyMap, unknown_is_obstacle: bool = True) -> ObstacleSet:
    """The map's obstacle cells as rectangles: runs of cells along each row, stacked while rows repeat them."""
    mask = occupancy_map.obstacle_mask(unknown_is_obstacle)
    res = occupancy_map.resolution
    open_runs: dict[tuple[int, int], int] = {}
    rectangles: list[tuple[int, int, int, int]] = []  # row0, row1 (exclusive), col0, col1 (exclusive)
    for row in range(mask.shape[0] + 1):
        runs: set[tuple[int, int]] = set()
        if row < mask.shape[0]:
            padded = np.concatenate([[False], mask[row], [False]]).astype(np.int8)
            edges = np.flatnonzero(np.diff(padded))
            runs = set(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))
        for run in list(open_runs):
            if run not in runs:
                rectangles.append((open_runs.pop(run), row, *run))
        for run in runs:
            open_runs.setdefault(run, row)
    polygons = []
    for r0, r1, c0, c1 in rectangles:
        local = np.array([[c0, r0], [c1, r0], [c1, r1], [c0, r1]], dtype=float) * res
        world = occupancy_map.local_to_world(local)
        polygons.append(PolygonObstacle(tuple(map(tuple, world.tolist())), label="map"))
    return ObstacleSet(tuple(polygons))


def free_points(occupancy_map: OccupancyMap, count: int, clearance: float, rng: np.random.Generator,
                avoid: np.ndarray | None = None, spacing: float = 0.8, what: str = "people") -> np.ndarray:
    """``count`` random points with at least ``clearance`` to obstacles, ``spacing`` apart and from ``avoid``.

    Cell centres are drawn uniformly from the free cells, in batches, and each is kept if no point kept so far (or
    in ``avoid``) lies within ``spacing``, looked up in a hash grid of ``spacing`` cells, so the work is linear
    in the number of draws (at most 50 per point). More points than the free space can hold at that spacing (one per
    square of side spacing / sqrt 2 holding a free cell centre) are refused at once. ``what`` names the points in
    the error messages.
    """
    field_ = occupancy_map.distance_field()
    cells = np.argwhere(field_ >= clearance)
    if len(cells) == 0:
        raise ConfigError(f"the map has no free space with {clearance} m clearance")
    centres = occupancy_map.cell_to_world(cells)
    # No two points closer than spacing share a half-open square of side spacing / sqrt 2: an upper bound.
    capacity = len(np.unique(np.floor(centres / (spacing / math.sqrt(2))), axis=0))
    if count > capacity:
        raise ConfigError(f"cannot place {count} {what} {spacing} m apart: the map's free space with {clearance} m "
                          f"clearance holds at most {capacity}")
    buckets: dict[tuple[int, int], list[tuple[float, float]]] = {}

    def bucket(x: float, y: float) -> tuple[int, int]:
        return math.floor(x / spacing), math.floor(y / spacing)

    def clear(x: float, y: float) -> bool:
        bx, by = bucket(x, y)
        return all(math.sqrt((x - qx) * (x - qx) + (y - qy) * (y - qy)) >= spacing
                   for i in (-1, 0, 1) for j in (-1, 0, 1) for qx, qy in buckets.get((bx + i, by + j), ()))

    taken = np.zeros((0, 2)) if avoid is None else np.asarray(avoid, dtype=float).reshape(-1, 2)
    for x, y in taken.tolist():
        buckets.setdefault(bucket(x, y), []).append((x, y))
    chosen: list[tuple[float, float]] = []
    budget = 50 * max(count, 1)
    while len(chosen) < count and budget > 0:
        batch = min(budget, max(64, 2 * (count - len(chosen))))
        budget -= batch
        for x, y in centres[rng.integers(len(cells), size=batch)].tolist():
            if clear(x, y):
                chosen.append((x, y))
                buckets.setdefault(bucket(x, y), []).append((x, y))
                if len(chosen) == count:
                    break
    if len(chosen) < count:
        raise ConfigError(f"could not place {count} {what} {spacing} m apart in the map's free space "
                          f"(placed {len(chosen)} in {50 * max(count, 1)} draws)")
    return np.array(chosen, dtype=float).reshape(-1, 2)


@dataclass
class Leg:
    goal: np.ndarray
    global_path: Path
    outcome: str
    time: float
    path_length: float
    min_separation: float
    trajectory: Trajectory
    snapshots: list[tuple[float, np.ndarray, PlanStep]] = field(default_factory=list)


@dataclass
class NavigationResult:
    start: np.ndarray
    goals: np.ndarray  # in the visiting order
    order: list[int]  # indices into the goals as given
    planned_length: float
    legs: list[Leg]

    @property
    def completed(self) -> bool:
        return len(self.legs) == len(self.goals) and all(leg.outcome == "success" for leg in self.legs)

    def summary(self) -> dict:
        return {"completed": self.completed, "order": self.order, "planned_length_m": self.planned_length,
                "legs": [{"goal": leg.goal.tolist(), "outcome": leg.outcome, "time_s": leg.time,
                          "path_length_m": leg.path_length, "global_path_m": leg.global_path.length,
                          "min_separation_m": leg.min_separation} for leg in self.legs],
                "time_s": sum(leg.time for leg in self.legs),
                "path_length_m": sum(leg.path_length for leg in self.legs)}


def navigate(occupancy_map: OccupancyMap, start, goals, *, policy: SoloPlanner, humans: int = 6, seed: int = 0,
             robot: RobotConfig | None = None, snapshots_per_leg: int = 1) -> NavigationResult:
    """Visit ``goals`` from ``start`` in the order of least total travel, through ``humans`` pedestrians."""
    robot = robot or RobotConfig(visible=True)
    start = np.asarray(start, dtype=float).reshape(2)
    goals = np.asarray(goals, dtype=float).reshape(-1, 2)
    if len(goals) == 0:
        raise ConfigError("goals: give at least one goal")
    planner = VoronoiPlanner(occupancy_map, robot.radius)
    order, planned = planner.order_goals(start, goals)
    order = [int(i) for i in order]
    obstacles = map_obstacles(occupancy_map)
    rng = np.random.default_rng(seed)
    spots = free_points(occupancy_map, max(humans, 1) * 4, 0.5, rng, avoid=np.vstack([start, goals]), spacing=0.8,
                        what=f"points (a start, a goal and 2 more goals for each of {humans} pedestrians)")
    human_pos, human_goal = spots[:humans], spots[humans:2 * humans]
    region = GoalRegion("points", tuple(map(tuple, spots.tolist())))
    legs: list[Leg] = []
    elapsed = 0.0
    position = start
    for k, index in enumerate(order):
        goal = goals[index]
        path = planner.plan(position, goal)
        first = path.waypoints[min(1, len(path.waypoints) - 1)] - position
        heading = math.atan2(first[1], first[0])
        scene = Scene("map", seed * 1000 + k, position, goal, heading, human_pos, human_goal, 0.3, 1.0,
                      obstacles=obstacles, bounds=occupancy_map.bounds, goal_region=region)
        config = WorldConfig(time_limit=max(25.0, 2.5 * path.length / robot.v_pref + 10.0), robot=robot,
                             humans=HumanConfig(policy="social_force", new_goal_on_arrival=True))
        world = World(config)
        observation = world.reset(scene)
        policy.set_waypoints(path.waypoints)
        policy.reset(world.episode_info())
        leg_snaps: list[tuple[float, np.ndarray, PlanStep]] = []
        snap_every = max(1, int(path.length / robot.v_pref / config.time_step) // (snapshots_per_leg + 1))
        while not world.done:
            command = policy.act(observation)
            if world.step_index % snap_every == 0 and world.step_index and len(leg_snaps) < snapshots_per_leg:
                leg_snaps.append((elapsed + world.time, world.robot_pos.copy(), policy.last))
            observation = world.step(command).observation
        traj = world.trajectory()
        outcome = traj.events[-1].value
        legs.append(Leg(goal, path, outcome, float(world.time),
                        float(np.linalg.norm(np.diff(traj.robot_pos, axis=0), axis=1).sum()),
                        float(traj.min_gaps.min()) if len(traj.min_gaps) else math.inf, traj, leg_snaps))
        if outcome != "success":
            break
        elapsed += world.time
        position = world.robot_pos.copy()
        human_pos, human_goal = world.human_pos.copy(), world.human_goal.copy()
    policy.set_waypoints(None)
    return NavigationResult(start, goals[order], order, float(planned), legs)


def plot_navigation(occupancy_map: OccupancyMap, result: NavigationResult, path, title: str | None = None):
    """The map with the global paths, the robot's and the people's trajectories, and below it the local grid's
    reward map and planned cells at a few moments."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from solonav.utils.io import save_figure

    snaps = [s for leg in result.legs for s in leg.snapshots][:4]
    fig = Figure(figsize=(11, 9), dpi=100)
    FigureCanvasAgg(fig)
    grid_spec = fig.add_gridspec(2, max(len(snaps), 1), height_ratios=(3, 1.2))
    ax = fig.add_subplot(grid_spec[0, :])
    x0, x1, y0, y1 = occupancy_map.bounds
    image = np.where(occupancy_map.obstacle_mask(), 0.2, 1.0)
    ax.imshow(image, origin="lower", extent=(x0, x1, y0, y1), cmap="gray", vmin=0, vmax=1)
    for k, leg in enumerate(result.legs):
        wp = leg.global_path.waypoints
        ax.plot(wp[:, 0], wp[:, 1], "--", color="orange", lw=1.5, label="global path" if k == 0 else None)
        traj = leg.trajectory
        ax.plot(traj.robot_pos[:, 0], traj.robot_pos[:, 1], color="green", lw=2, label="robot" if k == 0 else None)
        for n in range(traj.human_pos.shape[1]):
            ax.plot(traj.human_pos[:, n, 0], traj.human_pos[:, n, 1], color="tab:blue", lw=0.6, alpha=0.5,
                    label="people" if k == 0 and n == 0 else None)
    ax.plot(*result.start, "s", color="green", ms=9, label="start")
    for k, goal in enumerate(result.goals):
        ax.plot(*goal, "*", color="gold", ms=16, mec="black")
        ax.annotate(str(k + 1), goal, xytext=(6, 6), textcoords="offset points", fontsize=11, weight="bold")
    for i, (t, pos, _) in enumerate(snaps):
        ax.annotate(f"({chr(97 + i)}) {t:.1f} s", pos, xytext=(-10, -16), textcoords="offset points", fontsize=8,
                    color="darkred")
        ax.plot(*pos, "o", color="darkred", ms=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper right", fontsize=8)
    summary = result.summary()
    ax.set_title(title or f"{len(result.legs)}/{len(result.goals)} goals reached in {summary['time_s']:.1f} s, "
                          f"{summary['path_length_m']:.1f} m (planned tour {result.planned_length:.1f} m)")
    for i, (t, _, step) in enumerate(snaps):
        sub = fig.add_subplot(grid_spec[1, i])
        im = sub.imshow(step.reward, cmap="viridis", interpolation="nearest")
        cells = np.array(step.plan.path)
        sub.plot(cells[:, 1], cells[:, 0], color="orange", marker=".", lw=2)
        sub.plot(cells[0, 1], cells[0, 0], "^", color="red", ms=8)
        sub.set_title(f"({chr(97 + i)}) reward + plan, {t:.1f} s", fontsize=8)
        sub.set_xticks([])
        sub.set_yticks([])
        fig.colorbar(im, ax=sub, fraction=0.046)
    fig.tight_layout()
    return save_figure(fig, path)
