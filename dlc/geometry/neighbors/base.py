"""The neighbour-search interface (:class:`NeighborIndex`) and the sampling shared by backends.

- ``radius(queries, r)``: all neighbours within ``r`` metres (ragged),
- ``knn(queries, k)``: the ``k`` nearest neighbours (distances, indices),
- ``sample_within(queries, r, k, rng)``: ``k`` random neighbours within ``r``, padded by
  repetition when fewer exist, as a dense ``int64 (Q, k)`` array,
- ``sample_two_radii(queries, (r_s, r_l), (k_s, k_l), rng)``: both scales from one search.

Distances are Euclidean in the frame of the indexed points (metres).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Default cap on the candidates considered by the sampling queries (nearest first).
DEFAULT_MAX_CANDIDATES = 48


def as_rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    """A ``numpy`` generator from a generator, a seed or None (fresh entropy)."""
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(rng)


def _xyz(points: np.ndarray, what: str) -> np.ndarray:
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] < 3:
        raise ValueError(f"{what} must be (N, >=3) points, got shape {pts.shape}")
    return np.ascontiguousarray(pts[:, :3], dtype=np.float64)


def sample_from_candidates(
    idx: np.ndarray, valid: np.ndarray, k: int, fallback: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Pick ``k`` random entries per row among the ``valid`` candidates of ``idx`` ``(Q, K)``.

    Without replacement when a row has >= ``k`` valid candidates; otherwise all of them,
    repeated cyclically (in random order) up to ``k``. Rows without any valid candidate get
    ``fallback`` (``(Q,)``, e.g. the nearest point). Returns ``int64 (Q, k)``.
    """
    q, kk = idx.shape
    if q == 0:
        return np.zeros((0, k), dtype=np.int64)
    keys = rng.random((q, kk), dtype=np.float32)
    keys[~valid] = np.inf  # invalid candidates sort last
    if k < kk:  # only the k smallest keys matter: partition, then order those k
        part = np.argpartition(keys, k - 1, axis=1)[:, :k]
        order = np.take_along_axis(part, np.argsort(np.take_along_axis(keys, part, 1), 1), 1)
    else:
        order = np.argsort(keys, axis=1)
    count = valid.sum(axis=1)
    pos = np.arange(k)[None, :] % np.maximum(count, 1)[:, None]  # cyclic padding
    picked_col = np.take_along_axis(order, pos, axis=1)
    out = np.take_along_axis(idx, picked_col, axis=1).astype(np.int64)
    empty = count == 0
    if empty.any():
        out[empty] = fallback[empty, None]
    return out


