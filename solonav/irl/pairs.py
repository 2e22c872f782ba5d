"""Pairs of samples with different labels, without materialising them: memory linear in the number of samples.

:func:`~solonav.irl.medirl.distinct_pairs` lists every pair (i < j) whose labels differ by more than ``min_gap``
(8000 samples: 32 M pairs, 1.5 GiB; 100 000: 5 G pairs). :class:`PairIndex` is that list, in the same
lexicographic order, as a function: ``len(index)`` and ``index[k]`` (k an int array) -> pairs [K, 2], so that
``index[rng.integers(len(index), size=K)]`` draws exactly what indexing the list did.

How: sort the labels and chain consecutive values within ``min_gap`` into groups. When no group spans more than
``min_gap``, two labels differ exactly when their groups do (float subtraction is monotone, so the spans bound
every difference inside a group and the gaps every difference across groups). Pairs may be confined to blocks
(the samples of one case); row i then pairs with the later members of its block outside its own group:
n_i = (#block members after i) - (#group members after i). Row offsets are a cumulative sum, the row of a pair
a binary search, and its column a binary search on (group member's block position - its rank in the group).
Where a group spans more than ``min_gap`` the relation is not transitive: rows are counted exactly in chunks
and a drawn row's columns enumerated (O(N) per draw).

:func:`concordant_pairs` counts, over all distinct pairs, those a score ranks right (the worse label with the
lower score) in O(N log^2 N) by counting inversions, instead of comparing every pair.
"""

from __future__ import annotations

import numpy as np

from solonav.utils.validation import ConfigError

_CHUNK = 2**22  # pair entries per block of the exact fallbacks


def label_groups(labels: np.ndarray, min_gap: float) -> tuple[np.ndarray, bool]:
    """Group id of every label (sorted values chained while consecutive ones are within ``min_gap``) and whether
    every group spans at most ``min_gap`` (then labels differ exactly when their groups do)."""
    labels = np.asarray(labels, dtype=float)
    if len(labels) == 0:
        return np.zeros(0, dtype=np.int64), True
    order = np.argsort(labels, kind="stable")
    ordered = labels[order]
    breaks = np.diff(ordered) > min_gap
    sorted_group = np.concatenate([[0], np.cumsum(breaks)])
    starts = np.flatnonzero(np.r_[True, breaks])
    ends = np.r_[starts[1:], len(ordered)] - 1
    exact = bool(np.all(ordered[ends] - ordered[starts] <= min_gap))
    groups = np.empty(len(labels), dtype=np.int64)
    groups[order] = sorted_group
    return groups, exact


