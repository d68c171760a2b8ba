"""Revisits of a trajectory: frames that come back within ``radius_m`` of an earlier frame that
is more than ``min_gap_s`` older; classified by the heading difference to that frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from dlc.geometry.se3 import yaw_of

NONE, SAME, OPPOSITE, CROSSING = 0, 1, 2, 3
KIND_NAMES = {SAME: "same", OPPOSITE: "opposite", CROSSING: "crossing"}


@dataclass
class Revisits:
    """``match[i]``: index of the closest qualifying earlier frame (-1 if none); ``kind[i]``:
    SAME (|dyaw| < 45 deg), OPPOSITE (> 135 deg), CROSSING (in between), NONE.
    ``events``: number of contiguous runs of revisit frames per kind."""

    match: np.ndarray
    kind: np.ndarray

    def frames(self, kind: int) -> int:
        return int(np.sum(self.kind == kind))

    def events(self, kind: int) -> int:
        k = self.kind == kind
        return int(np.sum(k[1:] & ~k[:-1]) + (k[0] if len(k) else 0))


def find_revisits(poses: np.ndarray, times: np.ndarray, radius_m: float = 5.0,
                  min_gap_s: float = 30.0) -> Revisits:  # fmt: skip
    """Revisits of ``poses`` (T, 4, 4) at ``times`` (T,) s."""
    xy = poses[:, :2, 3]
    yaw = yaw_of(poses)
    tree = cKDTree(xy)
    match = np.full(len(xy), -1, np.int64)
    kind = np.zeros(len(xy), np.int64)
    for i, nbrs in enumerate(tree.query_ball_point(xy, radius_m)):
        nbrs = np.asarray(nbrs, dtype=np.int64)
        nbrs = nbrs[times[i] - times[nbrs] > min_gap_s]
        if len(nbrs) == 0:
            continue
        j = int(nbrs[np.argmin(np.linalg.norm(xy[nbrs] - xy[i], axis=1))])
        match[i] = j
        dyaw = abs((yaw[i] - yaw[j] + np.pi) % (2 * np.pi) - np.pi)
        kind[i] = SAME if dyaw < np.pi / 4 else OPPOSITE if dyaw > 3 * np.pi / 4 else CROSSING
    return Revisits(match, kind)
