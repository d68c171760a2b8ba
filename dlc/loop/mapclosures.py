"""``loop=mapclosures``: adapter over PRBonn's ``map_closures`` package (Gupta et al.,
"Effectively Detecting Loop Closures using Point Cloud Density Maps", ICRA 2024).

Each keyframe cloud becomes a ground-aligned bird's-eye density map with ORB features in a
Hamming-tree database; a query matches features and verifies by RANSAC. Score = number of
RANSAC inliers; yaw from the estimated ``target_T_source`` (source = candidate, target =
query), which is our ``query_T_cand`` convention. ``map_closures`` inserts the query into its
database while it searches, so :meth:`query` also inserts and :meth:`add` then only records.
``map_closures`` never matches a map against the 3 ids before it; the adapter spaces its map
ids by :data:`ID_STRIDE` so that only our exclusion applies (candidates at least
``min_time_gap_s`` older and ``min_travelled_m`` back along the trajectory, see
:mod:`dlc.loop.base`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dlc.errors import ConfigError
from dlc.geometry.se3 import yaw_of
from dlc.loop.base import LoopCandidate, LoopDetector

#: map id = database position x ID_STRIDE (map_closures skips ids within 3 of the query)
ID_STRIDE = 4


class MapClosuresDetector(LoopDetector):
    """See the module docstring. Parameters are ``map_closures.MapClosuresConfig``'s."""

    name = "mapclosures"

    def __init__(self, density_map_resolution: float = 0.5, density_threshold: float = 0.05,
                 hamming_distance_threshold: int = 50, inliers_threshold: int = 5,
                 num_candidates: int = 10, **base: Any):  # fmt: skip
        """``base``: :class:`~dlc.loop.base.LoopDetector`'s settings (``min_time_gap_s``,
        ``min_travelled_m``, ``min_points``, ``top_k``, ``sensor``, ``context_m``)."""
        super().__init__(**base)
        try:
            from map_closures.config import MapClosuresConfig
            from map_closures.map_closures import MapClosures
        except ImportError as exc:  # pragma: no cover - dependency of dlc
            raise ConfigError("loop=mapclosures needs the map-closures package") from exc
        self._mc = MapClosures(
            MapClosuresConfig(
                density_map_resolution=density_map_resolution,
                density_threshold=density_threshold,
                hamming_distance_threshold=hamming_distance_threshold,
                inliers_threshold=inliers_threshold,
            )
        )
        self.num_candidates = int(num_candidates)
        self._pos_of: dict[int, int] = {}  # keyframe id -> database position (map id)
        self._pending: dict[int, list] = {}

    def _insert(self, kf_id: int, points: np.ndarray) -> list:
        pos = len(self._pos_of) * ID_STRIDE
        self._pos_of[kf_id] = pos
        xyz = np.ascontiguousarray(points[:, :3], dtype=np.float64)
        return self._mc.get_top_k_closures(pos, xyz, self.num_candidates)

    def add(self, keyframe) -> None:
        kid = int(keyframe.id)
        if kid not in self._pos_of:
            pts = keyframe.cloud()
            if self._usable(pts):
                self._insert(kid, pts)
            else:
                self._skipped.add(kid)
        self._pending.pop(kid, None)
        self._record(keyframe)

    def _add(self, kf_id: int, points: np.ndarray) -> None:  # pragma: no cover - add() overrides
        self._insert(kf_id, points)

    def _query(
        self, kf_id: int, points: np.ndarray, k: int, n_searchable: int
    ) -> list[LoopCandidate]:
        if kf_id in self._pos_of:
            closures = self._pending.get(kf_id, [])
        else:
            closures = self._insert(kf_id, points)
            self._pending[kf_id] = closures
        id_at = {p: i for i, p in self._pos_of.items()}
        searchable = set(self.ids[:n_searchable])
        out = []
        for c in closures:
            other = c.source_id if c.target_id == self._pos_of[kf_id] else c.target_id
            cand = id_at.get(int(other))
            if cand is None or cand not in searchable:
                continue
            pose = np.asarray(c.pose)
            if c.source_id != other:  # pose maps the query into the candidate: invert yaw
                yaw = -float(yaw_of(pose))
            else:
                yaw = float(yaw_of(pose))
            out.append(LoopCandidate(cand, float(c.number_of_inliers), yaw))
        return out
