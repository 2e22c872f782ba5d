"""The paper's three-layer stack in the simulator: goal ordering, the Voronoi global planner, the SoLo local planner.

``navigate(map, start, goals)`` orders the goals (shortest total travel over roadmap path lengths), then for each
leg plans a global path on the map and drives the local planner along its waypoints through social-force
pedestrians, in a world whose static obstacles are the map's occupied cells (merged into rectangles).

Recovery (:class:`RecoveryConfig`): when the robot has not shortened the rest of its route by ``progress`` metres
for ``stall_time`` seconds (someone standing in a door, a person pinned against a wall in a corridor), the global
path is planned again on the map with the people the robot tracks within ``block_radius`` drawn in as obstacles,
so it takes another way round if there is one (and waits where it is if there is none). The people it planned
round stay on its map for ``memory`` seconds, so that a second blocked door does not send it back to the first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solonav.planning.crowd_routes import RoutedHumans
from solonav.planning.free_space import PlanningError
from solonav.planning.global_planner import Path, VoronoiPlanner
from solonav.planning.local_planner import PlanStep, SoloPlanner
from solonav.planning.maps import OCCUPIED, OccupancyMap
from solonav.sim.obstacles import ObstacleSet, PolygonObstacle
from solonav.sim.robot import RobotConfig
from solonav.sim.scenarios import GoalRegion, Scene
from solonav.sim.social_force import SocialForceHumans
from solonav.sim.world import HumanConfig, Trajectory, World, WorldConfig
from solonav.utils.validation import ConfigError, check_positive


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


@dataclass(frozen=True)
class RecoveryConfig:
    """When and how a leg plans its global path again (module docstring); ``enabled=False`` never does."""

    enabled: bool = True
    stall_time: float = 5.0  # s without progress before planning again
    progress: float = 0.3  # m: the least shortening of the route's rest that counts as progress
    block_radius: float = 2.5  # m: tracked people this near the robot are obstacles for the new plan
    person_radius: float = 0.3  # m: each such person's disc on the map, plus block_margin
    block_margin: float = 0.1
    max_replans: int = 3  # per leg
    memory: float = 20.0  # s: how long the people planned round stay on the map for the next plans

    def __post_init__(self) -> None:
        for name in ("stall_time", "progress", "block_radius", "person_radius", "memory"):
            check_positive(f"recovery.{name}", getattr(self, name))
        check_positive("recovery.block_margin", self.block_margin, allow_zero=True)
        if not isinstance(self.max_replans, int) or isinstance(self.max_replans, bool) or self.max_replans < 0:
            raise ConfigError(f"recovery.max_replans must be a non-negative integer, got {self.max_replans!r}")


def route_remaining(waypoints: np.ndarray, position: np.ndarray) -> float:
    """How much of a route is left from ``position``: the route's length beyond the point of it nearest to
    ``position`` (its distance to a one-point route)."""
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    position = np.asarray(position, dtype=float).reshape(2)
    if len(waypoints) == 1:
        return float(np.linalg.norm(waypoints[0] - position))
    a, b = waypoints[:-1], waypoints[1:]
    ab = b - a
    lengths = np.linalg.norm(ab, axis=1)
    t = np.clip(np.einsum("ij,ij->i", position - a, ab) / np.maximum(lengths * lengths, 1e-18), 0.0, 1.0)
    nearest = int(np.argmin(np.linalg.norm(a + t[:, None] * ab - position, axis=1)))
    beyond = np.concatenate([np.cumsum(lengths[::-1])[::-1][1:], [0.0]])  # route after each segment's end
    return float((1.0 - t[nearest]) * lengths[nearest] + beyond[nearest])


def map_with_people(occupancy_map: OccupancyMap, people: np.ndarray, radius: float | np.ndarray) -> OccupancyMap:
    """``occupancy_map`` with a disc of ``radius`` (one for all, or one per person) around each of ``people``
    (K, 2) marked occupied."""
    people = np.asarray(people, dtype=float).reshape(-1, 2)
    radii = np.broadcast_to(np.asarray(radius, dtype=float), (len(people),))
    grid = occupancy_map.grid.copy()
    if len(people):
        reach = int(math.ceil(float(radii.max(initial=0.0)) / occupancy_map.resolution)) + 1
        offsets = np.stack(np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1),
                                       indexing="ij"), -1).reshape(-1, 2)
        cells = (occupancy_map.world_to_cell(people)[:, None, :] + offsets).reshape(-1, 2)  # (K * window, 2)
        owner = np.repeat(np.arange(len(people)), len(offsets))
        near = np.linalg.norm(occupancy_map.cell_to_world(cells) - people[owner], axis=1) <= radii[owner]
        cells = cells[near & occupancy_map.in_bounds(cells)]
        grid[cells[:, 0], cells[:, 1]] = OCCUPIED
    return OccupancyMap(grid, occupancy_map.resolution, occupancy_map.origin)


class StallWatch:
    """Watches one leg's progress along its route and plans the route again around nearby people when stuck."""

    def __init__(self, occupancy_map: OccupancyMap, robot_radius: float, path: Path, config: RecoveryConfig) -> None:
        self.map, self.robot_radius, self.config = occupancy_map, robot_radius, config
        self.waypoints = path.waypoints
        self.best = route_remaining(self.waypoints, path.waypoints[0])
        self.since = 0.0  # when the route's rest last shrank by config.progress
        self.replans = 0
        self.planned_round: list[tuple[float, np.ndarray]] = []  # (time, people (K, 2)) of each new plan

    def check(self, time: float, position: np.ndarray, goal: np.ndarray, people: np.ndarray) -> Path | None:
        """A new global path if the robot has been stuck for ``stall_time`` and one exists round the people near
        it (and those planned round in the last ``memory`` seconds); None otherwise (carry on)."""
        cfg = self.config
        remaining = route_remaining(self.waypoints, position)
        if remaining < self.best - cfg.progress:
            self.best, self.since = remaining, time
        if not cfg.enabled or self.replans >= cfg.max_replans or time - self.since < cfg.stall_time:
            return None
        self.since = time  # whether or not a way round exists, wait another stall_time before trying again
        people = np.asarray(people, dtype=float).reshape(-1, 2)
        near = people[np.linalg.norm(people - position, axis=1) <= cfg.block_radius]
        if not len(near):
            return None
        remembered = [p for t, p in self.planned_round if time - t <= cfg.memory]
        blockers = np.vstack([near, *remembered])
        # Each disc stops a cell short of the robot's own clearance, so the robot's cell stays a valid start.
        room = np.linalg.norm(blockers - position, axis=1) - self.robot_radius - self.map.resolution
        radii = np.minimum(cfg.person_radius + cfg.block_margin, room)
        blocked = map_with_people(self.map, blockers[radii > 0], radii[radii > 0])
        try:
            path = VoronoiPlanner(blocked, self.robot_radius).plan(position, goal)
        except PlanningError:  # no way round (or the robot pressed to a wall): wait, try again after stall_time
            return None
        self.replans += 1
        self.planned_round.append((time, near))
        self.waypoints = path.waypoints
        self.best = route_remaining(self.waypoints, position)
        return path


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
    replans: list[Path] = field(default_factory=list)  # the global paths planned again when stuck, in order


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
                          "min_separation_m": leg.min_separation, "replans": len(leg.replans)}
                         for leg in self.legs],
                "time_s": sum(leg.time for leg in self.legs),
                "path_length_m": sum(leg.path_length for leg in self.legs)}