class NeighborIndex:
    """Interface every neighbour-search backend implements (see the module docstring)."""

    points: np.ndarray  #: ``float64 (N, 3)`` indexed points

    def __len__(self) -> int:
        return len(self.points)

    def _knn_count(self, k: int) -> int:
        """Validated ``k`` capped at the cloud size (``knn`` repeats the farthest point)."""
        if k < 1:
            raise ValueError(f"k must be >= 1, got {k}")
        if len(self) == 0:
            raise ValueError("knn on an empty index")
        return min(int(k), len(self))

    def radius(self, queries: np.ndarray, r: float) -> list[np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def knn(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def _bounded_knn(self, queries: np.ndarray, k: int, r: float) -> tuple[np.ndarray, np.ndarray]:
        """``k`` nearest within ``r``: distances (inf when missing) and indices (``len`` when
        missing). Backends may override with a faster native query."""
        d, i = self.knn(queries, k)
        miss = d > r
        d = np.where(miss, np.inf, d)
        i = np.where(miss, len(self), i)
        return d, i

    def sample_within(
        self,
        queries: np.ndarray,
        r: float,
        k: int,
        rng: np.random.Generator | int | None = None,
        max_candidates: int = DEFAULT_MAX_CANDIDATES,
    ) -> np.ndarray:
        """``k`` random neighbours within ``r`` per query, ``int64 (Q, k)``.

        Sampling is among the ``max_candidates`` nearest points inside the ball; fewer than
        ``k`` are padded by repetition; an empty ball yields the nearest point.
        """
        return self.sample_two_radii(queries, (r,), (k,), rng, max_candidates)[0]

    def sample_two_radii(
        self,
        queries: np.ndarray,
        radii: Sequence[float],
        ks: Sequence[int],
        rng: np.random.Generator | int | None = None,
        max_candidates: int = DEFAULT_MAX_CANDIDATES,
        return_counts: bool = False,
        **options,
    ) -> list[np.ndarray] | tuple[list[np.ndarray], np.ndarray]:
        """Random neighbours at several radii from one search; ``int64 (Q, k_s)`` per radius.

        With ``return_counts`` also ``int64 (Q, len(radii))``: points inside each ball,
        capped at ``max_candidates`` (a cheap density feature). ``options`` are the
        backend's own (the octree's ``nearest_cap``).

        The search returns the ``max_candidates`` nearest points inside the largest ball.
        Where a ball holds more than that (dense regions), the candidates would only cover
        its core, so those rows are re-sampled from nested random subsets of the cloud
        (fractions 1/4, 1/16, ...; built once, seeded): sampling stays uniform over the
        whole ball while every query touches at most ``max_candidates`` points per level.
        """
        if len(radii) != len(ks) or not radii:
            raise ValueError(f"radii {radii} and ks {ks} must be non-empty and equally long")
        if any(not r > 0 for r in radii) or any(k < 1 for k in ks):
            raise ValueError(f"radii must be > 0 and ks >= 1, got {radii}, {ks}")
        if len(self) == 0:
            raise ValueError("cannot sample neighbours from an empty index")
        out, counts = self._sample_radii(
            queries, radii, ks, rng, max_candidates, return_counts, **options
        )
        return (out, counts) if return_counts else out

    def _sample_radii(self, queries, radii, ks, rng, max_candidates, with_counts):
        """The sampling behind :meth:`sample_two_radii` (validated arguments); returns the
        samples per radius and the counts (computed either way here)."""
        q = _xyz(queries, "queries")
        gen = as_rng(rng)
        kk = int(min(max(max_candidates, max(ks)), len(self)))
        d, i = self._bounded_knn(q, kk, max(radii))
        nearest = i[:, 0].copy()
        if (nearest == len(self)).any():  # no point inside the largest ball: use the nearest
            _, nn = self.knn(q, 1)
            nearest = np.where(nearest == len(self), nn[:, 0], nearest)
        out = []
        counts = []
        for r, k in zip(radii, ks, strict=True):
            valid = d <= r
            counts.append(valid.sum(1))
            picked = sample_from_candidates(i, valid, k, nearest, gen)
            rows = np.flatnonzero(valid[:, -1]) if kk == max_candidates else np.zeros(0, int)
            level = 1
            while rows.size:
                sub = self._subset(level)
                if sub is None or len(sub[0]) < kk:
                    break
                index, ids = sub
                d2, i2 = index._bounded_knn(q[rows], kk, r)
                v2 = d2 <= r
                enough = v2.sum(1) >= k
                p2 = sample_from_candidates(i2, v2, k, np.zeros(len(rows), np.int64), gen)
                picked[rows[enough]] = ids[p2[enough]]
                rows = rows[enough & v2[:, -1]]  # still saturated: go sparser
                level += 1
            out.append(picked)
        return out, np.stack(counts, axis=1).astype(np.int64)

    def _subset(self, level: int) -> tuple[NeighborIndex, np.ndarray] | None:
        """Index over a seeded random ``4**-level`` subset of the points, and its point ids."""
        cache = self.__dict__.setdefault("_subsets", {})
        if level not in cache:
            n = len(self) // 4**level
            if n < 1:
                cache[level] = None
            else:
                ids = np.sort(np.random.default_rng(level).choice(len(self), n, replace=False))
                cache[level] = (self._make_subindex(self.points[ids]), ids)
        return cache[level]

    def _make_subindex(self, points: np.ndarray) -> NeighborIndex:
        return type(self)(points)
