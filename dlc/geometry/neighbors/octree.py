"""Octree neighbour-search backend (``backend="octree"``), wrapping the native ``dlc._octree``.

The C++ core (``native/octree``) follows Behley et al., ICRA 2015: points are stored once,
reordered so that every octant is a contiguous index range, and a radius search skips octants
that miss the query ball, stops when the ball lies inside the octant just searched, and takes
a whole octant without distance tests when the ball contains it. The two-scale sampling of
Denoise-Net is one traversal per query for all radii; with the shortcuts it never touches
the points of octants that lie wholly inside a ball. Queries run on ``workers`` std::threads;
results depend on the seed only, never on the thread count.

"Within r" is ``sqrt(dx² + dy² + dz²) <= r`` evaluated in float64 exactly like numpy, so radius
results are the same index sets as a brute-force numpy check.
"""

from __future__ import annotations

import numpy as np

from dlc.errors import ConfigError
from dlc.geometry.neighbors.base import NeighborIndex, _xyz, as_rng

try:
    from dlc import _octree
except ImportError as exc:  # the package was installed without compiling native/octree
    _octree = None
    _IMPORT_ERROR: ImportError | None = exc
else:
    _IMPORT_ERROR = None


class NativeModuleMissing(ConfigError, ImportError):
    """The compiled ``dlc._octree`` module is not importable (a ConfigError and an ImportError)."""


def available() -> bool:
    """True when the native octree module is importable."""
    return _octree is not None


def _require_native():
    if _octree is None:
        raise NativeModuleMissing(
            "neighbour-search backend 'octree' needs the compiled module dlc._octree, which "
            f"failed to import ({_IMPORT_ERROR}). Rebuild it with `make setup` or "
            "`pip install -e .` (needs a C++17 compiler; CMake comes from PyPI), or select "
            "the pure-Python fallback: geometry/neighbors=kdtree (backend='kdtree')."
        )
    return _octree


def _threads(workers: int) -> int:
    if workers == 0 or workers < -1:
        raise ConfigError(f"workers must be >= 1 or -1 (all cores), got {workers}")
    return 0 if workers == -1 else int(workers)


class OctreeIndex(NeighborIndex):
    """Native octree backend.

    ``bucket_size``: most points in a leaf octant; ``min_extent``: octants whose side is at most
    this (metres) are not split further; ``workers``: query threads (-1: all cores).
    """

    def __init__(
        self,
        points: np.ndarray,
        bucket_size: int = 16,
        min_extent: float = 0.0,
        workers: int = -1,
    ):
        native = _require_native()
        if bucket_size < 1:
            raise ConfigError(f"bucket_size must be >= 1, got {bucket_size}")
        if not min_extent >= 0:
            raise ConfigError(f"min_extent must be >= 0 metres, got {min_extent}")
        self.points = _xyz(points, "points")
        if not np.isfinite(self.points).all():
            raise ValueError("points contain NaN or inf coordinates")
        self.threads = _threads(workers)
        self.tree = native.Octree(self.points, int(bucket_size), float(min_extent))

    def _queries(self, queries: np.ndarray) -> tuple[np.ndarray, bool]:
        q = _xyz(queries, "queries")
        if not np.isfinite(q).all():
            bad = int(np.flatnonzero(~np.isfinite(q).all(axis=1))[0])
            raise ValueError(f"query {bad} has a NaN or inf coordinate: {q[bad].tolist()}")
        # the indexed points themselves: process them in octree order for free
        same = q.shape == self.points.shape and (q is self.points or np.array_equal(q, self.points))
        return q, bool(same)

    def radius(self, queries: np.ndarray, r: float) -> list[np.ndarray]:
        """Indices (sorted, ``int64``) of all points within ``r`` of each query."""
        offsets, indices = self.radius_csr(queries, r)
        if len(offsets) == 1:
            return []
        return np.split(indices, offsets[1:-1])

    def radius_csr(self, queries: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """Radius search as CSR: ``offsets int64 (Q+1,)`` and sorted ``indices`` per query."""
        if not r >= 0:
            raise ValueError(f"radius must be >= 0, got {r}")
        q, same = self._queries(queries)
        return self.tree.radius(q, float(r), True, same, self.threads)

    def radius_count(self, queries: np.ndarray, r: float | np.ndarray) -> np.ndarray:
        """Number of points within ``r`` (scalar or ``(Q,)`` metres) of each query, ``int64``.

        Octants inside a ball are counted whole, so no index lists are built.
        """
        q, same = self._queries(queries)
        rr = np.asarray(r, dtype=np.float64)
        if rr.ndim == 0:
            if not rr >= 0:
                raise ValueError(f"radius must be >= 0, got {r}")
            return self.tree.count(q, float(rr), same, self.threads)
        rr = np.ascontiguousarray(np.broadcast_to(rr, (len(q),)))
        if not (rr >= 0).all():
            raise ValueError("radii must be >= 0 (and not NaN)")
        return self.tree.count_each(q, rr, same, self.threads)

    count = radius_count

    def knn(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, k)`` distances (ascending) and indices of the ``k`` nearest points.

        ``k`` larger than the cloud repeats the farthest point, so shapes stay dense.
        """
        kk = self._knn_count(k)
        q, same = self._queries(queries)
        d, i = self.tree.knn(q, kk, np.inf, same, self.threads)
        if kk < k:
            d = np.concatenate([d, np.repeat(d[:, -1:], k - kk, 1)], 1)
            i = np.concatenate([i, np.repeat(i[:, -1:], k - kk, 1)], 1)
        return d, i

    def _bounded_knn(self, queries: np.ndarray, k: int, r: float) -> tuple[np.ndarray, np.ndarray]:
        q, same = self._queries(queries)
        return self.tree.knn(q, int(k), float(r), same, self.threads)

    def _sample_radii(self, queries, radii, ks, rng, max_candidates, with_counts, *,
                      nearest_cap: int | None = None):  # fmt: skip
        """Random neighbours at several radii from one native traversal per query.

        Same contract as :meth:`NeighborIndex.sample_two_radii`, but exact: draws are
        uniform over the whole ball (without replacement; fewer than ``k`` points are
        repeated cyclically in random order; an empty ball gives the nearest point), which
        the kd-tree approximates with density levels. ``max_candidates`` only caps the
        counts of ``return_counts`` (``int64 (Q, len(radii))``, points inside each ball,
        capped at ``max(max_candidates, max(ks))`` like the kd-tree). ``nearest_cap=C``
        restricts the draw to the ``max(C, k)`` nearest points inside the largest ball (the
        kd-tree's semantics before density levels). The draw depends on ``rng`` only, not on
        the thread count.
        """
        if nearest_cap is not None and nearest_cap < 1:
            raise ValueError(f"nearest_cap must be >= 1 or None, got {nearest_cap}")
        q, same = self._queries(queries)
        seed = int(as_rng(rng).integers(0, 2**63))
        cap = 0 if nearest_cap is None else int(nearest_cap)
        count_cap = int(min(max(max_candidates, max(ks)), len(self))) if with_counts else 0
        res = self.tree.sample(
            q,
            [float(r) for r in radii],
            [int(k) for k in ks],
            seed,
            cap,
            same,
            self.threads,
            count_cap,
        )
        if with_counts:
            samples, counts = res
            return list(samples), counts
        return res, None
