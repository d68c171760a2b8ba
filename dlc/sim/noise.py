"""Noise models of the simulated LiDAR and the label each one gives (``dlc.io.labels``).

Per ray, in this order (each ray gets at most one effect; parameters in ``configs/noise``):

1. **glass** (first surface is :data:`~dlc.sim.materials.GLASS`), probabilities per ray:
   ``reflect`` = ``reflect_normal + (reflect_grazing - reflect_normal) * (1 - |cos(incidence)|)``:
   the mirrored ray is cast from the glass; if it hits, the return is a **reflection ghost**
   placed along the *original* ray at the total path length (behind the glass), label GHOST;
   if it misses, no return. Otherwise with ``transmit`` the ray continues through the glass and
   returns what lies behind it (label GHOST too, detail TRANSMIT); with ``surface`` the glass
   itself returns a weak echo (label CLEAN); the rest give no return.
2. **mixed pixels**: a ray whose neighbour of the same beam (previous/next firing step) hit a
   surface more than ``edge_threshold_m`` and ``edge_relative`` x range away returns, with
   probability ``prob``, a range between the two (fraction uniform in ``fraction``), label MIXED.
3. **spurious outliers** (dust, rain, electronics): with ``prob`` per returning ray the range is
   replaced by a uniform one between ``min_range`` and the true range, label OUTLIER.
4. **weather** (falling snow or rain; only when the noise config has a ``weather`` block with
   ``rate`` > 0): each ray that met a surface meets a particle with probability ``rate``, at a
   range drawn as ``min_range + Exp(range_scale_m)``: detectable echoes from particles far
   smaller than the beam come from near the sensor. If the particle lies in front of the
   return and within ``max_range_m`` it replaces it (a single, strongest-return sensor), with
   reflectance uniform in ``intensity`` (a particle fills a small part of the beam), label
   WEATHER. Rays that hit nothing get no particle return (the simulator has no clean
   return for them).
5. **dropout**: each remaining return is lost with ``prob`` (plus ``low_intensity_prob`` when the
   echo is weaker than ``low_intensity``); lost returns only appear in ``clean/`` (see dlc.sim).
6. **range noise**: Gaussian, sigma = sensor ``range_sigma_m`` (+ ``foliage_extra_sigma_m`` on
   foliage), added to every return except outliers. Intensities get ``intensity_sigma`` noise.

Intensity (reflectance in [0, 1]) = albedo * (0.2 + 0.8 |cos(incidence)|) * exp(-range / 250 m);
ghosts are attenuated by ``glass.ghost_gain``, transmitted returns by ``glass.transmit_gain``,
glass surface echoes use the glass albedo.

The upper 16 bits of every label carry the detail: bits 16-23 the material of the first surface
on the ray, bits 24-31 the effect (:data:`EFFECTS`).
"""

from __future__ import annotations

import numpy as np

NONE, REFLECT, TRANSMIT, OUTLIER_FX, MIXED_FX, GLASS_ECHO, WEATHER_FX = 0, 1, 2, 3, 4, 5, 6
EFFECTS = {NONE: "none", REFLECT: "reflection", TRANSMIT: "transmission", OUTLIER_FX: "outlier",
           MIXED_FX: "mixed", GLASS_ECHO: "glass_echo", WEATHER_FX: "weather"}  # fmt: skip

DEFAULTS = {
    "enabled": True,
    "foliage_extra_sigma_m": 0.04,
    "glass": {
        "reflect_normal": 0.10,
        "reflect_grazing": 0.75,
        "transmit": 0.35,
        "surface": 0.35,
        "ghost_gain": 0.6,
        "transmit_gain": 0.5,
    },
    "mixed": {
        "prob": 0.5,
        "edge_threshold_m": 0.6,
        "edge_relative": 0.15,
        "fraction": [0.15, 0.85],
    },
    "outlier": {"prob": 0.004},
    "dropout": {"prob": 0.01, "low_intensity": 0.02, "low_intensity_prob": 0.3},
}

#: filled in only when a noise config has a ``weather`` block (clear weather otherwise, and the
#: config, its fingerprint and every random draw stay those of a sequence without weather)
WEATHER_DEFAULTS = {"rate": 0.0, "range_scale_m": 6.0, "max_range_m": 30.0,
                    "intensity": [0.0, 0.04]}  # fmt: skip


def merge_defaults(cfg: dict | None) -> dict:
    """Noise config with every missing key filled from :data:`DEFAULTS` (one level deep)."""
    cfg = dict(cfg or {})
    out = {}
    for key, value in DEFAULTS.items():
        if isinstance(value, dict):
            out[key] = {**value, **dict(cfg.get(key) or {})}
        else:
            out[key] = cfg.get(key, value)
    if cfg.get("weather") is not None:
        out["weather"] = {**WEATHER_DEFAULTS, **dict(cfg["weather"])}
    return out


def intensity(albedo: np.ndarray, cos_inc: np.ndarray, rng_m: np.ndarray) -> np.ndarray:
    """Noise-free reflectance of a Lambertian-ish surface (see module docstring)."""
    return albedo * (0.2 + 0.8 * np.abs(cos_inc)) * np.exp(-rng_m / 250.0)


def glass_reflect_prob(cos_inc: np.ndarray, glass: dict) -> np.ndarray:
    """Probability that a glass hit returns the reflected (ghost) path."""
    c = np.abs(cos_inc)
    return glass["reflect_normal"] + (glass["reflect_grazing"] - glass["reflect_normal"]) * (1 - c)


def reflect(directions: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Mirror ``directions`` (N, 3) about surfaces with ``normals`` (N, 3)."""
    dn = np.sum(directions * normals, axis=1, keepdims=True)
    return directions - 2 * dn * normals


def depth_edge_partner(r_clean: np.ndarray, neighbors: np.ndarray, threshold: float,
                       relative: float = 0.0) -> np.ndarray:  # fmt: skip
    """For each ray, the neighbour across a depth edge, or -1: the largest range jump, if it
    exceeds both ``threshold`` (m) and ``relative`` times the nearer range (so that grazing
    surfaces, whose range changes fast from ray to ray, are not edges).

    ``r_clean`` (N,) is inf for rays without a hit; both rays must hit."""
    with np.errstate(invalid="ignore"):
        jump = np.abs(r_clean[neighbors] - r_clean[:, None])
    jump = np.where(np.isfinite(jump), jump, 0.0)
    rows = np.arange(len(r_clean))
    best = np.argmax(jump, axis=1)
    partner = neighbors[rows, best]
    near = np.minimum(r_clean, np.where(np.isfinite(r_clean[partner]), r_clean[partner], np.inf))
    big = jump[rows, best]
    return np.where((big > threshold) & (big > relative * near), partner, -1)
