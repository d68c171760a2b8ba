"""Scan Context (Kim & Kim, IROS 2018), our own implementation.

Descriptor: a polar grid of ``num_rings`` rings (radial, up to ``max_range`` metres) by
``num_sectors`` sectors (azimuth), each bin holding the maximum point height (z plus
``lidar_height``, 0 where empty). Retrieval: the ring key (mean of each ring, rotation
invariant) shortlists ``num_candidates`` database entries with a kd-tree; each is compared by
the column-shift search of the cosine distance, which also gives the yaw
(``shift * 360 / num_sectors`` degrees). Score = 1 - distance.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dlc.loop.base import LoopCandidate, LoopDetector
from dlc.loop.index import GrowingIndex


def scan_context(
    points: np.ndarray,
    num_rings: int = 20,
    num_sectors: int = 60,
    max_range: float = 80.0,
    lidar_height: float = 2.0,
) -> np.ndarray:
    """Scan Context ``float32 (num_rings, num_sectors)`` of ``(N, 3+)`` points (sensor frame).

    Sector ``j`` covers azimuth ``[-pi + j*w, -pi + (j+1)*w)``, so rotating the scan by
    ``+k`` sectors rolls the descriptor by ``+k`` columns.
    """
    xyz = np.asarray(points)[:, :3].astype(np.float64)
    r = np.hypot(xyz[:, 0], xyz[:, 1])
    keep = (r < max_range) & (r > 0)
    xyz, r = xyz[keep], r[keep]
    az = np.arctan2(xyz[:, 1], xyz[:, 0])
    ring = np.minimum((r / max_range * num_rings).astype(np.int64), num_rings - 1)
    sector = np.floor((az + np.pi) / (2 * np.pi) * num_sectors).astype(np.int64) % num_sectors
    height = np.maximum(xyz[:, 2] + lidar_height, 0.0)
    desc = np.zeros(num_rings * num_sectors, dtype=np.float64)
    np.maximum.at(desc, ring * num_sectors + sector, height)
    return desc.reshape(num_rings, num_sectors).astype(np.float32)


def ring_key(desc: np.ndarray) -> np.ndarray:
    """Rotation-invariant ``(num_rings,)`` key: the mean of each ring."""
    return desc.mean(axis=1)


def sc_distance(query: np.ndarray, cands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column-shift cosine distance of a query descriptor ``(R, S)`` to candidates ``(M, R, S)``.

    Returns (distance ``(M,)`` in [0, 1], best shift ``(M,)`` in sectors): the shift ``s``
    minimises the distance between ``query`` and ``roll(cand, s)``, i.e. the query is the
    candidate rotated by ``+s`` sectors.
    """
    cands = np.asarray(cands, dtype=np.float64)
    if cands.ndim == 2:
        cands = cands[None]
    q = np.asarray(query, dtype=np.float64)
    n_sec = q.shape[1]
    shifts = np.arange(n_sec)
    # rolled[m, s, :, j] = cand[m, :, (j - s) % S]
    col_idx = (np.arange(n_sec)[None, :] - shifts[:, None]) % n_sec  # (S_shift, S)
    rolled = cands[:, :, col_idx]  # (M, R, S_shift, S)
    qn = np.linalg.norm(q, axis=0)  # (S,)
    cn = np.linalg.norm(rolled, axis=1)  # (M, S_shift, S)
    dot = np.einsum("rj,mrsj->msj", q, rolled)
    valid = (qn[None, None, :] > 0) & (cn > 0)
    cos = np.where(valid, dot / np.maximum(qn[None, None, :] * cn, 1e-12), 0.0)
    n_valid = valid.sum(axis=2)
    sim = np.where(n_valid > 0, cos.sum(axis=2) / np.maximum(n_valid, 1), 0.0)  # (M, S_shift)
    best = np.argmax(sim, axis=1)
    dist = 1.0 - sim[np.arange(len(cands)), best]
    return dist, best


def shift_to_yaw(shift: np.ndarray | int, num_sectors: int) -> np.ndarray:
    """Sector shift -> yaw in radians, wrapped to [-pi, pi)."""
    yaw = np.asarray(shift, dtype=np.float64) * 2 * np.pi / num_sectors
    return (yaw + np.pi) % (2 * np.pi) - np.pi


class ScanContextDetector(LoopDetector):
    """``loop=scancontext``: ring-key kd-tree shortlist, column-shift cosine re-ranking."""

    name = "scancontext"

    def __init__(self, num_rings: int = 20, num_sectors: int = 60, max_range: float = 80.0,
                 lidar_height: float = 2.0, num_candidates: int = 10, **base: Any):  # fmt: skip
        """Rings x sectors out to ``max_range`` metres, the sensor ``lidar_height`` metres above
        the ground; ``base``: :class:`~dlc.loop.base.LoopDetector`'s settings."""
        super().__init__(**base)
        self.num_rings, self.num_sectors = int(num_rings), int(num_sectors)
        self.max_range, self.lidar_height = float(max_range), float(lidar_height)
        self.num_candidates = int(num_candidates)
        self._descs: list[np.ndarray] = []
        self._index = GrowingIndex(self.num_rings)

    def describe(self, points: np.ndarray) -> np.ndarray:
        return scan_context(
            points, self.num_rings, self.num_sectors, self.max_range, self.lidar_height
        )

    def _add(self, kf_id: int, points: np.ndarray) -> None:
        desc = self.describe(points)
        self._descs.append(desc)
        self._index.add(ring_key(desc))

    def _add_empty(self, kf_id: int) -> None:
        desc = np.zeros((self.num_rings, self.num_sectors), dtype=np.float32)
        self._descs.append(desc)
        # An empty key far from any real one: never shortlisted ahead of a real keyframe.
        self._index.add(np.full(self.num_rings, 1e6, dtype=np.float32))

    def _query(
        self, kf_id: int, points: np.ndarray, k: int, n_searchable: int
    ) -> list[LoopCandidate]:
        desc = self.describe(points)
        idx, _ = self._index.search(ring_key(desc), max(self.num_candidates, k), n_searchable)
        idx = np.array([i for i in idx if self.ids[i] not in self._skipped], dtype=np.int64)
        if len(idx) == 0:
            return []
        dist, shift = sc_distance(desc, np.stack([self._descs[i] for i in idx]))
        yaw = shift_to_yaw(shift, self.num_sectors)
        return [
            LoopCandidate(self.ids[i], float(1.0 - d), float(y))
            for i, d, y in zip(idx, dist, yaw, strict=False)
        ]
