"""Ray casting against a world mesh with ``open3d.t.geometry.RaycastingScene`` (Embree)."""

from __future__ import annotations

import numpy as np
import open3d as o3d

from dlc.sim.mesh import Mesh


class RayCaster:
    """First-hit queries on a static mesh. ``nthreads`` = Embree threads (0 = all cores)."""

    def __init__(self, mesh: Mesh, nthreads: int = 2):
        self.nthreads = int(nthreads)
        self.scene = o3d.t.geometry.RaycastingScene(nthreads=self.nthreads)
        self.scene.add_triangles(
            o3d.core.Tensor(mesh.vertices.astype(np.float32)),
            o3d.core.Tensor(mesh.triangles.astype(np.uint32)),
        )
        self.materials = mesh.materials
        self.reflectivity = mesh.reflectivity

    def cast(self, origins: np.ndarray, directions: np.ndarray):
        """Cast rays (world frame; ``directions`` unit). Returns ``t`` (N,) float64 distance in m
        (inf on a miss), ``prim`` (N,) int64 triangle index (-1 on a miss), ``normal`` (N, 3)."""
        rays = np.concatenate([origins, directions], axis=1).astype(np.float32)
        if len(rays) == 0:
            return np.zeros(0), np.zeros(0, np.int64), np.zeros((0, 3))
        out = self.scene.cast_rays(o3d.core.Tensor(rays), nthreads=self.nthreads)
        t = out["t_hit"].numpy().astype(np.float64)
        prim = out["primitive_ids"].numpy().astype(np.int64)
        hit = np.isfinite(t)
        prim[~hit] = -1
        normal = out["primitive_normals"].numpy().astype(np.float64)
        return t, prim, normal
