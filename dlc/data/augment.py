"""Augmentation and noise injection for denoising samples (metres, sensor at the origin)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlc.io.labels import GHOST, MIXED, OUTLIER


@dataclass
class AugmentConfig:
    """Random rigid-similarity augmentation: yaw, small tilt, isotropic scale, jitter."""

    yaw: bool = True  # uniform rotation about z (about the sensor)
    tilt_deg: float = 5.0  # max roll/pitch
    scale: tuple[float, float] = (0.9, 1.1)
    jitter_m: float = 0.005  # Gaussian sigma added to the input points only


def random_similarity(rng: np.random.Generator, cfg: AugmentConfig) -> tuple[np.ndarray, float]:
    """A random rotation ``(3, 3)`` and scale, both about the origin (the sensor)."""
    from dlc.geometry.se3 import exp_so3

    yaw = rng.uniform(0, 2 * np.pi) if cfg.yaw else 0.0
    tilt = np.deg2rad(cfg.tilt_deg) * rng.uniform(-1, 1, size=2)
    rot = exp_so3(np.array([0.0, 0.0, yaw])) @ exp_so3(np.array([tilt[0], tilt[1], 0.0]))
    scale = float(rng.uniform(*cfg.scale))
    return rot, scale


def inject_noise(
    points: np.ndarray,
    rng: np.random.Generator,
    outlier_frac: float = 0.02,
    ghost_frac: float = 0.03,
    mixed_frac: float = 0.01,
    range_sigma_m: float = 0.02,
    min_range_m: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Noisy copy of a clean ``(N, 4)`` cloud (sensor at the origin) with noise labels.

    Point-cloud analogues of the simulator's models (:mod:`dlc.sim.noise`), for real clouds
    without rays: Gaussian range noise on every clean point; **outliers** at a uniform range
    between ``min_range_m`` and the true range along a random point's ray; **ghosts**: a random
    contiguous block of points mirrored across a random vertical plane behind it (as a glass
    reflection would), attenuated; **mixed pixels** between a point and a farther point of a
    similar direction. Returns ``(points float32 (M, 4), labels uint32 (M,))``.
    """
    pts = np.asarray(points, dtype=np.float32)
    n = len(pts)
    if n == 0:
        return pts.copy(), np.zeros(0, np.uint32)
    xyz = pts[:, :3].astype(np.float64)
    rng_m = np.linalg.norm(xyz, axis=1)
    dirs = xyz / np.maximum(rng_m, 1e-6)[:, None]
    noisy = xyz + dirs * rng.normal(0, range_sigma_m, n)[:, None]
    out = [np.c_[noisy, pts[:, 3]]]
    labels = [np.zeros(n, np.uint32)]
    # outliers
    k = int(round(outlier_frac * n))
    if k:
        i = rng.integers(0, n, k)
        r = rng.uniform(min(min_range_m, 0.5 * rng_m[i].min()), rng_m[i])
        out.append(np.c_[dirs[i] * r[:, None], rng.uniform(0, 0.2, k)])
        labels.append(np.full(k, OUTLIER, np.uint32))
    # ghosts: mirror a block of points across a vertical plane through a random point
    k = int(round(ghost_frac * n))
    if k:
        c = xyz[rng.integers(0, n)]
        order = np.argsort(np.linalg.norm(xyz[:, :2] - c[:2], axis=1))[:k]
        normal = np.r_[c[:2] / max(np.linalg.norm(c[:2]), 1e-6), 0.0]  # plane faces the sensor
        plane_d = float(normal @ c) + rng.uniform(0.5, 2.0)  # plane in front of the block
        g = xyz[order]
        mirrored = g - 2 * ((g @ normal) - plane_d)[:, None] * normal[None, :]
        mirrored = np.where(((mirrored @ normal) > plane_d)[:, None], mirrored, g + 2 * normal)
        out.append(np.c_[mirrored, 0.3 * pts[order, 3]])
        labels.append(np.full(k, GHOST, np.uint32))
    # mixed pixels between a point and another one farther away
    k = int(round(mixed_frac * n))
    if k:
        i, j = rng.integers(0, n, k), rng.integers(0, n, k)
        far = np.maximum(rng_m[i], rng_m[j])
        near = np.minimum(rng_m[i], rng_m[j])
        r = near + rng.uniform(0.2, 0.8, k) * (far - near)
        out.append(np.c_[dirs[i] * r[:, None], pts[i, 3]])
        labels.append(np.full(k, MIXED, np.uint32))
    return np.concatenate(out).astype(np.float32), np.concatenate(labels)
