"""Rigid-motion interpolation on SE(3): exp / log maps and pose interpolation.

Poses are ``float64 (4, 4)``; twists are ``(6,)`` = (rho, omega): translation part in metres,
rotation vector in radians (the Sophus convention KISS-ICP uses for deskewing).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from dlc.geometry.se3 import exp_so3, inverse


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
