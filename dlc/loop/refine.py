"""Candidate refinement: register the query to its candidate, answer with the database
keyframe nearest to where the registration puts the query.

A detector tells a place far better than where exactly in it a keyframe is: its top-1
candidate is often a keyframe a few metres along the street from the right one, just outside
the 4 m loop radius (with trailing context, :mod:`dlc.loop.context`, half of LC-Net's wrong
top-1 candidates on the Livox Avia validation sequences were 4-8 m away). The registration
knows better. :class:`CandidateRefiner` aligns the query's described cloud to the candidate's
(point-to-plane ICP, :func:`dlc.geometry.registration.point_to_plane_icp`, seeded with the
detector's yaw), places the query in the world with the candidate's pose (world_T_query =
world_T_cand @ cand_T_query) and returns the searchable database keyframe nearest to that
position, at most ``radius_m`` from the candidate (the odometry is only trusted locally), with
its yaw in the query frame. The score stays the detector's.

Chosen on validation sequences only (``scripts/eval_loop_closure.py``; LC-Net F1max /
recall@1 without -> with refinement):

- HDL-64 19: 0.672 / 0.701 -> 0.730 / 0.766
- VLP-16 35: 0.817 / 0.826 -> 0.926 / 0.978
- Ouster 38: 0.881 / 0.889 -> 0.933 / 1.000
- Livox Avia 39: 0.328 / 0.378 -> 0.353 / 0.511; 58: 0.400 / 0.511 -> 0.433 / 0.556

It costs one registration per query: 5 -> 33-44 ms per query on the 360 deg sensors, about
160 ms with the Livox's 40 m of context.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from dlc.errors import ConfigError
from dlc.geometry.registration import cloud_with_normals, point_to_plane_icp
from dlc.geometry.se3 import inverse, make_pose, rotz, yaw_of
from dlc.geometry.voxel import voxel_downsample_xyz


@dataclass
class CandidateRefiner:
    """See the module docstring. Database entries are added in the detector's order.

    Args:
        voxel_size_m: both described clouds are downsampled to this before registration.
        radius_m: the refined keyframe is at most this far from the detector's candidate
            (metres, database poses). 6, 12 and 20 m gave the same validation F1max on 35,
            39 and 58; it only bounds how far the odometry is trusted.
        max_correspondence_m: ICP correspondence distances, coarse to fine (metres).
        max_iterations: ICP iterations per distance.
        min_points: an entry with fewer downsampled points is never registered against.
    """

    voxel_size_m: float = 1.0
    radius_m: float = 12.0
    max_correspondence_m: tuple[float, ...] = (3.0, 1.0, 0.5)
    max_iterations: int = 30
    min_points: int = 50
    _targets: list = field(default_factory=list, init=False, repr=False)
    #: the last query's cloud and its downsampled xyz: the detector adds the same keyframe
    #: right after querying with it
    _last: tuple = field(default=(None, None), init=False, repr=False)

    def __post_init__(self):
        if self.voxel_size_m <= 0 or self.radius_m < 0:
            raise ConfigError(
                f"loop.refine: voxel_size_m must be > 0 and radius_m >= 0, got "
                f"{self.voxel_size_m} and {self.radius_m}"
            )
        self.max_correspondence_m = tuple(float(d) for d in self.max_correspondence_m)

    def _downsample(self, points: np.ndarray) -> np.ndarray:
        if self._last[0] is points:
            return self._last[1]
        xyz = voxel_downsample_xyz(points, self.voxel_size_m)
        self._last = (points, xyz)
        return xyz

    def add(self, points: np.ndarray | None) -> None:
        """Append a database entry: its described cloud (LiDAR frame; None: no descriptor)."""
        target = None
        if points is not None and len(points):
            xyz = self._downsample(points)
            if len(xyz) >= self.min_points:
                target = cloud_with_normals(xyz, 3 * self.voxel_size_m)
        self._targets.append(target)

    def refine(
        self, query_points: np.ndarray, candidate: int, yaw: float, poses: np.ndarray
    ) -> tuple[int, float]:
        """``(database index, yaw)`` for the query's described cloud ``query_points`` given
        the detector's ``candidate`` (database index) and ``yaw`` (candidate heading in the
        query frame, radians), among the searchable entries whose world_T_lidar ``poses``
        ``(n_searchable, 4, 4)`` are given; the candidate itself when it cannot be
        registered."""
        target = self._targets[candidate]
        query = self._downsample(query_points)
        if target is None or len(query) < self.min_points:
            return candidate, yaw
        # query_T_cand ~ rotz(yaw), so the guess for cand_T_query is its inverse
        guess = make_pose(rotz(-yaw), np.zeros(3))
        cand_T_query = point_to_plane_icp(
            query, target, guess, self.max_correspondence_m, self.max_iterations
        )
        world_T_query = poses[candidate] @ cand_T_query
        positions = poses[:, :3, 3]
        near_candidate = np.linalg.norm(positions - positions[candidate], axis=1) <= self.radius_m
        usable = near_candidate & np.array([t is not None for t in self._targets[: len(poses)]])
        dist = np.linalg.norm(positions - world_T_query[:3, 3], axis=1)
        dist[~usable] = np.inf
        best = int(np.argmin(dist))
        if not np.isfinite(dist[best]):
            return candidate, yaw
        return best, float(yaw_of(inverse(world_T_query) @ poses[best]))


def make_refiner(setting: bool | Mapping[str, Any] | None) -> CandidateRefiner | None:
    """A refiner from a resolved ``refine`` setting (not ``auto``): false/None: none; true:
    the defaults; a mapping: :class:`CandidateRefiner` fields."""
    if setting is None or setting is False:
        return None
    if setting is True:
        return CandidateRefiner()
    if isinstance(setting, Mapping):
        unknown = set(setting) - {f.name for f in fields(CandidateRefiner) if f.init}
        if unknown:
            raise ConfigError(f"loop.refine sets unknown keys {sorted(unknown)}")
        return CandidateRefiner(**dict(setting))
    raise ConfigError(f"loop.refine must be true, false, auto or a mapping, got {setting!r}")