def navigate(occupancy_map: OccupancyMap, start, goals, *, policy: SoloPlanner, humans: int = 6, seed: int = 0,
             robot: RobotConfig | None = None, snapshots_per_leg: int = 1,
             recovery: RecoveryConfig | None = None, routed_people: bool = False) -> NavigationResult:
    """Visit ``goals`` from ``start`` in the order of least total travel, through ``humans`` pedestrians.

    ``recovery``: when and how a stuck leg plans its global path again (default :class:`RecoveryConfig`). Each
    leg's time limit is ``max(40 s, 3 x the planned path's travel time + 20 s)``, room for one detour.
    ``routed_people``: the pedestrians walk to their goals along the map's roadmap paths
    (:class:`~solonav.planning.crowd_routes.RoutedHumans`) instead of straight at them (into walls, where most
    of them stay pinned); a busier office (docs/planning.md).
    """
    robot = robot or RobotConfig(visible=True)
    recovery = recovery or RecoveryConfig()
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
        config = WorldConfig(time_limit=max(40.0, 3.0 * path.length / robot.v_pref + 20.0), robot=robot,
                             humans=HumanConfig(policy="social_force", new_goal_on_arrival=True))
        crowd = RoutedHumans(SocialForceHumans(), planner) if routed_people else None
        world = World(config, human_policy=crowd)
        leg = drive_leg(world, scene, policy, path, StallWatch(occupancy_map, robot.radius, path, recovery),
                        snapshots_per_leg, elapsed)
        legs.append(leg)
        if leg.outcome != "success":
            break
        elapsed += world.time
        position = world.robot_pos.copy()
        human_pos, human_goal = world.human_pos.copy(), world.human_goal.copy()
    policy.set_waypoints(None)
    return NavigationResult(start, goals[order], order, float(planned), legs)


def drive_leg(world: World, scene: Scene, policy: SoloPlanner, path: Path, watch: StallWatch | None = None,
              snapshots: int = 0, elapsed: float = 0.0) -> Leg:
    """One leg: ``world`` reset to ``scene``, the local planner along ``path``'s waypoints, the global path
    planned again when ``watch`` says so (never without one); ``snapshots`` local plans kept for the picture,
    their times counted from ``elapsed``."""
    observation = world.reset(scene)
    policy.set_waypoints(path.waypoints)
    policy.reset(world.episode_info())
    robot = world.robot_config
    snaps: list[tuple[float, np.ndarray, PlanStep]] = []
    replans: list[Path] = []
    snap_every = max(1, int(path.length / robot.v_pref / world.time_step) // (snapshots + 1))
    while not world.done:
        new_path = None if watch is None else watch.check(observation.time, observation.robot.position,
                                                          observation.robot.goal, observation.people.positions)
        if new_path is not None:
            replans.append(new_path)
            policy.set_waypoints(new_path.waypoints)
        command = policy.act(observation)
        if world.step_index % snap_every == 0 and world.step_index and len(snaps) < snapshots:
            snaps.append((elapsed + world.time, world.robot_pos.copy(), policy.last))
        observation = world.step(command).observation
    traj = world.trajectory()
    return Leg(world.robot_goal.copy(), path, traj.events[-1].value, float(world.time),
               float(np.linalg.norm(np.diff(traj.robot_pos, axis=0), axis=1).sum()),
               float(traj.min_gaps.min()) if len(traj.min_gaps) else math.inf, traj, snaps, replans)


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
        for j, again in enumerate(leg.replans):
            ax.plot(again.waypoints[:, 0], again.waypoints[:, 1], ":", color="red", lw=1.5,
                    label="planned again (stuck)" if j == 0 and not any(x.replans for x in result.legs[:k]) else None)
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
