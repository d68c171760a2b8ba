"""Per-point normals by PCA of the k nearest neighbours, oriented toward the sensor."""

from __future__ import annotations

import numpy as np

from dlc.geometry.neighbors import NeighborIndex, build


def pca_normals(
    points: np.ndarray,
    k: int = 16,
    sensor: np.ndarray | None = None,
    index: NeighborIndex | None = None,
    backend: str = "kdtree",
    return_variation: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Unit normals ``float32 (N, 3)`` of ``(N, >=3)`` points (metres, any frame).

    The normal is the eigenvector of the smallest eigenvalue of the covariance of the ``k``
    nearest neighbours (the point included), flipped to point toward ``sensor`` (``(3,)``,
    same frame, default the origin, i.e. the sensor frame). With ``return_variation`` also
    the PCA surface variation ``λ0 / (λ0 + λ1 + λ2)`` in [0, 1/3] (a cheap curvature proxy).
    Fewer than 3 points give the sensor direction as normal and zero variation.
    """
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    n = len(xyz)
    s = np.zeros(3) if sensor is None else np.asarray(sensor, dtype=np.float64)
    to_sensor = s[None, :] - xyz
    norm = np.linalg.norm(to_sensor, axis=1, keepdims=True)
    default = np.where(norm > 0, to_sensor / np.maximum(norm, 1e-12), [[0.0, 0.0, 1.0]])
    if n < 3:
        out = default.astype(np.float32)
        return (out, np.zeros(n, np.float32)) if return_variation else out
    index = index if index is not None else build(xyz, backend)
    _, nb = index.knn(xyz, min(k, n))
    nbr = xyz[nb]  # (N, k, 3)
    centred = nbr - nbr.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred) / nbr.shape[1]
    evals, evecs = np.linalg.eigh(cov)  # ascending
    normals = evecs[:, :, 0]
    degenerate = evals[:, 1] <= 1e-12 * np.maximum(evals[:, 2], 1e-30)  # collinear/duplicates
    normals[degenerate] = default[degenerate]
    flip = np.einsum("ni,ni->n", normals, to_sensor) < 0
    normals[flip] *= -1
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    if not return_variation:
        return normals.astype(np.float32)
    total = evals.sum(axis=1)
    variation = np.where(total > 0, evals[:, 0] / np.maximum(total, 1e-30), 0.0)
    return normals.astype(np.float32), variation.astype(np.float32)
