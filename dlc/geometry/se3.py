"""SE(3) helpers on ``float64 (..., 4, 4)`` homogeneous matrices.

Poses inside dlc are ``world_T_lidar``: they map points from the LiDAR frame into the
world frame (metres). Angles are radians unless a name says ``deg``. Twists are ``(6,)`` =
(rho, omega): translation part in metres, rotation vector in radians (the Sophus convention
KISS-ICP uses for deskewing).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def make_pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Build ``(4, 4)`` from a ``(3, 3)`` rotation and a ``(3,)`` translation in metres."""
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = translation
    return pose


def inverse(pose: np.ndarray) -> np.ndarray:
    """Inverse of one or many rigid transforms ``(..., 4, 4)`` (exact, no general inverse)."""
    rot_t = np.swapaxes(pose[..., :3, :3], -1, -2)
    out = np.zeros_like(pose, dtype=np.float64)
    out[..., :3, :3] = rot_t
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rot_t, pose[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def transform_points(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply ``(4, 4)`` to ``(N, 3+)`` points; extra columns (intensity, ...) pass through."""
    out = np.array(points, copy=True)
    xyz = points[:, :3].astype(np.float64)
    out[:, :3] = (xyz @ pose[:3, :3].T + pose[:3, 3]).astype(points.dtype)
    return out


def yaw_of(pose: np.ndarray) -> np.ndarray:
    """Heading (rotation about z, radians in (-pi, pi]) of ``(..., 4, 4)`` poses."""
    return np.arctan2(pose[..., 1, 0], pose[..., 0, 0])


def rotz(yaw: float) -> np.ndarray:
    """``(3, 3)`` rotation about z by ``yaw`` radians."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_angle(rotation: np.ndarray) -> np.ndarray:
    """Angle (radians) of ``(..., 3, 3)`` rotations, robust near 0 and pi."""
    trace = np.trace(rotation, axis1=-2, axis2=-1)
    return np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))


def exp_so3(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrices from rotation vectors ``(..., 3)`` (axis * angle, radians)."""
    return (
        Rotation.from_rotvec(np.asarray(rotvec).reshape(-1, 3))
        .as_matrix()
        .reshape(*np.shape(rotvec)[:-1], 3, 3)
    )


def relative(pose_a: np.ndarray, pose_b: np.ndarray) -> np.ndarray:
    """``a_T_b = inverse(world_T_a) @ world_T_b``."""
    return inverse(pose_a) @ pose_b


def cam_to_lidar(poses_cam: np.ndarray, tr: np.ndarray) -> np.ndarray:
    """KITTI pose-frame conversion, camera -> LiDAR: ``T_lidar = Tr^-1 · T_cam · Tr``.

    ``poses_cam`` are KITTI ground-truth poses ``cam0_world_T_cam0`` (``(T, 4, 4)``),
    ``tr`` is the ``(4, 4)`` ``cam0_T_lidar`` from ``calib.txt``. The result is
    ``world_T_lidar`` with the world frame anchored at the first LiDAR pose's frame.
    This is the one place the conversion lives; :func:`lidar_to_cam` is its inverse.
    KITTI's ``Tr`` is orthonormal only to ~1e-7, so it is inverted as a general matrix: the
    two conversions then undo each other to float64 precision.
    """
    return np.linalg.inv(tr) @ poses_cam @ tr


def lidar_to_cam(poses_lidar: np.ndarray, tr: np.ndarray) -> np.ndarray:
    """Inverse of :func:`cam_to_lidar`: ``T_cam = Tr · T_lidar · Tr^-1``."""
    return tr @ poses_lidar @ np.linalg.inv(tr)


def _hat(omega: np.ndarray) -> np.ndarray:
    x, y, z = omega
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _left_jacobian(omega: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(omega))
    w = _hat(omega)
    if theta < 1e-8:
        return np.eye(3) + 0.5 * w
    return (
        np.eye(3)
        + (1.0 - np.cos(theta)) / theta**2 * w
        + (theta - np.sin(theta)) / theta**3 * (w @ w)
    )


def se3_exp(twist: np.ndarray) -> np.ndarray:
    """``(4, 4)`` pose from a ``(6,)`` twist (rho, omega)."""
    rho, omega = np.asarray(twist[:3], float), np.asarray(twist[3:], float)
    pose = np.eye(4)
    pose[:3, :3] = exp_so3(omega)
    pose[:3, 3] = _left_jacobian(omega) @ rho
    return pose


def se3_log(pose: np.ndarray) -> np.ndarray:
    """``(6,)`` twist (rho, omega) of a ``(4, 4)`` pose (inverse of :func:`se3_exp`)."""
    omega = Rotation.from_matrix(pose[:3, :3]).as_rotvec()
    rho = np.linalg.solve(_left_jacobian(omega), pose[:3, 3])
    return np.concatenate([rho, omega])


def scale_motion(delta: np.ndarray, fraction: float) -> np.ndarray:
    """``exp(fraction * log(delta))``: the part of a constant-velocity motion after ``fraction``."""
    if fraction == 0.0:
        return np.eye(4)
    return se3_exp(fraction * se3_log(delta))


def interpolate_pose(pose_a: np.ndarray, pose_b: np.ndarray, alpha: float) -> np.ndarray:
    """Pose a fraction ``alpha`` of the way from ``pose_a`` to ``pose_b`` (geodesic on SE(3)).

    ``alpha`` outside [0, 1] extrapolates at constant velocity.
    """
    return pose_a @ scale_motion(inverse(pose_a) @ pose_b, alpha)
