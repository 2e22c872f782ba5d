"""Benchmark: LiDAR rays per second (360 beams, 20 people, a furnished room), against a per-beam Python loop.

    .venv/bin/python benchmarks/bench_lidar.py [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.sensors import Lidar, LidarConfig


def scene(rng: np.random.Generator):
    people = rng.uniform(-5, 5, (20, 2))
    obstacles = [PolygonObstacle.rectangle((0, 6), 12, 0.2), PolygonObstacle.rectangle((0, -6), 12, 0.2),
                 PolygonObstacle.rectangle((6, 0), 0.2, 12), PolygonObstacle.rectangle((-6, 0), 0.2, 12)]
    obstacles += [PolygonObstacle.rectangle(tuple(rng.uniform(-4, 4, 2)), 1.2, 0.8, rng.uniform(0, 3))
                  for _ in range(6)]
    obstacles += [CircleObstacle(tuple(rng.uniform(-4, 4, 2)), 0.4) for _ in range(4)]
    return people, np.full(20, 0.3), ObstacleSet(tuple(obstacles))


def loop_reference(origin, angles, centers, radii, seg_a, seg_b):
    """One beam at a time, one object at a time: the obvious pure-Python ray caster."""
    out = []
    for a in angles:
        dx, dy = math.cos(a), math.sin(a)
        best = math.inf
        for (cx, cy), r in zip(centers, radii, strict=True):
            ox, oy = cx - origin[0], cy - origin[1]
            proj = ox * dx + oy * dy
            perp2 = ox * ox + oy * oy - proj * proj
            if perp2 <= r * r:
                t = proj - math.sqrt(r * r - perp2)
                if t >= 0:
                    best = min(best, t)
        for (ax, ay), (bx, by) in zip(seg_a, seg_b, strict=True):
            ex, ey = bx - ax, by - ay
            wx, wy = ax - origin[0], ay - origin[1]
            den = dx * ey - dy * ex
            if abs(den) > 1e-12:
                t = (wx * ey - wy * ex) / den
                u = (wx * dy - wy * dx) / den
                if t >= 0 and 0 <= u <= 1:
                    best = min(best, t)
        out.append(best)
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    people, radii, obstacles = scene(rng)
    lidar = Lidar(LidarConfig(beams=360))
    origin = np.zeros(2)
    n = 300
    t0 = time.perf_counter()
    for _ in range(n):
        scan = lidar.scan(origin, 0.3, people, radii, obstacles)
    vec = (time.perf_counter() - t0) / n
    centers = np.concatenate([people, obstacles.circle_centers])
    all_radii = np.concatenate([radii, obstacles.circle_radii])
    t0 = time.perf_counter()
    ref = loop_reference(origin, lidar.angles + 0.3, centers, all_radii, obstacles.edges_a, obstacles.edges_b)
    loop = time.perf_counter() - t0
    hits = np.isfinite(scan.ranges)
    assert np.allclose(np.where(hits, scan.ranges, 0), np.where(hits, np.maximum(ref, 0.05), 0)), "mismatch"
    report = {"beams": 360, "people": 20, "edges": len(obstacles.edges_a), "scan_ms": vec * 1e3,
              "rays_per_s": 360 / vec, "loop_rays_per_s": 360 / loop, "speedup_vs_loop": loop / vec}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"360-beam scan, 20 people, {report['edges']} obstacle edges: {report['scan_ms']:.3f} ms per scan, "
              f"{report['rays_per_s']:.3g} rays/s; per-beam Python loop: {report['loop_rays_per_s']:.3g} rays/s "
              f"({report['speedup_vs_loop']:.0f}x)")


if __name__ == "__main__":
    main()