def _positions(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For keys [N]: the members of each key in index order (a stable argsort), each index's position among its
    key's members, and the start of each index's key in the sorted order."""
    order = np.argsort(keys, kind="stable")
    ordered = keys[order]
    first = np.flatnonzero(np.r_[True, ordered[1:] != ordered[:-1]]) if len(keys) else np.zeros(0, np.int64)
    start_sorted = first[np.cumsum(np.r_[True, ordered[1:] != ordered[:-1]]) - 1] if len(keys) else first
    rank = np.empty(len(keys), dtype=np.int64)
    rank[order] = np.arange(len(keys)) - start_sorted
    start = np.empty(len(keys), dtype=np.int64)
    start[order] = start_sorted
    return order, rank, start


class PairIndex:
    """The pairs (i < j) with different labels (and, with ``blocks``, the same block), lexicographic, lazily.

    ``len(index)`` is the number of pairs; ``index[k]`` for an int or int array k gives pairs [..., 2] of sample
    indices, as ``distinct_pairs(labels)[k]`` would (with ``blocks``, as that list filtered to same-block pairs).
    ``members`` maps the rows' own indices to sample indices (a subset of the samples, e.g. first segments).
    """

    def __init__(self, labels: np.ndarray, *, min_gap: float = 1e-9, blocks: np.ndarray | None = None,
                 members: np.ndarray | None = None) -> None:
        labels = np.asarray(labels, dtype=float)
        n = len(labels)
        self.members = np.arange(n) if members is None else np.asarray(members, dtype=np.int64)
        self.labels, self.min_gap = labels, min_gap
        block = np.zeros(n, np.int64) if blocks is None else np.unique(np.asarray(blocks), return_inverse=True)[1]
        self.block = block.reshape(-1).astype(np.int64)
        groups, self.exact = label_groups(labels, min_gap)
        # Block positions: the members of each block in index order; pos[i] = i's place among its block's members.
        self.block_order, self.block_pos, self.block_start = _positions(self.block)
        block_size = np.bincount(self.block, minlength=int(self.block.max()) + 1 if n else 0)
        later_in_block = block_size[self.block] - 1 - self.block_pos
        if self.exact:
            pairs_of = np.stack([self.block, groups], axis=1) if n else np.zeros((0, 2), np.int64)
            sub = np.unique(pairs_of, axis=0, return_inverse=True)[1].reshape(-1).astype(np.int64)  # (block, group)
            self.sub_order, self.sub_rank, self.sub_start = _positions(sub)
            counts = later_in_block - (np.bincount(sub)[sub] - 1 - self.sub_rank) if n else np.zeros(0, np.int64)
            # Searchable key of each (block, group) member, in member order: sub id * span + (block pos - rank).
            self._span = 2 * n + 2
            w = self.block_pos[self.sub_order] - self.sub_rank[self.sub_order]
            self._keys = sub[self.sub_order] * self._span + w
            self._sub = sub
        else:
            counts = self._exact_counts()
        self.ends = np.cumsum(counts)

    def _exact_counts(self) -> np.ndarray:
        """Per row, the later members of its block whose labels differ (chunks of rows, bounded memory)."""
        n = len(self.labels)
        counts = np.zeros(n, dtype=np.int64)
        rows = max(1, _CHUNK // max(n, 1))
        for first in range(0, n, rows):
            i = np.arange(first, min(n, first + rows))
            later = np.arange(n)[None, :] > i[:, None]
            differ = np.abs(self.labels[i, None] - self.labels[None, :]) > self.min_gap
            counts[i] = (later & differ & (self.block[i, None] == self.block[None, :])).sum(axis=1)
        return counts

    def __len__(self) -> int:
        return int(self.ends[-1]) if len(self.ends) else 0

    def __getitem__(self, k) -> np.ndarray:
        k = np.asarray(k, dtype=np.int64)
        flat = k.reshape(-1)
        if len(flat) and (flat.min() < -len(self) or flat.max() >= len(self)):
            raise IndexError(f"pair index out of range for {len(self)} pairs")
        flat = np.where(flat < 0, flat + len(self), flat)
        row = np.searchsorted(self.ends, flat, side="right")
        t = flat - np.r_[0, self.ends[:-1]][row]  # the pair's place in its row
        col = self._columns_exact(row, t) if self.exact else self._columns_scan(row, t)
        pairs = np.stack([self.members[row], self.members[col]], axis=-1)
        return pairs.reshape(*k.shape, 2)

    def _columns_exact(self, row: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Column of the t-th pair of each row: the t-th later block member outside the row's (block, group)."""
        rank = self.sub_rank[row]
        w_row = self.block_pos[row] - rank
        skipped = np.searchsorted(self._keys, self._sub[row] * self._span + w_row + t, side="right") \
            - (self.sub_start[row] + rank + 1)
        place = self.block_pos[row] + 1 + t + skipped
        return self.block_order[self.block_start[row] + place]

    def _columns_scan(self, row: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The same by enumerating each drawn row (the fallback where groups do not decide the relation)."""
        n = len(self.labels)
        out = np.empty(len(row), dtype=np.int64)
        for q, (i, rank) in enumerate(zip(row.tolist(), t.tolist(), strict=True)):
            j = np.arange(i + 1, n)
            ok = (np.abs(self.labels[j] - self.labels[i]) > self.min_gap) & (self.block[j] == self.block[i])
            out[q] = j[ok][rank]
        return out

    def to_array(self) -> np.ndarray:
        """Every pair [len, 2] (materialised: for small sets and tests)."""
        return self[np.arange(len(self))].reshape(-1, 2)


def ranking_pair_index(samples: list, pairing: str = "all", min_gap: float = 1e-9) -> PairIndex:
    """:func:`~solonav.irl.medirl.ranking_pairs` as a :class:`PairIndex` (same pairs, same order)."""
    from solonav.irl.medirl import pairing_scope

    kept, within_case = pairing_scope(samples, pairing)
    labels = np.array([samples[k].svcr for k in kept], dtype=float)
    blocks = np.array([samples[k].case for k in kept]) if within_case else None
    return PairIndex(labels, min_gap=min_gap, blocks=blocks, members=kept)


def _strict_inversions(values: np.ndarray) -> int:
    """#{a < b: values[a] > values[b]} for non-negative ints, by a bottom-up merge sort (vectorised levels)."""
    v = np.asarray(values, dtype=np.int64).copy()
    n = len(v)
    span = int(v.max()) + 2 if n else 1
    total, width, pos = 0, 1, np.arange(n)
    while width < n:
        block = pos // width
        pair = block // 2
        keys = pair * span + v
        left = (block % 2) == 0
        left_keys = keys[left]  # sorted: pairs in order, each left block sorted
        right_pair = pair[~left]
        above = np.searchsorted(left_keys, right_pair * span + span, side="left")
        upto = np.searchsorted(left_keys, keys[~left], side="right")
        total += int((above - upto).sum())
        v = np.sort(keys) - (pos // (2 * width)) * span
        width *= 2
    return total


def concordant_pairs(scores: np.ndarray, labels: np.ndarray, min_gap: float = 1e-9) -> tuple[int, int]:
    """(right, total) over all pairs whose labels differ by more than ``min_gap``: right counts those in which the
    worse (higher) label has the strictly lower score, exactly as ``pair_accuracy(scores, labels,
    distinct_pairs(labels))`` does, without enumerating the pairs."""
    scores, labels = np.asarray(scores, dtype=float), np.asarray(labels, dtype=float)
    if len(scores) != len(labels):
        raise ConfigError(f"scores ({len(scores)}) and labels ({len(labels)}) must have the same length")
    groups, exact = label_groups(labels, min_gap)
    if not exact or not np.all(np.isfinite(scores)):
        return _concordant_chunked(scores, labels, min_gap)
    n = len(labels)
    sizes = np.bincount(groups) if n else np.zeros(0, np.int64)
    total = n * (n - 1) // 2 - int((sizes * (sizes - 1) // 2).sum())
    # Better groups first, scores ascending inside a group: a right pair is a strict inversion of the scores.
    ranks = np.unique(scores, return_inverse=True)[1].reshape(-1)
    order = np.lexsort((ranks, groups))
    return _strict_inversions(ranks[order]), total


def _concordant_chunked(scores: np.ndarray, labels: np.ndarray, min_gap: float) -> tuple[int, int]:
    n = len(labels)
    right = total = 0
    rows = max(1, _CHUNK // max(n, 1))
    for first in range(0, n, rows):
        i = np.arange(first, min(n, first + rows))
        later = np.arange(n)[None, :] > i[:, None]
        differ = later & (np.abs(labels[i, None] - labels[None, :]) > min_gap)
        worse_is_i = labels[i, None] > labels[None, :]
        r_worse = np.where(worse_is_i, scores[i, None], scores[None, :])
        r_better = np.where(worse_is_i, scores[None, :], scores[i, None])
        right += int((differ & (r_worse < r_better)).sum())
        total += int(differ.sum())
    return right, total
