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
its yaw in the query frame.

Its score is the detector's, weighted by the alignment's **distinctiveness**: how much of the
alignment is lost when the query is moved ``shift_m`` along its least constrained direction
(the weakest eigenvector of the matched target normals' information, sum n n^T):
1 - (inliers after the shift) / (inliers in place), the worse of the two shift signs, inliers
within ``inlier_m``. A place whose alignment still holds after the shift cannot be told from
its neighbours; below ``min_distinctiveness`` the score is scaled by distinctiveness /
``min_distinctiveness``. On the Livox Avia validation sequences most false positives were such
places: queries on a straight street of flat facades matching keyframes 50-80 m along it.

Chosen on validation sequences only (``scripts/eval_loop_closure.py``; LC-Net F1max /
recall@1 without -> with refinement):

- HDL-64 19: 0.672 / 0.701 -> 0.730 / 0.766
- VLP-16 35: 0.817 / 0.826 -> 0.926 / 0.978
- Ouster 38: 0.881 / 0.889 -> 0.933 / 1.000
- Livox Avia 39: 0.328 / 0.378 -> 0.353 / 0.511; 58: 0.400 / 0.511 -> 0.433 / 0.556

It costs one registration per query: 5 -> 33-44 ms per query on the 360 deg sensors, about
160 ms with the Livox's 40 m of context.

The distinctiveness weight (validation only, LC-Net F1max with refinement, without -> with):
HDL-64 19 0.730 -> 0.752, VLP-16 35 0.926 -> 0.926, Ouster 38 0.933 -> 0.933, Livox Avia
39 + 58 pooled 0.382 -> 0.491 (39: 0.353 -> 0.444, 58: 0.433 -> 0.545). The rule: of 3 and
6 m shifts and continuous weights (score x d^p, p = 0.25-2, or a ramp below 0.15-0.5), the
best pooled Livox F1max that lowers no 360 deg validation sequence; ramps below 0.3, 0.4 and
0.5 tied, 0.3 changes the fewest scores. Multiplying by d (6 m) had scored 19 / 35 / 38 /
Livox 0.764 / 0.936 / 0.918 / 0.478. Its cost is three nearest-neighbour lookups of the
query's downsampled cloud.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from dlc.errors import ConfigError
from dlc.geometry.registration import cloud_with_normals, point_to_plane_icp
from dlc.geometry.se3 import inverse, make_pose, rotz, transform_points, yaw_of
from dlc.geometry.voxel import voxel_downsample_xyz


class Refinement(NamedTuple):
    """A refined candidate: database index, yaw (candidate heading in the query frame,
    radians) and the weight of its score (0-1, from the alignment's distinctiveness; 1 when
    it was not registered)."""

    index: int
    yaw: float
    weight: float


def distinctiveness(
    source: np.ndarray, target: o3d.geometry.PointCloud, shift_m: float, inlier_m: float
) -> float:
    """1 - (inliers of ``source`` ``(N, 3)``, already in the target frame, moved ``shift_m``
    metres along the least constrained direction, the better sign) / (inliers in place): see
    the module docstring. 0 when nothing is within ``inlier_m`` metres in place."""
    tree = cKDTree(np.asarray(target.points))
    dist, nearest = tree.query(source, distance_upper_bound=inlier_m)
    matched = np.isfinite(dist)
    if not matched.any():
        return 0.0
    normals = np.asarray(target.normals)[nearest[matched]]
    weakest = np.linalg.eigh(normals.T @ normals)[1][:, 0]
    shifted = max(
        np.isfinite(
            tree.query(source + sign * shift_m * weakest, distance_upper_bound=inlier_m)[0]
        ).sum()
        for sign in (1.0, -1.0)
    )
    return float(np.clip(1.0 - shifted / matched.sum(), 0.0, 1.0))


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
        min_distinctiveness: below it the score is scaled by distinctiveness / this; 0: scores
            are left as they are.
        shift_m: the distinctiveness shift (metres).
        inlier_m: a shifted or aligned query point within this of the target is an inlier.
    """

    voxel_size_m: float = 1.0
    radius_m: float = 12.0
    max_correspondence_m: tuple[float, ...] = (3.0, 1.0, 0.5)
    max_iterations: int = 30
    min_points: int = 50
    min_distinctiveness: float = 0.3
    shift_m: float = 3.0
    inlier_m: float = 0.5
    _targets: list = field(default_factory=list, init=False, repr=False)
    #: the last query's cloud and its downsampled xyz: the detector adds the same keyframe
    #: right after querying with it
    _last: tuple = field(default=(None, None), init=False, repr=False)

    def __post_init__(self):
        positive = {"voxel_size_m": self.voxel_size_m, "shift_m": self.shift_m,
                    "inlier_m": self.inlier_m}  # fmt: skip
        non_negative = {"radius_m": self.radius_m, "min_distinctiveness": self.min_distinctiveness}
        bad = [f"{k}={v}" for k, v in positive.items() if not v > 0]
        bad += [f"{k}={v}" for k, v in non_negative.items() if not v >= 0]
        if bad:
            raise ConfigError(
                f"loop.refine: {', '.join(bad)}: {', '.join(positive)} must be > 0, "
                f"{', '.join(non_negative)} >= 0"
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
    ) -> Refinement:
        """The refinement of the detector's ``candidate`` (database index) and ``yaw``
        (candidate heading in the query frame, radians) for the query's described cloud
        ``query_points``, among the searchable entries whose world_T_lidar ``poses``
        ``(n_searchable, 4, 4)`` are given; the candidate itself, weight 1, when it cannot be
        registered."""
        target = self._targets[candidate]
        query = self._downsample(query_points)
        if target is None or len(query) < self.min_points:
            return Refinement(candidate, yaw, 1.0)
        # query_T_cand ~ rotz(yaw), so the guess for cand_T_query is its inverse
        guess = make_pose(rotz(-yaw), np.zeros(3))
        cand_T_query = point_to_plane_icp(
            query, target, guess, self.max_correspondence_m, self.max_iterations
        )
        weight = 1.0
        if self.min_distinctiveness > 0:
            in_candidate = transform_points(cand_T_query, query[:, :3])
            distinct = distinctiveness(in_candidate, target, self.shift_m, self.inlier_m)
            weight = min(1.0, distinct / self.min_distinctiveness)
        world_T_query = poses[candidate] @ cand_T_query
        positions = poses[:, :3, 3]
        near_candidate = np.linalg.norm(positions - positions[candidate], axis=1) <= self.radius_m
        usable = near_candidate & np.array([t is not None for t in self._targets[: len(poses)]])
        dist = np.linalg.norm(positions - world_T_query[:3, 3], axis=1)
        dist[~usable] = np.inf
        best = int(np.argmin(dist))
        if not np.isfinite(dist[best]):
            return Refinement(candidate, yaw, weight)
        return Refinement(best, float(yaw_of(inverse(world_T_query) @ poses[best])), weight)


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
