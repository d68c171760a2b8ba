"""Loop-closure ground truth from poses: by distance and by overlap (OverlapNet), with yaw.

Conventions: poses are ``world_T_lidar`` ``float64 (N, 4, 4)``; times in seconds. The
relative yaw of a (query, candidate) pair is ``yaw_of(inverse(pose_q) @ pose_c)`` in radians,
i.e. the candidate's heading in the query frame: a scan rotated by ``+yaw`` about z relative to
the candidate has relative yaw ``+yaw``. A revisit is *opposite-direction* when
``|yaw| > 90 deg``, else *same-direction*.

A candidate is only ever a positive when it is older than the query by more than
``min_time_gap`` seconds and more than ``min_travelled_m`` metres back along the keyframe
trajectory (:func:`dlc.loop.base.travelled_m`); the defaults are the detectors' candidate
exclusion (:data:`dlc.loop.base.MIN_TIME_GAP_S`, :data:`~dlc.loop.base.MIN_TRAVELLED_M`),
so a pair a detector may not propose is never a positive.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from dlc.cache import save_npz_atomic
from dlc.geometry.se3 import inverse
from dlc.loop.base import MIN_TIME_GAP_S, MIN_TRAVELLED_M, travelled_m
from dlc.loop.overlap import overlap, relative_yaw
from dlc.loop.range_image import RangeProjection


@dataclass
class LoopGroundTruth:
    """Per-keyframe loop ground truth of one sequence.

    Attributes:
        ids: keyframe ids (frame indices), ``int64 (N,)``.
        poses: ``float64 (N, 4, 4)`` world_T_lidar of the keyframes.
        times: keyframe times, seconds.
        max_distance: a candidate within this distance (metres) is a true loop.
        min_time_gap: candidates must be older than the query by more than this (seconds).
        min_travelled_m: and more than this far back along the trajectory (metres).
        positives: per query, the indices (into ``ids``) of its true loop candidates.
        overlaps: optional ``{(query, cand): overlap}`` for pairs whose overlap was computed.
    """

    ids: np.ndarray
    poses: np.ndarray
    times: np.ndarray
    max_distance: float = 4.0
    min_time_gap: float = MIN_TIME_GAP_S
    min_travelled_m: float = MIN_TRAVELLED_M
    positives: list[np.ndarray] = field(default_factory=list)
    overlaps: dict[tuple[int, int], float] = field(default_factory=dict)

    @property
    def has_loop(self) -> np.ndarray:
        """``bool (N,)``: the query has at least one true loop candidate."""
        return np.array([len(p) > 0 for p in self.positives], dtype=bool)

    def is_true(self, query: int, cand: int) -> bool:
        """Whether keyframe ``cand`` is a true loop for ``query`` (indices into ``ids``)."""
        return bool(np.isin(cand, self.positives[query]))

    def yaw(self, query: int, cand: int) -> float:
        """Ground-truth relative yaw of a pair (radians)."""
        return float(relative_yaw(self.poses[query], self.poses[cand]))

    def direction(self, query: int) -> str:
        """'same' or 'opposite' revisit of a query with a loop, judged on its nearest positive."""
        pos = self.positives[query]
        if len(pos) == 0:
            return "none"
        d = np.linalg.norm(self.poses[pos, :3, 3] - self.poses[query, :3, 3], axis=1)
        return "opposite" if abs(self.yaw(query, int(pos[np.argmin(d)]))) > np.pi / 2 else "same"


def old_enough(times: np.ndarray, travelled: np.ndarray, query: int, near: np.ndarray,
               min_time_gap: float, min_travelled_m: float) -> np.ndarray:  # fmt: skip
    """``near`` (indices) restricted to those older than ``query`` by more than ``min_time_gap``
    seconds (``times``) and ``min_travelled_m`` metres (``travelled``, cumulative)."""
    near = np.asarray(near, dtype=np.int64)
    keep = (times[near] < times[query] - min_time_gap) & (
        travelled[near] < travelled[query] - min_travelled_m
    )
    return near[keep]


def distance_ground_truth(
    ids: np.ndarray,
    poses: np.ndarray,
    times: np.ndarray,
    max_distance: float = 4.0,
    min_time_gap: float = MIN_TIME_GAP_S,
    min_travelled_m: float = MIN_TRAVELLED_M,
) -> LoopGroundTruth:
    """Loops by distance: candidate within ``max_distance`` metres, older than the query by
    more than ``min_time_gap`` seconds and ``min_travelled_m`` metres of travel."""
    pos = poses[:, :3, 3]
    times = np.asarray(times, dtype=np.float64)
    tree = cKDTree(pos)
    travelled = travelled_m(poses)
    positives = []
    for q in range(len(ids)):
        near = tree.query_ball_point(pos[q], max_distance)
        near = old_enough(times, travelled, q, near, min_time_gap, min_travelled_m)
        positives.append(np.sort(near))
    return LoopGroundTruth(
        ids=np.asarray(ids, dtype=np.int64),
        poses=np.asarray(poses, dtype=np.float64),
        times=np.asarray(times, dtype=np.float64),
        max_distance=max_distance,
        min_time_gap=min_time_gap,
        min_travelled_m=min_travelled_m,
        positives=positives,
    )


def overlap_ground_truth(
    gt: LoopGroundTruth,
    load_points,
    projection: RangeProjection,
    threshold: float = 0.3,
    search_radius: float = 15.0,
    tolerance: float = 1.0,
) -> LoopGroundTruth:
    """Re-label ``gt`` by overlap: candidates within ``search_radius`` metres (and old enough:
    ``gt.min_time_gap``, ``gt.min_travelled_m``) are positives when their overlap with the
    query exceeds ``threshold``.

    ``load_points(i)`` returns the ``(N, 3+)`` scan of keyframe ``i`` (index into ``gt.ids``).
    """
    pos = gt.poses[:, :3, 3]
    tree = cKDTree(pos)
    travelled = travelled_m(gt.poses)
    cache: dict[int, np.ndarray] = {}

    def pts(i: int) -> np.ndarray:
        if i not in cache:
            cache[i] = load_points(i)
        return cache[i]

    positives, overlaps = [], {}
    for q in range(len(gt.ids)):
        near = tree.query_ball_point(pos[q], search_radius)
        near = old_enough(gt.times, travelled, q, near, gt.min_time_gap, gt.min_travelled_m)
        keep = []
        for c in near:
            ov = overlap(
                pts(q), pts(int(c)), inverse(gt.poses[q]) @ gt.poses[c], projection, tolerance
            )
            overlaps[(q, int(c))] = ov
            if ov > threshold:
                keep.append(int(c))
        positives.append(np.asarray(sorted(keep), dtype=np.int64))
    return replace(gt, positives=positives, overlaps=overlaps)


def save_ground_truth(path: str | Path, gt: LoopGroundTruth) -> None:
    """Write ``gt`` to an ``.npz`` (atomic rename, :func:`dlc.cache.save_npz_atomic`)."""
    lens = np.array([len(p) for p in gt.positives], dtype=np.int64)
    flat = np.concatenate(gt.positives) if len(gt.positives) else np.zeros(0, np.int64)
    ov_keys = np.array(list(gt.overlaps.keys()), dtype=np.int64).reshape(-1, 2)
    ov_vals = np.array(list(gt.overlaps.values()), dtype=np.float64)
    save_npz_atomic(
        path,
        ids=gt.ids,
        poses=gt.poses,
        times=gt.times,
        params=np.array([gt.max_distance, gt.min_time_gap, gt.min_travelled_m]),
        lens=lens,
        flat=flat.astype(np.int64),
        ov_keys=ov_keys,
        ov_vals=ov_vals,
    )


def load_ground_truth(path: str | Path) -> LoopGroundTruth:
    """Read a ground truth written by :func:`save_ground_truth`."""
    z = np.load(path)
    splits = np.cumsum(z["lens"])[:-1]
    positives = list(np.split(z["flat"], splits)) if len(z["lens"]) else []
    overlaps = {
        (int(a), int(b)): float(v) for (a, b), v in zip(z["ov_keys"], z["ov_vals"], strict=False)
    }
    return LoopGroundTruth(
        ids=z["ids"],
        poses=z["poses"],
        times=z["times"],
        max_distance=float(z["params"][0]),
        min_time_gap=float(z["params"][1]),
        # files written before the travel criterion existed had none
        min_travelled_m=float(z["params"][2]) if len(z["params"]) > 2 else 0.0,
        positives=positives,
        overlaps=overlaps,
    )


def cached_ground_truth(path: str | Path | None, build) -> LoopGroundTruth:
    """Load the ground truth at ``path`` if it exists, else ``build()`` it and save it there."""
    if path is not None and Path(path).exists():
        return load_ground_truth(path)
    gt = build()
    if path is not None:
        save_ground_truth(path, gt)
    return gt
