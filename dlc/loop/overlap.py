"""Overlap and relative yaw of keyframe pairs (OverlapNet's overlap on range images).

Conventions: poses are ``world_T_lidar`` ``float64 (N, 4, 4)``. The relative yaw of a (query,
candidate) pair is ``yaw_of(inverse(pose_q) @ pose_c)`` in radians, i.e. the candidate's
heading in the query frame: a scan rotated by ``+yaw`` about z relative to the candidate has
relative yaw ``+yaw``.
"""

from __future__ import annotations

import numpy as np

from dlc.geometry.se3 import inverse, transform_points, yaw_of
from dlc.loop.range_image import RangeProjection


def relative_yaw(pose_query: np.ndarray, pose_cand: np.ndarray) -> np.ndarray:
    """Yaw (radians, (-pi, pi]) of the candidate in the query frame; broadcasts over poses."""
    return yaw_of(inverse(pose_query) @ pose_cand)


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap radians to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def overlap(
    query_points: np.ndarray,
    cand_points: np.ndarray,
    query_T_cand: np.ndarray,
    projection: RangeProjection,
    tolerance: float = 1.0,
) -> float:
    """OverlapNet's overlap: project the candidate scan into the query's range image with the
    relative pose; the fraction of valid query pixels whose ranges agree within ``tolerance``
    metres (0 when the query image is empty)."""
    rq = projection.project(query_points)["range"]
    return overlap_with_range(rq, cand_points, query_T_cand, projection, tolerance)


def overlap_with_range(
    query_range: np.ndarray,
    cand_points: np.ndarray,
    query_T_cand: np.ndarray,
    projection: RangeProjection,
    tolerance: float = 1.0,
) -> float:
    """:func:`overlap` with the query's range image (``(H, W)`` metres, 0 = empty) given."""
    pts = transform_points(query_T_cand, np.asarray(cand_points)[:, :3])
    rc = projection.project(pts)["range"]
    valid_q = query_range > 0
    n = int(valid_q.sum())
    if n == 0:
        return 0.0
    agree = valid_q & (rc > 0) & (np.abs(query_range - rc) < tolerance)
    return float(agree.sum()) / n
