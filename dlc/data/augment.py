"""Augmentation and noise injection for denoising samples (metres, sensor at the origin), and
intensity augmentation (:func:`augment_intensity`: gain, gamma, dropout, patches)."""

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


@dataclass
class IntensityAugmentConfig:
    """Random changes of the intensity channel (column 3, in ``[0, 1]``) so that a network
    cannot lean on one sensor's intensity semantics (calibrated reflectivity, raw return
    strength, another gain or response curve, no intensity at all). Per augmented view, in
    order: with ``dropout_prob`` the whole channel becomes one constant (0 with
    ``dropout_zero_prob``, else uniform in ``[0, 1]``) and nothing else is done; otherwise a
    global gain (log-uniform in ``gain``), a gamma ``i -> i ** gamma`` (log-uniform in
    ``gamma``), then ``patches`` balls (count uniform in the range, radius uniform in
    ``patch_radius_m`` metres around random points) with their own gain (log-uniform in
    ``patch_gain``). Results are clipped to ``[0, 1]``. ``prob``: chance that a view is
    augmented at all. ``enabled``: off, nothing is changed and nothing drawn (D-Net training's
    default, ``data.patch.intensity_augment.enabled``). Then, label-aware and independent of
    ``prob`` (:func:`darken_ghosts`): with ``ghost_prob`` the view's reflection ghosts get one
    more gain, log-uniform in ``ghost_gain`` (real glass reflections are about a twelfth as
    bright as the real surfaces beside them, the simulator's about half)."""

    enabled: bool = False
    prob: float = 0.8
    gain: tuple[float, float] = (0.5, 2.0)
    gamma: tuple[float, float] = (0.5, 2.0)
    dropout_prob: float = 0.1
    dropout_zero_prob: float = 0.5
    patches: tuple[int, int] = (0, 4)
    patch_radius_m: tuple[float, float] = (0.5, 3.0)
    patch_gain: tuple[float, float] = (0.3, 3.0)
    ghost_prob: float = 0.0
    ghost_gain: tuple[float, float] = (0.1, 1.0)


def _with_intensity(points: np.ndarray, intensity: np.ndarray) -> np.ndarray:
    """A float32 copy of ``points`` ``(N, 4)`` whose intensity is ``intensity`` clipped to
    ``[0, 1]``."""
    out = np.array(points, dtype=np.float32, copy=True)
    out[:, 3] = np.clip(intensity, 0.0, 1.0)
    return out


def scale_intensity(points: np.ndarray, gain: float) -> np.ndarray:
    """Intensities multiplied by ``gain``, clipped to ``[0, 1]`` (a copy)."""
    return _with_intensity(points, np.asarray(points)[:, 3] * gain)


def gamma_intensity(points: np.ndarray, gamma: float) -> np.ndarray:
    """Intensities ``i -> i ** gamma`` (``gamma > 0``; 0 and 1 stay), clipped (a copy)."""
    if not gamma > 0:
        raise ValueError(f"gamma must be > 0, got {gamma}")
    return _with_intensity(points, np.clip(np.asarray(points)[:, 3], 0.0, 1.0) ** gamma)


def constant_intensity(points: np.ndarray, value: float = 0.0) -> np.ndarray:
    """Every intensity set to ``value`` (a sensor or driver without intensity; a copy)."""
    return _with_intensity(points, np.full(len(points), value, np.float32))


def patch_intensity(
    points: np.ndarray, centres: np.ndarray, radii: np.ndarray, gains: np.ndarray
) -> np.ndarray:
    """Intensities of the points within ``radii[j]`` metres of ``centres[j]`` ``(K, 3)``
    multiplied by ``gains[j]`` (overlapping balls multiply), clipped (a copy)."""
    pts = np.asarray(points)
    factor = np.ones(len(pts), np.float64)
    for c, r, g in zip(np.asarray(centres), np.asarray(radii), np.asarray(gains), strict=True):
        inside = np.sum((pts[:, :3] - c[:3]) ** 2, axis=1) <= r * r
        factor[inside] *= g
    return _with_intensity(pts, pts[:, 3] * factor)


def _log_uniform(rng: np.random.Generator, bounds: tuple[float, float], size=None):
    lo, hi = np.log(bounds[0]), np.log(bounds[1])
    return np.exp(rng.uniform(lo, hi, size))


def augment_intensity(
    points: np.ndarray, rng: np.random.Generator, cfg: IntensityAugmentConfig
) -> np.ndarray:
    """One random intensity augmentation of ``points`` ``(N, 4)`` per ``cfg`` (a copy; x, y, z
    unchanged; without drawing from ``rng`` when ``cfg.enabled`` is off). See
    :class:`IntensityAugmentConfig` for the steps."""
    pts = np.asarray(points, dtype=np.float32)
    if not cfg.enabled or len(pts) == 0 or rng.uniform() >= cfg.prob:
        return pts.copy()
    if rng.uniform() < cfg.dropout_prob:
        value = 0.0 if rng.uniform() < cfg.dropout_zero_prob else float(rng.uniform())
        return constant_intensity(pts, value)
    out = scale_intensity(pts, float(_log_uniform(rng, cfg.gain)))
    out = gamma_intensity(out, float(_log_uniform(rng, cfg.gamma)))
    k = int(rng.integers(cfg.patches[0], cfg.patches[1] + 1))
    if k:
        centres = out[rng.integers(0, len(out), k), :3]
        radii = rng.uniform(*cfg.patch_radius_m, k)
        out = patch_intensity(out, centres, radii, _log_uniform(rng, cfg.patch_gain, k))
    return out


def darken_ghosts(
    intensity: np.ndarray, labels: np.ndarray, rng: np.random.Generator,
    cfg: IntensityAugmentConfig,
) -> np.ndarray:  # fmt: skip
    """``intensity`` ``(N,)`` with the reflection ghosts' (``labels == GHOST``) multiplied by
    one gain log-uniform in ``cfg.ghost_gain``, with chance ``cfg.ghost_prob`` (a copy; nothing
    drawn when ``cfg.enabled`` is off or ``ghost_prob`` is 0)."""
    out = np.array(intensity, dtype=np.float32, copy=True)
    if not cfg.enabled or cfg.ghost_prob <= 0 or rng.uniform() >= cfg.ghost_prob:
        return out
    ghost = np.asarray(labels) == GHOST
    out[ghost] = np.clip(out[ghost] * float(_log_uniform(rng, cfg.ghost_gain)), 0.0, 1.0)
    return out
