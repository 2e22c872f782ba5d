"""Training samples: the minimal :class:`PathSample` (features, path, label) and :class:`DemoSample`, cut from
recorded episodes the way the paper does.

The robot enters a local grid (placed at its pose); the sample is the feature map at that moment, the cell path it
then takes until it leaves that grid (or the episode ends), and that segment's SVCR. The next grid is placed where
it left, so consecutive grids do not overlap in time.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from solonav.features import FeatureInput, FeatureStack, GridPose, LocalGrid
from solonav.features.grid import GridSegment, grid_segments
from solonav.irl.svcr import SVCRConfig, segment_sudden_counts, sudden_by_frame, svcr
from solonav.sim.recording import EpisodeRecord, RobotFreeReplays, replay_without_robot
from solonav.utils.validation import ConfigError, check_in


@dataclass
class PathSample:
    """The minimal training sample: features [C, H, W], the demonstrated cell path (row-major states, each a move
    of :class:`~solonav.mdp.GridMDP` from the one before) and its label ``svcr`` (lower is better; it ranks pairs
    in T-MEDIRL; NaN: unlabelled, for plain MEDIRL)."""

    features: np.ndarray
    path: np.ndarray
    svcr: float = math.nan


@dataclass
class DemoSample(PathSample):
    """A sample cut from a robot episode: a :class:`PathSample` whose label is the segment's SVCR, plus where it
    came from (the sudden changes counted, the path length, the episode, demonstrator, frames and case)."""

    sudden: int = 0
    length: float = 0.0
    episode_id: str = ""
    demonstrator: str = ""
    t_start: int = 0
    t_end: int = 0
    case: str = ""  # the scene the episode was played in (scenario, CrowdNav split, index): shared by demonstrators


def cells_along(grid: LocalGrid, pose: GridPose, points: np.ndarray, diagonals: bool = False) -> list[int]:
    """The connected cell path (row-major states) traced by a polyline, inside the grid, without repeats in a row.

    The polyline is sampled every quarter cell; where it cuts a cell corner a 4-connected path gets the
    intermediate cell the line passes nearer to (unless ``diagonals``).
    """
    points = np.asarray(points, dtype=float)
    if len(points) == 1:
        dense = points
    else:
        seg = np.diff(points, axis=0)
        n = max(2, int(math.ceil(float(np.linalg.norm(seg, axis=1).max()) / (grid.resolution / 4))) + 1)
        u = np.linspace(0, 1, n)[:-1]
        dense = np.concatenate([(points[:-1, None] + seg[:, None] * u[None, :, None]).reshape(-1, 2), points[-1:]])
    local = pose.to_local(dense)
    cells = grid.local_to_cell(local)
    inside = grid.inside(cells)
    path: list[tuple[int, int]] = []
    for (r, c), ok, p in zip(cells.tolist(), inside, local, strict=True):
        if not ok:
            break  # the robot left the grid: the path ends at its last cell inside
        if path and path[-1] == (r, c):
            continue
        if path:
            pr, pc = path[-1]
            if max(abs(r - pr), abs(c - pc)) > 1:
                raise ConfigError(f"path jumps from cell {(pr, pc)} to {(r, c)}; sample the polyline more finely")
            if not diagonals and r != pr and c != pc:
                # Corner cut: go through whichever side cell the point is nearer to.
                a, b = (pr, c), (r, pc)
                ca, cb = grid.cell_to_local(np.array(a)), grid.cell_to_local(np.array(b))
                path.append(a if np.linalg.norm(p - ca) <= np.linalg.norm(p - cb) else b)
        path.append((r, c))
    return [r * grid.cols + c for r, c in path]


def episode_case(record: EpisodeRecord) -> str:
    """The scene an episode was played in: every demonstrator of one CrowdNav case shares it (its people and goal
    are the same at the start), so its demonstrations are not independent of each other."""
    meta = record.meta
    if "index" not in meta:
        return record.episode_id
    options = meta.get("scenario_options") or {}
    extra = "".join(f"-{k}={options[k]}" for k in sorted(options))
    return f"{meta.get('scenario', '?')}-{meta.get('split', '?')}-{int(meta['index']):05d}{extra}"


def time_step(record: EpisodeRecord) -> float:
    """The episode's simulation step (s): the recorded world's, else the spacing of its frames."""
    fallback = record.times[1] - record.times[0] if len(record.times) > 1 else 0.25
    return float(record.meta.get("world", {}).get("time_step", fallback))


def segment_inputs(record: EpisodeRecord, segment: GridSegment, tracker_range: float | None = None) -> FeatureInput:
    """What the robot sensed as it entered a grid segment: the scan, and the people within ``tracker_range``
    (default: the recorded world's tracker range, else 8 m), at the segment's first frame, on the segment's pose."""
    if tracker_range is None:
        tracker_range = float(record.meta.get("world", {}).get("tracker", {}).get("range", 8.0))
    t0 = segment.start
    near = np.linalg.norm(record.human_pos[t0] - record.robot_pos[t0], axis=1) <= tracker_range
    return FeatureInput(segment.pose, float(record.robot_heading[t0]), record.robot_goal[None],
                        record.scan_ranges[t0], record.scan_angles, record.scan_range_max,
                        record.human_pos[t0][near], record.human_vel[t0][near])


LABELS = ("svcr", "robot_caused")  # per segment
LABEL_CHOICES = (*LABELS, "operator")  # per demonstrator, from a split's segments


def segment_episode(record: EpisodeRecord, stack: FeatureStack, svcr_config: SVCRConfig | None = None, *,
                    frame: str = "goal", diagonals: bool = False, tracker_range: float | None = None,
                    min_cells: int = 2, label: str = "svcr", replays: RobotFreeReplays | None = None
                    ) -> list[DemoSample]:
    """Cut one episode into grid segments: features at entry, cell path until exit, and the segment's SVCR.

    ``label="robot_caused"`` puts in the ``svcr`` field the sudden changes the robot caused per metre instead:
    the segment's count minus the count in the same grid region and frames when the case is replayed without
    the robot (:func:`~solonav.sim.recording.replay_without_robot`, through ``replays`` when given); it can be
    negative (the robot's presence spared a change), and ``sudden`` keeps the recorded count.
    """
    check_in("frame", frame, ("goal", "heading"))
    check_in("label", label, LABELS)
    grid = stack.grid
    svcr_config = svcr_config or SVCRConfig()
    dt = time_step(record)
    sudden = sudden_by_frame(record.human_pos, record.human_vel, record.human_goal, dt, svcr_config)
    samples: list[DemoSample] = []
    segments = grid_segments(grid, record.robot_pos, record.robot_goal, record.robot_heading, frame)
    counts = segment_sudden_counts(grid, segments, record.human_pos, sudden)
    caused = counts
    if label == "robot_caused":
        free_pos, free_vel, free_goal = replay_without_robot(record, replays)
        free = sudden_by_frame(free_pos, free_vel, free_goal, dt, svcr_config)
        caused = counts - segment_sudden_counts(grid, segments, free_pos, free)
    for segment, count, rated in zip(segments, counts, caused, strict=True):
        t0, t_exit, pose = segment.start, segment.end, segment.pose
        inputs = segment_inputs(record, segment, tracker_range)
        path = cells_along(grid, pose, record.robot_pos[t0:t_exit + 1], diagonals)
        length = float(np.linalg.norm(np.diff(record.robot_pos[t0:t_exit + 1], axis=0), axis=1).sum())
        if len(path) >= min_cells:
            samples.append(DemoSample(stack.compute(inputs), np.array(path, dtype=np.int64),
                                      svcr(rated, length, svcr_config), int(count), length, record.episode_id,
                                      str(record.meta.get("demonstrator", {}).get("name", "?")), t0, t_exit,
                                      episode_case(record)))
    return samples


def split_episodes(dataset, split: str, records: dict[str, list] | None = None) -> list:
    """The episodes of ``split``: from ``records`` (read before, by split) when it holds them, else read now."""
    return records[split] if records is not None and split in records else dataset.episodes(split)


def load_samples(dataset, stack: FeatureStack, svcr_config: SVCRConfig | None = None, *,
                 splits=("train", "val", "test"), frame: str = "goal", label: str = "svcr",
                 records: dict[str, list] | None = None) -> dict[str, list[DemoSample]]:
    """Cut every episode of a DemoDataset into samples, per split (refused files are in ``dataset.problems``).

    ``records``: the splits' episodes already read (``dataset.episodes(split)`` by split), so a caller that needs
    them again reads each file once.

    ``label``: what ranks the samples (their ``svcr`` field): "svcr" (the paper's), "robot_caused" (as
    :func:`segment_episode`), or "operator": every sample gets its demonstrator's mean robot-caused rate over the
    split's samples (the operator's quality, T-REX's setting of demonstrations ranked by who made them).
    """
    check_in("label", label, LABEL_CHOICES)
    cut_label = "robot_caused" if label == "operator" else label
    out: dict[str, list[DemoSample]] = {}
    for split in splits:
        episodes = split_episodes(dataset, split, records)
        order = range(len(episodes))
        if cut_label == "robot_caused":  # one case after another, so its demonstrations share one cached replay
            order = sorted(order, key=lambda k: episode_case(episodes[k]))
        replays = RobotFreeReplays(size=1)
        cut = {k: segment_episode(episodes[k], stack, svcr_config, frame=frame, label=cut_label, replays=replays)
               for k in order}
        out[split] = [s for k in range(len(episodes)) for s in cut[k]]
        if label == "operator":
            out[split] = operator_labels(out[split])
    return out


def operator_labels(samples: list[DemoSample]) -> list[DemoSample]:
    """The samples, each labelled with its demonstrator's mean label over ``samples``."""
    totals: dict[str, list[float]] = {}
    for sample in samples:
        totals.setdefault(sample.demonstrator, []).append(sample.svcr)
    quality = {name: float(np.mean(values)) for name, values in totals.items()}
    return [dataclasses.replace(sample, svcr=quality[sample.demonstrator]) for sample in samples]
