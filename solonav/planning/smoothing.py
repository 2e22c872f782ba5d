"""Smoothing and resampling of the global planner's polylines.

Shortcuts keep the clearance of the stretch they replace, capped at ``preferred_clearance``, so a path stays on a
corridor's centre line and straightens in open space; the smoothed polyline is resampled every
``waypoint_spacing`` metres.
"""

from __future__ import annotations

import numpy as np

from solonav.planning.free_space import FreeSpace, segment_samples

_REFINE_PASSES = 2  # smoothing: passes that move and drop corners
_REFINE_CANDIDATES = 16  # smoothing: candidate positions of a corner per batch


class PathSmoother:
    """Shortens polylines in ``space`` (local frame) by shortcuts that keep clearance.

    ``preferred_clearance`` (m): wherever a shortcut keeps this much, it may straighten the path; below it, it must
    keep the clearance of the stretch it replaces less ``tolerance``, and never less than the robot radius.
    Segments are checked every ``step`` metres.
    """

    def __init__(self, space: FreeSpace, preferred_clearance: float, step: float, tolerance: float) -> None:
        self.space = space
        self.preferred_clearance = preferred_clearance
        self.step = step
        self.tolerance = tolerance

    def shortcuts_ok(self, poly: np.ndarray, clear: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Whether each straight segment poly[i_k]-poly[j_k] may replace the stretch of ``poly`` between them.

        It must keep, at every point, the robot radius and ``min(preferred_clearance, c_in) - one cell``, where c_in
        is the least clearance of the replaced inner vertices; within distance s of an end whose clearance is c it
        need only keep c + s (clearance cannot grow faster than distance), so it may start from a tight spot.
        """
        i = np.atleast_1d(np.asarray(i, dtype=np.int64))
        j = np.atleast_1d(np.asarray(j, dtype=np.int64))
        ok = np.ones(len(i), dtype=bool)
        todo = np.flatnonzero(j > i + 1)
        if not len(todo):
            return ok
        ii, jj = i[todo], j[todo]
        inner = np.array([clear[a + 1:b].min() for a, b in zip(ii.tolist(), jj.tolist(), strict=True)])
        points, seg, s, length = segment_samples(poly[ii], poly[jj], self.step)
        need = np.minimum(np.minimum(self.preferred_clearance, inner[seg]),
                          np.minimum(clear[ii][seg] + s, clear[jj][seg] + (length - s))) - self.tolerance
        need = np.maximum(need, self.space.robot_radius)
        good = self.space.clear_enough(points, need)
        sub = np.ones(len(todo), dtype=bool)
        np.logical_and.at(sub, seg, good)
        ok[todo] = sub
        return ok

    def _shortcut_ok(self, poly: np.ndarray, clear: np.ndarray, i: int, j: int) -> bool:
        return bool(self.shortcuts_ok(poly, clear, np.array([i]), np.array([j]))[0])

    def _farthest(self, poly: np.ndarray, clear: np.ndarray, i: int) -> int:
        """The farthest vertex that vertex ``i`` may join straight: a batch spread over the rest (denser near i),
        then batches between the farthest acceptable one and the next refused one."""
        n = len(poly)
        cands = np.unique(np.concatenate([i + 2 ** np.arange(1, max(2, int(np.log2(n)) + 2)),
                                          np.linspace(i + 2, n - 1, _REFINE_CANDIDATES).round()]))
        cands = cands[cands <= n - 1].astype(np.int64)
        lo = i + 1
        while len(cands):
            ok = self.shortcuts_ok(poly, clear, np.full(len(cands), i), cands)
            if ok.any():
                lo = max(lo, int(cands[ok].max()))
            above = cands[~ok & (cands > lo)]
            hi = int(above.min()) if len(above) else n
            if hi - lo <= 1 or lo == n - 1:
                break
            cands = np.unique(np.linspace(lo + 1, hi - 1, min(hi - lo - 1, 2 * _REFINE_CANDIDATES)).round())
            cands = cands.astype(np.int64)
        return lo

    def smooth(self, poly: np.ndarray) -> np.ndarray:
        """Greedy shortcuts (the farthest vertex each corner may join, found in batches), then each corner
        moved to the vertex of the original polyline between its neighbours that shortens the path most, and
        corners whose neighbours may be joined dropped."""
        n = len(poly)
        if n <= 2:
            return poly
        clear = self.space.clearance(poly)
        keep = [0]
        i = 0
        while i < n - 1:
            i = self._farthest(poly, clear, i)
            keep.append(i)
        for _ in range(_REFINE_PASSES):
            changed = self._relocate(poly, clear, keep)
            k = 1
            while k < len(keep) - 1:
                if self._shortcut_ok(poly, clear, keep[k - 1], keep[k + 1]):
                    del keep[k]
                    changed = True
                else:
                    k += 1
            if not changed:
                break
        return poly[keep]

    def _relocate(self, poly: np.ndarray, clear: np.ndarray, keep: list[int]) -> bool:
        """Move each corner keep[t] to the polyline vertex between its neighbours that makes the two segments
        shortest while both stay acceptable. Returns whether one moved."""
        changed = False
        for t in range(1, len(keep) - 1):
            lo, hi = keep[t - 1], keep[t + 1]
            if hi - lo <= 2:
                continue
            best = self._best_corner(poly, clear, lo, keep[t], hi)
            if best != keep[t]:
                keep[t] = best
                changed = True
        return changed

    def _best_corner(self, poly: np.ndarray, clear: np.ndarray, lo: int, best: int, hi: int) -> int:
        """The vertex between ``lo`` and ``hi`` that makes the two legs through it shortest while both stay
        acceptable: a coarse then a fine batch of candidates around the corner ``best``."""

        def two_legs(m: np.ndarray) -> np.ndarray:
            return np.linalg.norm(poly[m] - poly[lo], axis=1) + np.linalg.norm(poly[hi] - poly[m], axis=1)

        best_len = float(two_legs(np.array([best]))[0])
        stride = max(1, (hi - lo - 1) // _REFINE_CANDIDATES)
        for cands in (np.arange(lo + 1, hi, stride), None):
            if cands is None:  # fine: around the best so far
                cands = np.arange(max(lo + 1, best - stride + 1), min(hi, best + stride))
            cands = cands[cands != best]
            lengths = two_legs(cands)
            cands, lengths = cands[lengths < best_len - 1e-9], lengths[lengths < best_len - 1e-9]
            if not len(cands):
                continue
            m = len(cands)
            ok = self.shortcuts_ok(poly, clear, np.concatenate([np.full(m, lo), cands]),
                                   np.concatenate([cands, np.full(m, hi)]))
            feasible = ok[:m] & ok[m:]
            if feasible.any():
                k = int(np.argmin(np.where(feasible, lengths, np.inf)))
                best, best_len = int(cands[k]), float(lengths[k])
        return best


def resample(vertices: np.ndarray, spacing: float) -> np.ndarray:
    """Points along the polyline ``vertices`` (N, 2), at most ``spacing`` apart, its corners and ends included."""
    a, b = vertices[:-1], vertices[1:]
    lengths = np.linalg.norm(b - a, axis=1)
    counts = np.maximum(np.ceil(lengths / spacing - 1e-9).astype(np.int64), 1)
    seg = np.repeat(np.arange(len(a)), counts)
    t = (np.arange(len(seg)) - (np.cumsum(counts) - counts)[seg]) / counts[seg]
    return np.vstack([a[seg] + t[:, None] * (b - a)[seg], vertices[-1:]])


__all__ = ["PathSmoother", "resample"]
