"""The keyframes the SLAM stage has processed, with their odometry poses and path lengths.

Owned by the keyframe stage's worker: the keyframes held here are the stage's own copies
(denoised local maps), never the objects of the per-scan path.
"""

from __future__ import annotations

import numpy as np

from dlc.geometry.se3 import inverse, transform_points
from dlc.keyframes import Keyframe


class KeyframeHistory:
    """Keyframes in processing order, their odometry world_T_lidar and path length (metres)."""

    def __init__(self) -> None:
        self.keyframes: dict[int, Keyframe] = {}
        self.odometry_pose: dict[int, np.ndarray] = {}  # keyframe id -> odometry world_T_lidar
        self.path_m: dict[int, float] = {}  # keyframe id -> odometry path length up to it

    def __contains__(self, key: int) -> bool:
        return key in self.keyframes

    def __len__(self) -> int:
        return len(self.keyframes)

    def last(self) -> int | None:
        """Id of the latest keyframe (None while empty)."""
        return max(self.keyframes) if self.keyframes else None

    def add(self, kf: Keyframe) -> np.ndarray | None:
        """Record ``kf``; returns ``previous_T_kf`` (odometry) from the previous keyframe, or
        None for the first."""
        previous = self.last()
        self.keyframes[kf.id] = kf
        self.odometry_pose[kf.id] = kf.pose.copy()
        if previous is None:
            self.path_m[kf.id] = 0.0
            return None
        rel = inverse(self.odometry_pose[previous]) @ kf.pose
        self.path_m[kf.id] = self.path_m[previous] + float(np.linalg.norm(rel[:3, 3]))
        return rel

    def neighbourhood(self, centre: int, neighbours: int) -> dict[int, np.ndarray]:
        """``{id: centre_T_id}`` (chained with odometry) of the keyframes ``centre +-
        neighbours`` held here, ``centre`` first."""
        base = inverse(self.odometry_pose[centre])
        ids = [centre] + [
            k for k in range(centre - neighbours, centre + neighbours + 1)
            if k != centre and k in self.keyframes
        ]  # fmt: skip
        return {k: base @ self.odometry_pose[k] for k in ids}

    def neighbourhood_map(
        self, centre: int, neighbours: int, owners: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Local maps of keyframes ``centre +- neighbours`` in ``centre``'s frame (chained
        with odometry), ``float32 (N, 4)``, ``centre``'s first, as verification registers
        against them (:meth:`~dlc.keyframes.Keyframe.verification_cloud`); with ``owners``
        also each point's keyframe as its position in :meth:`neighbourhood` ``(N,)``."""
        near = self.neighbourhood(centre, neighbours)
        parts = [
            transform_points(T, self.keyframes[k].verification_cloud()) for k, T in near.items()
        ]
        cloud = np.concatenate(parts) if parts else np.zeros((0, 4), np.float32)
        if not owners:
            return cloud
        return cloud, np.repeat(np.arange(len(parts)), [len(p) for p in parts])
