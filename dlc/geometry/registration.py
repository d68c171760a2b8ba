"""Point-to-plane ICP (Open3D), coarse to fine: one registration for the loop detectors'
candidate refinement (:mod:`dlc.loop.refine`) and the loop verification
(:mod:`dlc.slam.verification`).

Poses are ``target_T_source`` (4x4, metres): they map source points into the target frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import open3d as o3d


def cloud_with_normals(points: np.ndarray, normal_radius_m: float) -> o3d.geometry.PointCloud:
    """An Open3D cloud of ``points`` ``(N, 3+)`` with normals estimated within
    ``normal_radius_m`` (at most 20 neighbours): the target of :func:`point_to_plane_icp`."""
    cloud = o3d.geometry.PointCloud(
        o3d.utility.Vector3dVector(np.asarray(points)[:, :3].astype(np.float64))
    )
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=normal_radius_m, max_nn=20))
    return cloud


def point_to_plane_icp(
    source: np.ndarray,
    target: o3d.geometry.PointCloud,
    guess: np.ndarray,
    max_correspondence_m: Sequence[float],
    max_iterations: int,
) -> np.ndarray:
    """``target_T_source`` aligning ``source`` ``(N, 3+)`` to ``target`` (with normals,
    :func:`cloud_with_normals`) from ``guess``: one robust (Tukey) point-to-plane ICP per
    correspondence distance, coarse to fine, each starting where the previous one ended."""
    src = o3d.geometry.PointCloud(
        o3d.utility.Vector3dVector(np.asarray(source)[:, :3].astype(np.float64))
    )
    criteria = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=int(max_iterations))
    pose = np.asarray(guess, dtype=np.float64)
    for distance in max_correspondence_m:
        result = o3d.pipelines.registration.registration_icp(
            src,
            target,
            float(distance),
            pose,
            o3d.pipelines.registration.TransformationEstimationPointToPlane(
                o3d.pipelines.registration.TukeyLoss(k=float(distance))
            ),
            criteria,
        )
        pose = np.asarray(result.transformation)
    return pose
