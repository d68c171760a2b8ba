"""Loop verification: register the query keyframe's cloud against the candidate's local map.

The detector's yaw initialises the registration (``candidate_T_query`` = rotation about z,
no translation). Two registration methods, one result type:

- ``open3d``: multi-scale point-to-plane ICP (Open3D), correspondences shrinking per stage;
- ``kiss``: KISS-ICP's robust point-to-point registration against a voxel hash map.

A loop is accepted when the fraction of query points with a correspondence within
``inlier_distance_m`` (fitness), their RMSE, and the fitness of the *structure* points
(normals away from vertical: walls, poles, trunks — the points that pin x, y and yaw) pass
the thresholds. The structure test matters: the ground plane alone matches almost anywhere.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from dlc.errors import ConfigError
from dlc.geometry.registration import cloud_with_normals, point_to_plane_icp
from dlc.geometry.se3 import make_pose, rotz, transform_points
from dlc.geometry.voxel import voxel_downsample_xyz
from dlc.loop.refine import distinctiveness


@dataclass
class VerificationResult:
    """Outcome of one loop verification.

    ``candidate_T_query`` maps query-frame points into the candidate frame (metres);
    ``fitness`` is the inlier fraction of query points, ``rmse_m`` their RMS distance,
    ``structure_fitness`` the inlier fraction among non-horizontal-surface points.
    """

    accepted: bool
    fitness: float
    rmse_m: float
    candidate_T_query: np.ndarray
    reason: str = ""
    structure_fitness: float = 0.0
    #: which of the ``anchors`` the loop joins (:meth:`LoopVerifier.verify`; 0: the candidate)
    anchor: int = 0
    #: metres from the query to that anchor, as registered
    apart_m: float = float("nan")
    #: how much of the alignment is lost with the query moved along its least constrained
    #: direction (0-1, :func:`dlc.loop.refine.distinctiveness`)
    distinctiveness: float = float("nan")


@dataclass(frozen=True)
class PreparedMap:
    """A candidate map made ready for :meth:`LoopVerifier.verify` once, for every registration
    of one candidate (:meth:`LoopVerifier.prepare`): the kd-tree of the map at full resolution
    (metres, candidate frame) for scoring, and its voxel-thinned copy with normals, the
    registration target (both None when the thinned map has too few points)."""

    thinned: np.ndarray
    with_normals: Any = None
    tree: Any = None


#: the thresholds a sensor config may set per verification method
SENSOR_THRESHOLDS = ("min_fitness", "min_structure_fitness", "max_rmse_m")


@dataclass
class LoopVerifier:
    """Scan-to-map verification of loop candidates.

    Args:
        method: ``open3d`` (point-to-plane ICP) or ``kiss`` (KISS-ICP registration).
        voxel_size_m: downsampling of both clouds before registration.
        max_correspondence_m: per-stage correspondence distances, coarse to fine.
        inlier_distance_m: distance under which a query point counts as an inlier.
        min_fitness: minimum inlier fraction to accept. The defaults (0.7 / 0.8) were chosen on
            the validation sequence 19 (LC-Net's training side, never a test sequence) with
            ``scripts/calibrate_verification.py``: zero false loops, 24 of 30 true ones.
        min_structure_fitness: minimum inlier fraction among structure points (|n_z| below
            ``structure_max_abs_nz``); skipped when the query has fewer than ``min_points``.
        max_rmse_m: maximum inlier RMSE to accept.
        min_distinctiveness: an alignment that still holds with the query's structure points
            moved ``distinctiveness_shift_m`` along their least constrained direction (a flat
            street, a corridor) pins the loop nowhere along it: below this distinctiveness
            (:func:`dlc.loop.refine.distinctiveness`) the loop is rejected; 0: off. 0.1 (the
            ``open3d`` default) was chosen on validation sequences 19, 100 and 104: a thinned
            query (ROR) fits a full map anywhere along a street at 0-0.05, true loops 0.15-1.
        distinctiveness_shift_m: that shift (metres).
        max_translation_m: a loop joins keyframes at most this far apart (metres) by its own
            registration: the evaluation's 4 m loop radius less the registration's error in
            that distance, up to 0.2 m for well-registered pairs (fitness > 0.7) on the
            validation sequences 35, 38, 39 and 58 (VLP-16, Ouster, Livox; 0.08 m at the 90th
            percentile). Farther pairs register well on validation sequences, walls seen from
            a few metres on, yet are not the same place by the loop definition; None: no limit.
        min_points: clouds with fewer points are rejected without registration.
        max_iterations: iterations per stage (None: 30 for open3d, 500 for kiss, whose
            point-to-point steps converge more slowly).
        sensor_thresholds: let a sensor config's ``verification.<method>`` thresholds
            (chosen on that sensor's validation sequences) replace these
            (:meth:`for_sensor`); false for the permissive calibration runs.
    """

    method: str = "open3d"
    voxel_size_m: float = 0.5
    max_correspondence_m: tuple[float, ...] = (3.0, 1.0, 0.5)
    inlier_distance_m: float = 0.5
    min_fitness: float = 0.7
    min_structure_fitness: float = 0.8
    structure_max_abs_nz: float = 0.7
    max_rmse_m: float = 0.3
    max_translation_m: float | None = 3.8
    min_distinctiveness: float = 0.1
    distinctiveness_shift_m: float = 3.0
    min_points: int = 100
    max_iterations: int | None = None
    sensor_thresholds: bool = True

    def for_sensor(self, sensor: Mapping[str, Any] | None) -> LoopVerifier:
        """This verifier with the thresholds ``sensor`` sets for its method
        (``verification: {open3d: {min_fitness: ..}}`` in ``configs/sensor/<name>.yaml``)."""
        per_method = ((sensor or {}).get("verification") or {}).get(self.method) or {}
        if not self.sensor_thresholds or not per_method:
            return self
        unknown = set(per_method) - set(SENSOR_THRESHOLDS)
        if unknown:
            raise ConfigError(
                f"sensor {sensor.get('name')!r}: verification.{self.method} sets {sorted(unknown)}"
                f"; a sensor may set {list(SENSOR_THRESHOLDS)}"
            )
        return replace(self, **{k: float(v) for k, v in per_method.items()})

    def __post_init__(self):
        if self.method not in ("open3d", "kiss"):
            raise ConfigError(f"verification.method={self.method!r}: use 'open3d' or 'kiss'")
        if self.max_iterations is None:
            self.max_iterations = 30 if self.method == "open3d" else 500
        self.max_correspondence_m = tuple(float(d) for d in self.max_correspondence_m)

    def prepare(self, candidate_map: np.ndarray | PreparedMap) -> PreparedMap:
        """``candidate_map`` ``(N, 3+)`` (candidate frame, metres) thinned to
        ``voxel_size_m``, with normals and kd-tree: what every :meth:`verify` of it needs.
        Registering one query from several starts against one map prepares it once."""
        if isinstance(candidate_map, PreparedMap):
            return candidate_map
        thinned = voxel_downsample_xyz(candidate_map, self.voxel_size_m)
        if len(thinned) < self.min_points:
            return PreparedMap(thinned)
        normals = cloud_with_normals(thinned, 3 * self.voxel_size_m)
        return PreparedMap(thinned, normals, cKDTree(np.asarray(candidate_map)[:, :3]))

    def verify(
        self,
        query_points: np.ndarray,
        candidate_map: np.ndarray | PreparedMap,
        initial_yaw_rad: float = 0.0,
        initial_guess: np.ndarray | None = None,
        anchors: np.ndarray | None = None,
        owners: np.ndarray | None = None,
    ) -> VerificationResult:
        """Register ``query_points`` (query frame) to ``candidate_map`` (candidate frame;
        an array, or :meth:`prepare`'s result to register against it again cheaply).

        ``initial_guess`` (candidate_T_query) overrides the yaw-only initialisation.
        ``anchors`` ``(K, 3)``: positions (candidate frame, metres) of the keyframes whose
        clouds make up ``candidate_map``, the candidate's first, and ``owners`` ``(N,)`` which
        of them each map point belongs to: the loop joins the keyframe that holds most of the
        query's inliers (ties: the candidate), or where that one lies beyond
        ``max_translation_m`` the keyframe the query registers nearest to
        (:attr:`VerificationResult.anchor`); the cap is measured to it. None: the candidate
        alone.
        """
        guess = (
            make_pose(rotz(initial_yaw_rad), np.zeros(3))
            if initial_guess is None
            else (np.asarray(initial_guess, dtype=np.float64))
        )
        query = voxel_downsample_xyz(query_points, self.voxel_size_m)
        target = self.prepare(candidate_map)
        if len(query) < self.min_points or len(target.thinned) < self.min_points:
            return VerificationResult(False, 0.0, np.inf, guess, "too few points")
        if self.method == "open3d":
            pose = point_to_plane_icp(query, target.with_normals, guess,
                                      self.max_correspondence_m, self.max_iterations)  # fmt: skip
        else:
            pose = self._icp_kiss(query, target.thinned, guess)
        # Score against the full-resolution map: voxel-thinned targets inflate distances.
        fitness, rmse, structure, walls, matched = self.score(query, target, pose)
        anchors = np.zeros((1, 3)) if anchors is None else np.asarray(anchors, float)
        gaps = np.linalg.norm(anchors - pose[:3, 3], axis=1)
        anchor = 0
        if owners is not None and len(matched):  # the keyframe holding most inliers
            anchor = int(np.argmax(np.bincount(owners[matched], minlength=len(anchors))))
        if self.max_translation_m is not None and gaps[anchor] > self.max_translation_m:
            anchor = int(np.argmin(gaps))  # beyond the loop radius: the nearest keyframe
        apart_m = float(gaps[anchor])
        near = self.max_translation_m is None or apart_m <= self.max_translation_m
        # on the structure points: the ground holds under any horizontal shift
        moved = transform_points(pose, query[:, :3])[walls]
        distinct = distinctiveness(moved, target.with_normals, self.distinctiveness_shift_m,
                                   self.inlier_distance_m) if len(moved) else 0.0  # fmt: skip
        fits = (
            fitness >= self.min_fitness
            and rmse <= self.max_rmse_m
            and (structure is None or structure >= self.min_structure_fitness)
        )
        accepted = near and fits and distinct >= self.min_distinctiveness
        structure = -1.0 if structure is None else structure
        if accepted:
            reason = ""
        elif not near:
            reason = f"registered {apart_m:.1f} m apart, more than {self.max_translation_m} m"
        elif not fits:
            reason = f"fitness {fitness:.2f}, structure fitness {structure:.2f}, rmse {rmse:.2f} m"
        else:
            reason = f"distinctiveness {distinct:.2f} below {self.min_distinctiveness}"
        return VerificationResult(accepted, fitness, rmse, pose, reason, structure, anchor,
                                  apart_m, distinct)  # fmt: skip

    def score(self, query: np.ndarray, target: PreparedMap, pose: np.ndarray):
        """Inlier fraction, inlier RMSE (metres), structure-point inlier fraction (None when
        the query has too few structure points) of ``pose @ query`` against ``target``'s map (at
        full resolution), the query's structure-point mask and the target indices its inliers
        matched."""
        moved = transform_points(pose, query[:, :3].astype(np.float64))
        dist, nearest = target.tree.query(moved, distance_upper_bound=self.inlier_distance_m)
        inliers = np.isfinite(dist)
        fitness = float(inliers.mean()) if len(dist) else 0.0
        rmse = float(np.sqrt(np.mean(dist[inliers] ** 2))) if inliers.any() else np.inf
        cloud = cloud_with_normals(moved, 3 * self.voxel_size_m)
        structure_mask = np.abs(np.asarray(cloud.normals)[:, 2]) < self.structure_max_abs_nz
        matched = nearest[inliers]
        if structure_mask.sum() < self.min_points:
            return fitness, rmse, None, structure_mask, matched
        return fitness, rmse, float(inliers[structure_mask].mean()), structure_mask, matched

    def _icp_kiss(self, query: np.ndarray, target: np.ndarray, guess: np.ndarray):
        from kiss_icp.mapping import VoxelHashMap
        from kiss_icp.registration import Registration

        voxel_map = VoxelHashMap(self.voxel_size_m, 1e4, 20)
        voxel_map.add_points(target[:, :3].astype(np.float64))
        registration = Registration(self.max_iterations, 1e-4, 2)
        pose = guess
        for distance in self.max_correspondence_m:
            pose = registration.align_points_to_map(
                query[:, :3].astype(np.float64), voxel_map, pose, distance, distance / 3
            )
        return pose
