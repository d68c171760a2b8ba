"""Mean curvature of point-cloud surfaces.

:func:`normal_section_curvature` follows Zhang et al. 2008 ("Curvature estimation of 3D point
cloud surfaces through the fitting of normal section curvatures"): for every neighbour ``q``
of ``p`` (normal ``n``) the normal-section curvature is the curvature of the circle through
``p`` and ``q`` tangent to the surface at ``p``, ``κ_n = -2 n·(q-p) / |q-p|²``; with ``θ`` the
angle of ``q-p`` projected on the tangent plane, Euler's formula in an arbitrary tangent
frame, ``κ_n(θ) = a cos²θ + 2b cosθ sinθ + c sin²θ``, is fitted by least squares; the
principal curvatures κ1, κ2 are the eigenvalues of ``[[a, b], [b, c]]`` and the mean
curvature is ``(κ1 + κ2)/2 = (a + c)/2``. Signs: positive when the surface bends away from
the normal (a sphere seen from outside with outward normals). Units: 1/metre.
:func:`surface_variation` is the cheap PCA alternative.
"""

from __future__ import annotations

import numpy as np

from dlc.geometry.neighbors import NeighborIndex, build
from dlc.geometry.normals import pca_normals


def normal_section_curvature(
    points: np.ndarray,
    normals: np.ndarray | None = None,
    k: int = 16,
    index: NeighborIndex | None = None,
    backend: str = "kdtree",
    return_principal: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean curvature ``float32 (N,)`` (1/m) of ``(N, >=3)`` points by Zhang et al. 2008.

    ``normals`` ``(N, 3)`` default to :func:`pca_normals` with the same ``k``. With
    ``return_principal`` also returns κ1 >= κ2 ``(N,)``. Points with fewer than 3 usable
    neighbours get 0.
    """
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    n_pts = len(xyz)
    if n_pts < 4:
        z = np.zeros(n_pts, np.float32)
        return (z, z, z) if return_principal else z
    index = index if index is not None else build(xyz, backend)
    if normals is None:
        normals = pca_normals(xyz, k=k, index=index)
    nrm = np.asarray(normals, dtype=np.float64)
    kk = min(k + 1, n_pts)
    _, nb = index.knn(xyz, kk)
    off = xyz[nb[:, 1:]] - xyz[:, None, :]  # (N, k, 3), self excluded
    d2 = np.einsum("nki,nki->nk", off, off)
    valid = d2 > 1e-18  # drops duplicates of p
    kappa = np.where(valid, -2.0 * np.einsum("nki,ni->nk", off, nrm) / np.maximum(d2, 1e-18), 0)
    # tangent frame (e1, e2) at each point
    helper = np.where(np.abs(nrm[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(nrm, helper)
    e1 /= np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-12)
    e2 = np.cross(nrm, e1)
    u = np.einsum("nki,ni->nk", off, e1)
    v = np.einsum("nki,ni->nk", off, e2)
    t = np.maximum(np.hypot(u, v), 1e-18)
    c, s = u / t, v / t
    design = np.stack([c * c, 2 * c * s, s * s], axis=-1) * valid[..., None]  # (N, k, 3)
    ata = np.einsum("nki,nkj->nij", design, design) + 1e-9 * np.eye(3)
    atb = np.einsum("nki,nk->ni", design, kappa)
    abc = np.linalg.solve(ata, atb[..., None])[..., 0]
    a, b, cc = abc[:, 0], abc[:, 1], abc[:, 2]
    mean = 0.5 * (a + cc)
    ok = valid.sum(axis=1) >= 3
    mean = np.where(ok, mean, 0.0)
    if not return_principal:
        return mean.astype(np.float32)
    disc = np.sqrt(np.maximum(0.25 * (a - cc) ** 2 + b * b, 0.0))
    k1 = np.where(ok, mean + disc, 0.0)
    k2 = np.where(ok, mean - disc, 0.0)
    return mean.astype(np.float32), k1.astype(np.float32), k2.astype(np.float32)


def surface_variation(points: np.ndarray, k: int = 16, backend: str = "kdtree") -> np.ndarray:
    """PCA surface variation ``λ0 / Σλ`` ``float32 (N,)`` (dimensionless, 0 on a plane)."""
    return pca_normals(points, k=k, backend=backend, return_variation=True)[1]


def curvature_weights(
    curvature: np.ndarray, floor: float = 0.2, quantile: float = 0.95
) -> np.ndarray:
    """Normalised curvature weights σ in ``[floor, 1]`` for L_Geo.

    ``|κ|`` is divided by its ``quantile`` (robust max) and clipped to [0, 1], then mapped to
    ``floor + (1 - floor) · κ̃`` so flat regions still carry weight ``floor``.
    """
    mag = np.abs(np.asarray(curvature, dtype=np.float64))
    if mag.size == 0:
        return mag.astype(np.float32)
    scale = np.quantile(mag, quantile)
    norm = np.clip(mag / scale, 0.0, 1.0) if scale > 0 else np.zeros_like(mag)
    return (floor + (1.0 - floor) * norm).astype(np.float32)
