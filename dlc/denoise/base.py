"""The one denoiser interface: ``denoiser(points, origin=None) -> DenoiseResult``."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


@dataclass
class DenoiseResult:
    """Output of a denoiser for an ``(N, C)`` input cloud.

    ``points``: the cleaned cloud ``(K, C)`` (kept points, possibly moved; extra columns such
    as intensity pass through); ``kept``: ``bool (N,)`` mask of input points that survive;
    ``score``: optional ``float32 (N,)`` outlier score (higher = more likely noise);
    ``seconds``: wall time of the filter.
    """

    points: np.ndarray
    kept: np.ndarray
    score: np.ndarray | None = None
    seconds: float = 0.0


class Denoiser(ABC):
    """Base class. Subclasses implement :meth:`filter` on finite ``(N, C>=3)`` points in a
    frame with the sensor at the origin, returning ``(kept mask, moved xyz or None,
    score or None)``. :meth:`__call__` handles empty clouds, NaN/inf rows (never kept),
    shifting by ``origin`` (the sensor position in the points' frame) and timing."""

    name = "base"

    @abstractmethod
    def filter(
        self, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]: ...

    def __call__(self, points: np.ndarray, origin: np.ndarray | None = None) -> DenoiseResult:
        pts = np.asarray(points)
        if pts.ndim != 2 or pts.shape[1] < 3:
            raise ValueError(f"{self.name}: expected (N, >=3) points, got shape {pts.shape}")
        n = len(pts)
        t0 = time.perf_counter()
        finite = np.isfinite(pts[:, :3]).all(axis=1)
        kept = np.zeros(n, dtype=bool)
        score = None
        out = pts.copy()
        if finite.any():
            sub = pts[finite].copy()
            o = np.zeros(3) if origin is None else np.asarray(origin, dtype=np.float64)
            sub[:, :3] = (sub[:, :3] - o).astype(sub.dtype)
            keep, moved, s = self.filter(sub)
            kept[finite] = keep
            if moved is not None:
                out[finite, :3] = (moved + o).astype(pts.dtype)
            if s is not None:
                score = np.full(n, np.inf, np.float32)
                score[finite] = s
        return DenoiseResult(out[kept], kept, score, time.perf_counter() - t0)


class NoDenoiser(Denoiser):
    """Keeps every (finite) point unchanged (``denoiser=none``)."""

    name = "none"

    def filter(self, points):
        return np.ones(len(points), dtype=bool), None, None
