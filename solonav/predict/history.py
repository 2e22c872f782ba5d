"""From the simulator's people tracks (every 0.25 s) to model histories (every 0.4 s) and back to future points.

:class:`TrackHistory` keeps the recent tracks of every id it is given (anything with ``ids``, ``positions`` (N, 2)
and ``velocities`` (N, 2), e.g. :class:`solonav.sim.sensors.PeopleTracks`) and resamples them at the model's step:
the history of a person at time ``now`` is their position at ``now - (obs_len - 1 - k) * dt`` for k = 0..obs_len-1,
by linear interpolation between the two bracketing samples. Before a track's first sample the position is
extrapolated backwards at constant velocity (the tracker's velocity at that first sample) and after its last one
forwards; those padded points are marked False in the returned mask. Everything is vectorised over people.

:meth:`TrackHistory.predict` runs a :class:`~solonav.predict.predictor.Predictor` on those histories and returns
a :class:`Prediction`: world-frame future points per id with their absolute times, ready to be rasterised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solonav.predict.predictor import Predictor
from solonav.utils.validation import ConfigError, check_positive


@dataclass(frozen=True)
class Prediction:
    """Predicted futures of tracked people: ``points[i, k]`` is person ``ids[i]`` at time ``times[k]`` (world)."""

    ids: np.ndarray
    time: float
    times: np.ndarray
    points: np.ndarray
    current: np.ndarray
    history: np.ndarray
    mask: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)

    def points_for(self, ids: np.ndarray) -> np.ndarray:
        """The predicted points (len(ids), T, 2) in the order of ``ids`` (e.g. ``observation.people.ids``, the
        order of the feature layer's ``people``); an id without a prediction raises :class:`ConfigError`."""
        ids = np.asarray(ids).astype(np.int64).reshape(-1)
        order = np.argsort(self.ids)
        pos = np.searchsorted(self.ids[order], ids)
        pos = np.clip(pos, 0, max(len(self.ids) - 1, 0))
        if len(ids) and (not len(self.ids) or np.any(self.ids[order][pos] != ids)):
            missing = sorted(set(ids.tolist()) - set(self.ids.tolist()))
            raise ConfigError(f"no prediction for id(s) {missing}; update the history with those tracks first")
        return self.points[order[pos]] if len(ids) else np.zeros((0, len(self.times), 2))

    def at(self, times: np.ndarray | float) -> np.ndarray:
        """Positions (N, len(times), 2) at absolute ``times`` by linear interpolation of [current, points...].

        Times before :attr:`time` give the current position, after the horizon the last predicted point; e.g.
        ``pred.at(pred.time + 0.25 * np.arange(1, 20))`` resamples the forecast to the simulator's steps.
        """
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        knots = np.concatenate([[self.time], self.times])
        path = np.concatenate([self.current[:, None], self.points], axis=1)  # (N, K+1, 2)
        idx = np.clip(np.searchsorted(knots, times, side="right") - 1, 0, len(knots) - 2)
        frac = np.clip((times - knots[idx]) / (knots[idx + 1] - knots[idx]), 0.0, 1.0)
        return path[:, idx] + frac[None, :, None] * (path[:, idx + 1] - path[:, idx])


class TrackHistory:
    """Recent people tracks by id, resampled on demand at ``dt`` (see the module docstring).

    ``max_age`` (s): a person unseen for longer is forgotten. Samples older than the history span (plus one) are
    dropped, so memory stays bounded.
    """

    def __init__(self, obs_len: int = 8, dt: float = 0.4, max_age: float = 1.0) -> None:
        if not isinstance(obs_len, int) or obs_len < 2:
            raise ConfigError(f"history.obs_len must be an integer >= 2, got {obs_len!r}")
        self.obs_len = obs_len
        self.dt = check_positive("history.dt", dt)
        self.max_age = check_positive("history.max_age", max_age, allow_zero=True)
        self.reset()

    @classmethod
    def for_predictor(cls, predictor: Predictor, max_age: float = 1.0) -> TrackHistory:
        return cls(predictor.obs_len, predictor.dt, max_age)

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self._times = np.zeros(0)
        self._ids = np.zeros(0, dtype=np.int64)
        self._pos = np.zeros((0, 0, 2))  # (K samples, C ids, 2), NaN where an id was not seen
        self._vel = np.zeros((0, 0, 2))

    @property
    def span(self) -> float:
        return (self.obs_len - 1) * self.dt

    def update(self, time: float, tracks) -> None:
        """Add one tracker output (``ids``, ``positions``, ``velocities``) observed at ``time`` (s)."""
        time = float(time)
        if len(self._times) and time <= self._times[-1]:
            raise ConfigError(f"track times must increase: got {time} after {self._times[-1]}")
        ids = np.asarray(tracks.ids).astype(np.int64).reshape(-1)
        pos = np.asarray(tracks.positions, dtype=np.float64).reshape(-1, 2)
        vel = np.asarray(tracks.velocities, dtype=np.float64).reshape(-1, 2)
        if len(pos) != len(ids) or len(vel) != len(ids):
            raise ConfigError(f"tracks: {len(ids)} ids but {len(pos)} positions and {len(vel)} velocities")
        if len(np.unique(ids)) != len(ids):
            raise ConfigError(f"tracks: duplicate ids {ids.tolist()}")
        new = np.setdiff1d(ids, self._ids)
        if len(new):
            pad = np.full((len(self._times), len(new), 2), np.nan)
            self._ids = np.concatenate([self._ids, new])
            self._pos = np.concatenate([self._pos, pad], axis=1)
            self._vel = np.concatenate([self._vel, pad], axis=1)
        order = np.argsort(self._ids)
        self._ids, self._pos, self._vel = self._ids[order], self._pos[:, order], self._vel[:, order]
        col = np.searchsorted(self._ids, ids)
        row_p = np.full((1, len(self._ids), 2), np.nan)
        row_v = np.full((1, len(self._ids), 2), np.nan)
        row_p[0, col], row_v[0, col] = pos, vel
        self._times = np.append(self._times, time)
        self._pos = np.concatenate([self._pos, row_p])
        self._vel = np.concatenate([self._vel, row_v])
        self._prune(time)

    def _prune(self, now: float) -> None:
        seen = ~np.isnan(self._pos[..., 0])  # (K, C)
        last_seen = np.where(seen, self._times[:, None], -np.inf).max(axis=0)
        keep_ids = last_seen >= now - self.max_age - 1e-9
        # keep the newest sample at or before the history start, and everything after it
        before = np.flatnonzero(self._times <= now - self.span - self.max_age)
        first = before[-1] if len(before) else 0
        self._times = self._times[first:]
        self._pos, self._vel = self._pos[first:, keep_ids], self._vel[first:, keep_ids]
        self._ids = self._ids[keep_ids]

    def histories(self, time: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ids (N,), histories (N, obs_len, 2) at steps of ``dt`` ending at ``time``, mask (N, obs_len)).

        ``time`` defaults to the latest update. Only ids seen within ``max_age`` of ``time`` are returned.
        """
        if not len(self._times):
            return np.zeros(0, np.int64), np.zeros((0, self.obs_len, 2)), np.zeros((0, self.obs_len), bool)
        now = float(self._times[-1] if time is None else time)
        seen = ~np.isnan(self._pos[..., 0])  # (K, C)
        last_seen = np.where(seen, self._times[:, None], -np.inf).max(axis=0)
        cols = np.flatnonzero((last_seen >= now - self.max_age - 1e-9) & seen.any(axis=0))
        pos, vel, seen = self._pos[:, cols], self._vel[:, cols], seen[:, cols]
        times = self._times
        n_rows = len(times)
        rows = np.arange(n_rows)
        # per id and sample row: the latest seen row at or before it (-1: none), the earliest at or after (K: none)
        prev = np.maximum.accumulate(np.where(seen, rows[:, None], -1), axis=0)
        nxt = np.minimum.accumulate(np.where(seen, rows[:, None], n_rows)[::-1], axis=0)[::-1]
        first, last = nxt[0], prev[-1]  # (C,) first and last seen rows
        q = now - self.span + self.dt * np.arange(self.obs_len)  # (T,) query times, oldest first
        near = np.clip(np.searchsorted(times, q), 0, n_rows - 1)
        q = np.where(np.abs(times[near] - q) < 1e-9, times[near], q)  # snap to sample times
        r_le = np.searchsorted(times, q, side="right") - 1
        r_ge = np.searchsorted(times, q, side="left")
        lo = np.where(r_le[:, None] >= 0, prev[np.clip(r_le, 0, None)], -1)  # (T, C)
        hi = np.where(r_ge[:, None] < n_rows, nxt[np.clip(r_ge, None, n_rows - 1)], n_rows)
        mask = (lo >= 0) & (hi < n_rows)
        c = np.arange(len(cols))
        lo_c, hi_c = np.clip(lo, 0, n_rows - 1), np.clip(hi, 0, n_rows - 1)
        t_lo, t_hi = times[lo_c], times[hi_c]
        gap = t_hi - t_lo
        w = np.where(gap > 0, (q[:, None] - t_lo) / np.where(gap > 0, gap, 1.0), 0.0)
        out = pos[lo_c, c] + w[..., None] * (pos[hi_c, c] - pos[lo_c, c])  # (T, C, 2)
        # before the first sample: back-extrapolate at the first sample's velocity; after the last: forwards
        back = pos[first, c] + (q[:, None] - times[first])[..., None] * _velocity(vel[first, c])
        fwd = pos[last, c] + (q[:, None] - times[last])[..., None] * _velocity(vel[last, c])
        early = (q[:, None] < times[first][None])[..., None]
        out = np.where(mask[..., None], out, np.where(early, back, fwd))
        return self._ids[cols], np.transpose(out, (1, 0, 2)), mask.T

    def predict(self, predictor: Predictor, time: float | None = None) -> Prediction:
        """Histories at ``time`` (default: latest), fed to ``predictor``: a :class:`Prediction` of every id."""
        if predictor.obs_len != self.obs_len or abs(predictor.dt - self.dt) > 1e-9:
            raise ConfigError(f"predictor {predictor.name} wants obs_len {predictor.obs_len} at dt {predictor.dt} s, "
                              f"history keeps obs_len {self.obs_len} at dt {self.dt} s")
        ids, hist, mask = self.histories(time)
        now = float(self._times[-1] if time is None else time) if len(self._times) else 0.0
        points = predictor.predict(hist, mask)
        times = now + predictor.dt * np.arange(1, predictor.pred_len + 1)
        return Prediction(ids, now, times, points, hist[:, -1].copy() if len(hist) else np.zeros((0, 2)), hist,
                          mask)


def _velocity(v: np.ndarray) -> np.ndarray:
    """Tracker velocities (C, 2), with a missing (non-finite) one read as zero."""
    return np.where(np.isfinite(v), v, 0.0)
