"""Voxel-grid helpers (metres)."""

from __future__ import annotations

import numpy as np


def voxel_keys(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """Integer voxel coordinates ``int64 (N, 3)`` of ``(N, >=3)`` points."""
    if voxel_size <= 0:
        raise ValueError(f"voxel_size must be > 0, got {voxel_size}")
    return np.floor(np.asarray(points)[:, :3] / voxel_size).astype(np.int64)


_PACK_BITS = 21  # per axis: +-2^20 voxels (+-52 km at 5 cm)


def packed_voxel_keys(points: np.ndarray, voxel_size: float) -> np.ndarray | None:
    """One ``int64`` key per point for its voxel (21 bits per axis), or None when the cloud
    spans more voxels than that. A 1-D unique on these is ~20x faster than on ``(N, 3)`` rows."""
    keys = voxel_keys(points, voxel_size)
    lo = keys.min(axis=0)
    keys = keys - lo
    if keys.max(initial=0) >= (1 << _PACK_BITS):
        return None
    return (keys[:, 0] << (2 * _PACK_BITS)) | (keys[:, 1] << _PACK_BITS) | keys[:, 2]


def voxel_downsample_indices(
    points: np.ndarray, voxel_size: float, rng: np.random.Generator | None = None
) -> np.ndarray:
    """Indices (sorted) of one point per occupied voxel: the first, or a random one with ``rng``."""
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    packed = packed_voxel_keys(points, voxel_size)
    keys = voxel_keys(points, voxel_size) if packed is None else packed
    order = rng.permutation(n) if rng is not None else np.arange(n)
    _, first = np.unique(keys[order], axis=0 if packed is None else None, return_index=True)
    return np.sort(order[first])


def voxel_representatives(points: np.ndarray, voxel_size: float) -> tuple[np.ndarray, np.ndarray]:
    """``(representatives, owner)``: the index of the first point of every occupied voxel (in
    voxel-key order) and, per point, the position in ``representatives`` of its voxel's."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    packed = packed_voxel_keys(points, voxel_size)
    keys = voxel_keys(points, voxel_size) if packed is None else packed
    _, first, owner = np.unique(keys, axis=0 if packed is None else None, return_index=True,
                                return_inverse=True)  # fmt: skip
    return first.astype(np.int64), owner.reshape(-1).astype(np.int64)


def voxel_downsample(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """One point (the first) per voxel; keeps all columns."""
    return np.asarray(points)[voxel_downsample_indices(points, voxel_size)]


def voxel_downsample_xyz(points: np.ndarray, voxel_size_m: float) -> np.ndarray:
    """``float64 (M, 3)``: the xyz of ``points`` ``(N, 3+)``, one point per ``voxel_size_m``
    voxel (as given when the size is not positive or the cloud is empty)."""
    xyz = np.asarray(points)[:, :3].astype(np.float64)
    return voxel_downsample(xyz, voxel_size_m) if len(xyz) and voxel_size_m > 0 else xyz
