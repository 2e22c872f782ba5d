"""Benchmark: the Voronoi global planner and goal ordering on the shipped office map (20 m x 14 m, 0.05 m cells).

1. Roadmap build (load excluded, cache cleared): sites, Voronoi diagram, clearance filter, graph; median of 3.
2. ``plan`` between 100 seeded random free points (robot radius 0.3 m): median and 95th percentile latency, mean
   length. Reference in the same run: a shortest path over the 8-connected grid of cells that leave the robot room
   (``scipy.sparse.csgraph.dijkstra`` from the start cell, the graph built once), no smoothing.
3. Goal ordering: the distance matrix of a start and 10 goals (55 plans) and Held-Karp on it; the heuristic on 40
   goals (matrix given) and its gap to Held-Karp on the 10.

    .venv/bin/python benchmarks/bench_global_planner.py [--json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # single core, set before numpy loads
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from solonav.planning.global_planner import VoronoiPlanner  # noqa: E402
from solonav.planning.goal_order import held_karp, heuristic_order  # noqa: E402
from solonav.planning.graph import grid_graph  # noqa: E402
from solonav.planning.map_files import load_map  # noqa: E402
from solonav.planning.office import example_map_path  # noqa: E402

RADIUS = 0.3


def grid_reference(m, pairs):
    """Seconds per grid Dijkstra (8-connected cells with clearance >= radius) and the graph's build time."""
    from scipy.sparse.csgraph import dijkstra

    t0 = time.perf_counter()
    free = m.distance_field(border_is_obstacle=True) >= RADIUS
    w = free.shape[1]
    graph = grid_graph(free, m.resolution)
    build = time.perf_counter() - t0
    times = []
    for a, b in pairs:
        ra, ca = m.world_to_cell(a)
        rb, cb = m.world_to_cell(b)
        t = time.perf_counter()
        dist = dijkstra(graph, directed=False, indices=ra * w + ca)
        times.append(time.perf_counter() - t)
        assert np.isfinite(dist[rb * w + cb]) or not free[rb, cb]
    return times, build


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    m = load_map(example_map_path("office"))
    builds = []
    for _ in range(3):
        t = time.perf_counter()  # a planner without a RoadmapCache builds its own
        planner = VoronoiPlanner(m, RADIUS)
        builds.append(time.perf_counter() - t)
    rm = planner.roadmap

    rng = np.random.default_rng(0)
    points = rng.uniform(m.bounds[::2], m.bounds[1::2], (4000, 2))
    points = points[planner.clearance(points) >= RADIUS + 0.05]
    pairs = list(zip(points[:100], points[100:200], strict=True))
    times, lengths, failed = [], [], 0
    for a, b in pairs:
        t = time.perf_counter()
        try:
            lengths.append(planner.plan(a, b).length)
        except Exception:  # noqa: BLE001 - a point may sit in a pocket too narrow to leave
            failed += 1
        times.append(time.perf_counter() - t)
    ref_times, ref_build = grid_reference(m, pairs)

    start, goals = points[300], points[301:311]
    t = time.perf_counter()
    dist = planner.distance_matrix(np.vstack([start, goals]))
    matrix_s = time.perf_counter() - t
    t = time.perf_counter()
    _, exact = held_karp(dist)
    hk_s = time.perf_counter() - t
    _, heur10 = heuristic_order(dist)
    many = points[400:441]
    big = np.linalg.norm(many[:, None] - many[None], axis=-1)
    t = time.perf_counter()
    heuristic_order(big)
    heur40_s = time.perf_counter() - t

    report = {
        "map": f"office {m.width}x{m.height} cells at {m.resolution} m",
        "roadmap_build_s_median": statistics.median(builds),
        "roadmap": {"sites": rm.n_sites, "nodes": len(rm.nodes), "edges": len(rm.edges),
                    "length_m": rm.total_length},
        "plan_ms_median": 1e3 * statistics.median(times),
        "plan_ms_p95": 1e3 * float(np.percentile(times, 95)),
        "plan_mean_length_m": float(np.mean(lengths)),
        "plans_failed": failed,
        "grid_dijkstra_ms_median (reference)": 1e3 * statistics.median(ref_times),
        "grid_graph_build_s (reference)": ref_build,
        "distance_matrix_11_points_s": matrix_s,
        "held_karp_10_goals_ms": 1e3 * hk_s,
        "heuristic_gap_10_goals": heur10 / exact - 1,
        "heuristic_40_goals_ms": 1e3 * heur40_s,
    }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for k, v in report.items():
            print(f"{k:40s} {v:.4g}" if isinstance(v, float) else f"{k:40s} {v}")


if __name__ == "__main__":
    main()
