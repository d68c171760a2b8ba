"""One interface for every loop-closure detector (``loop=`` group).

A detector keeps a database of keyframes. The SLAM loop and the evaluation call, per new
keyframe, ``query(kf)`` (candidates among the database, outside the exclusion window of the
most recent ``exclude_recent`` keyframes) and then ``add(kf)``.

Keyframes are :class:`dlc.keyframes.Keyframe` objects; a detector reads ``id`` and the cloud
(:meth:`~dlc.keyframes.Keyframe.cloud`: the local map, else the scan, ``(N, 4)`` in the
keyframe's LiDAR frame); the pose (world_T_lidar) is not used by the detectors themselves.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from dlc.keyframes import Keyframe


class LoopCandidate(NamedTuple):
    """A detector's answer: database keyframe id, score (higher = more likely a loop) and the
    candidate's yaw in the query frame (radians; ``query_T_cand ~ rotz(yaw)``, the initial
    guess for scan-to-map ICP)."""

    candidate_id: int
    score: float
    yaw: float


class LoopDetector(ABC):
    """Base class: database bookkeeping, the exclusion window and the too-few-points guard.

    Args:
        exclude_recent: the most recent keyframes that may not be candidates.
        min_points: keyframes with fewer returns get no descriptor (never candidates, queries
            return ``[]``).
        top_k: how many candidates ``query`` returns at most.
        sensor: the recording's sensor config (``configs/sensor``). Every detector takes it:
            the ``loop=`` configs are factories (``_partial_``) called with ``sensor=``;
            detectors that do not project with it ignore it.
    """

    name = "base"

    def __init__(
        self,
        exclude_recent: int = 50,
        min_points: int = 100,
        top_k: int = 1,
        sensor: Mapping[str, Any] | None = None,
    ):
        self.sensor = sensor
        self.exclude_recent = int(exclude_recent)
        self.min_points = int(min_points)
        self.top_k = int(top_k)
        self.ids: list[int] = []  # database order (insertion)
        self._skipped: set[int] = set()

    def __len__(self) -> int:
        return len(self.ids)

    def _usable(self, pts: np.ndarray) -> bool:
        return len(pts) >= self.min_points

    def n_searchable(self) -> int:
        """Database entries outside the exclusion window (candidates for the next query)."""
        return max(len(self.ids) - self.exclude_recent, 0)

    def add(self, keyframe: Keyframe) -> None:
        """Insert a keyframe into the database."""
        pts = keyframe.cloud()
        if not self._usable(pts):
            self._skipped.add(int(keyframe.id))
            self._add_empty(int(keyframe.id))
        else:
            self._add(int(keyframe.id), pts)
        self.ids.append(int(keyframe.id))

    def query(self, keyframe: Keyframe, k: int | None = None) -> list[LoopCandidate]:
        """Best candidates for ``keyframe`` (not added), best first; ``[]`` when no database
        entry is outside the exclusion window or the keyframe has too few points."""
        k = self.top_k if k is None else int(k)
        pts = keyframe.cloud()
        if self.n_searchable() == 0 or not self._usable(pts):
            return []
        out = self._query(int(keyframe.id), pts, k)
        return sorted(out, key=lambda c: -c.score)[:k]

    # --- implementations -------------------------------------------------------------
    @abstractmethod
    def _add(self, kf_id: int, points: np.ndarray) -> None: ...

    def _add_empty(self, kf_id: int) -> None:
        """Called for a keyframe without a descriptor; keep database positions aligned."""
        raise NotImplementedError

    @abstractmethod
    def _query(self, kf_id: int, points: np.ndarray, k: int) -> list[LoopCandidate]: ...


class NoLoopDetector(LoopDetector):
    """``loop=none``: never proposes a candidate."""

    name = "none"

    def _add(self, kf_id: int, points: np.ndarray) -> None:
        pass

    def _add_empty(self, kf_id: int) -> None:
        pass

    def _query(self, kf_id: int, points: np.ndarray, k: int) -> list[LoopCandidate]:
        return []
