"""scipy ``cKDTree`` neighbour-search backend (``backend="kdtree"``)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from dlc.geometry.neighbors.base import NeighborIndex, _xyz


class KDTreeIndex(NeighborIndex):
    """scipy ``cKDTree`` backend. ``workers`` threads per query (-1: all cores)."""

    def __init__(self, points: np.ndarray, leafsize: int = 16, workers: int = -1):
        self.points = _xyz(points, "points")
        self.workers = workers
        self.leafsize = leafsize
        self.tree = cKDTree(
            self.points, leafsize=leafsize, balanced_tree=False, compact_nodes=False
        )

    def _make_subindex(self, points: np.ndarray) -> NeighborIndex:
        return KDTreeIndex(points, self.leafsize, self.workers)

    def radius(self, queries: np.ndarray, r: float) -> list[np.ndarray]:
        """Indices (sorted, ``int64``) of all points within ``r`` of each query."""
        q = _xyz(queries, "queries")
        lists = self.tree.query_ball_point(q, r, workers=self.workers, return_sorted=True)
        return [np.asarray(x, dtype=np.int64) for x in lists]

    def radius_count(self, queries: np.ndarray, r: float | np.ndarray) -> np.ndarray:
        """Number of points within ``r`` (scalar or ``(Q,)``) of each query (vectorised)."""
        q = _xyz(queries, "queries")
        rr = np.broadcast_to(np.asarray(r, dtype=np.float64), (len(q),))
        counts = self.tree.query_ball_point(q, rr, workers=self.workers, return_length=True)
        return np.asarray(counts, dtype=np.int64)

    def knn(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, k)`` distances (ascending) and indices of the ``k`` nearest points.

        ``k`` larger than the cloud repeats the farthest point, so shapes stay dense.
        """
        kk = self._knn_count(k)
        q = _xyz(queries, "queries")
        d, i = self.tree.query(q, k=kk, workers=self.workers)
        d = np.asarray(d).reshape(len(q), kk)
        i = np.asarray(i, dtype=np.int64).reshape(len(q), kk)
        if kk < k:
            d = np.concatenate([d, np.repeat(d[:, -1:], k - kk, 1)], 1)
            i = np.concatenate([i, np.repeat(i[:, -1:], k - kk, 1)], 1)
        return d, i

    def _bounded_knn(self, queries: np.ndarray, k: int, r: float) -> tuple[np.ndarray, np.ndarray]:
        d, i = self.tree.query(queries, k=k, distance_upper_bound=r, workers=self.workers)
        return np.asarray(d).reshape(len(queries), k), np.asarray(i, np.int64).reshape(
            len(queries), k
        )
