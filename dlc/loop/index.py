"""A growing k-nearest-neighbour index over descriptors, for retrieval in a keyframe database.

A kd-tree over the bulk of the database plus a small brute-force tail of recent additions;
the tree is rebuilt when the tail grows past a fraction of it, so a query costs
``O(log N + tail)`` and inserts are amortised ``O(log N)``. Only the first ``n_searchable``
entries (the detector's searchable prefix: old enough in time and distance travelled) are
ever returned.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class GrowingIndex:
    """kNN over ``float32 (D,)`` vectors in insertion order (Euclidean distance)."""

    def __init__(self, dim: int, rebuild_fraction: float = 0.25, min_tail: int = 64):
        self.dim = int(dim)
        self.rebuild_fraction = float(rebuild_fraction)
        self.min_tail = int(min_tail)
        self._data = np.zeros((0, self.dim), dtype=np.float32)
        self._n = 0
        self._tree: cKDTree | None = None
        self._tree_n = 0

    def __len__(self) -> int:
        return self._n

    def add(self, vec: np.ndarray) -> None:
        vec = np.asarray(vec, dtype=np.float32).reshape(self.dim)
        if self._n == len(self._data):
            grown = np.zeros((max(16, 2 * len(self._data)), self.dim), dtype=np.float32)
            grown[: self._n] = self._data[: self._n]
            self._data = grown
        self._data[self._n] = vec
        self._n += 1

    def vectors(self, n: int | None = None) -> np.ndarray:
        return self._data[: self._n if n is None else n]

    def search(self, vec: np.ndarray, k: int, n_searchable: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest among the first ``n_searchable`` entries: (indices, distances)."""
        n_searchable = min(int(n_searchable), self._n)
        if n_searchable <= 0:
            return np.zeros(0, np.int64), np.zeros(0)
        tail = n_searchable - self._tree_n
        if tail < 0 or tail > max(self.min_tail, self.rebuild_fraction * self._tree_n):
            self._tree = cKDTree(self._data[:n_searchable].astype(np.float64))
            self._tree_n = n_searchable
            tail = 0
        vec = np.asarray(vec, dtype=np.float64).reshape(self.dim)
        idx_parts, dist_parts = [], []
        if self._tree is not None and self._tree_n > 0:
            kk = min(k, self._tree_n)
            d, i = self._tree.query(vec, k=kk)
            idx_parts.append(np.atleast_1d(i).astype(np.int64))
            dist_parts.append(np.atleast_1d(d))
        if tail > 0:
            t = self._data[self._tree_n : n_searchable].astype(np.float64)
            d = np.linalg.norm(t - vec, axis=1)
            idx_parts.append(np.arange(self._tree_n, n_searchable, dtype=np.int64))
            dist_parts.append(d)
        idx = np.concatenate(idx_parts)
        dist = np.concatenate(dist_parts)
        order = np.argsort(dist, kind="stable")[:k]
        return idx[order], dist[order]
