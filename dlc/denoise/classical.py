"""Classical outlier filters behind the :class:`~dlc.denoise.base.Denoiser` interface.

- :class:`SOR` statistical outlier removal and :class:`ROR` radius outlier removal (Open3D).
- :class:`DROR` dynamic radius outlier removal (Charron et al. 2018), vectorised: a point is
  kept when at least ``min_neighbors`` other points lie within
  ``r = max(r_min, beta * range * alpha)``, ``alpha`` the horizontal angular resolution.
"""

from __future__ import annotations

import numpy as np

from dlc.denoise.base import Denoiser
from dlc.geometry.neighbors import build


def _o3d_cloud(points: np.ndarray):
    import open3d as o3d

    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(np.ascontiguousarray(points[:, :3], dtype=np.float64))
    return pc


def _mask(n: int, idx) -> np.ndarray:
    keep = np.zeros(n, dtype=bool)
    keep[np.asarray(idx, dtype=np.int64)] = True
    return keep


class SOR(Denoiser):
    """Open3D statistical outlier removal: drop points whose mean distance to ``nb_neighbors``
    neighbours exceeds the global mean by ``std_ratio`` standard deviations."""

    name = "sor"

    def __init__(self, nb_neighbors: int = 20, std_ratio: float = 2.0):
        self.nb_neighbors, self.std_ratio = int(nb_neighbors), float(std_ratio)

    def filter(self, points):
        n = len(points)
        if n <= 1:
            return np.ones(n, dtype=bool), None, None
        _, idx = _o3d_cloud(points).remove_statistical_outlier(
            nb_neighbors=min(self.nb_neighbors, n - 1), std_ratio=self.std_ratio
        )
        return _mask(n, idx), None, None


class ROR(Denoiser):
    """Open3D radius outlier removal: keep points with >= ``nb_points`` neighbours within
    ``radius`` metres (Open3D counts the point itself)."""

    name = "ror"

    def __init__(self, nb_points: int = 4, radius: float = 0.3):
        self.nb_points, self.radius = int(nb_points), float(radius)

    def filter(self, points):
        n = len(points)
        if n == 0:
            return np.zeros(0, dtype=bool), None, None
        _, idx = _o3d_cloud(points).remove_radius_outlier(
            nb_points=self.nb_points, radius=self.radius
        )
        return _mask(n, idx), None, None


class DROR(Denoiser):
    """Dynamic radius outlier removal (Charron et al. 2018); own vectorised implementation.

    Args:
        alpha_deg: horizontal angular resolution of the sensor (degrees).
        beta: radius multiplier.
        r_min: minimum search radius (metres).
        min_neighbors: other points required within the radius.
        backend: neighbour-search backend.
    """

    name = "dror"

    def __init__(self, alpha_deg: float = 0.7, beta: float = 3.0, r_min: float = 0.04,
                 min_neighbors: int = 3, backend: str = "kdtree"):  # fmt: skip
        self.alpha = np.deg2rad(float(alpha_deg))
        self.beta, self.r_min = float(beta), float(r_min)
        self.min_neighbors, self.backend = int(min_neighbors), backend

    def radii(self, points: np.ndarray) -> np.ndarray:
        """Search radius per point (metres); the sensor is at the origin."""
        rng = np.linalg.norm(np.asarray(points, dtype=np.float64)[:, :2], axis=1)
        return np.maximum(self.r_min, self.beta * rng * self.alpha)

    def filter(self, points):
        n = len(points)
        if n == 0:
            return np.zeros(0, dtype=bool), None, None
        counts = build(points, self.backend).radius_count(points, self.radii(points)) - 1
        return counts >= self.min_neighbors, None, None
