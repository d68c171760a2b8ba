"""The intensity contract: readers hand the pipeline intensity in ``[0, 1]``.

KITTI and dlc's simulator store reflectance in 0-1; most Velodyne, Hesai and Livox drivers give
0-255, Ouster 16-bit values. A sensor config states the raw scale of its recordings
(``intensity_scale: 1 | 255 | 65535``) or ``auto``: the scale is then inferred from the largest
finite intensity of the first scan(s) (at most 1: scale 1; at most 255: 255; else 65535) and
logged. Readers divide by the scale and clip to ``[0, 1]``.
"""

from __future__ import annotations

import logging

import numpy as np

from dlc.errors import ConfigError

log = logging.getLogger(__name__)

#: raw scales dlc knows by name; any positive number is accepted as well
KNOWN_SCALES = (1.0, 255.0, 65535.0)


def infer_intensity_scale(intensity: np.ndarray) -> float:
    """The raw scale of ``intensity`` values: 1, 255 or 65535, from their finite maximum."""
    values = np.asarray(intensity, dtype=np.float64)
    values = values[np.isfinite(values)]
    top = float(values.max()) if len(values) else 0.0
    if top <= 1.0:
        return 1.0
    if top <= 255.0:
        return 255.0
    return 65535.0


def resolve_intensity_scale(setting: float | int | str | None, intensity: np.ndarray) -> float:
    """The scale to divide by: ``setting`` when it is a number, inferred when it is ``auto``
    (or None), logged either way."""
    if setting is None or (isinstance(setting, str) and setting.strip().lower() == "auto"):
        scale = infer_intensity_scale(intensity)
        log.info("intensity scale inferred from the recording: %g", scale)
        return scale
    try:
        scale = float(setting)
    except (TypeError, ValueError):
        raise ConfigError(
            f"intensity_scale={setting!r}: give the sensor's raw scale (1, 255, 65535) or auto"
        ) from None
    if not scale > 0:
        raise ConfigError(f"intensity_scale={setting!r}: the raw scale must be positive")
    return scale


def normalise_intensity(points: np.ndarray, scale: float) -> np.ndarray:
    """``points`` ``(N, 4)`` with column 3 divided by ``scale`` and clipped to ``[0, 1]``
    (a copy when anything changes; the input when ``scale`` is 1 and all values are in range)."""
    intensity = points[:, 3]
    if scale == 1.0 and (len(intensity) == 0 or (intensity.min() >= 0 and intensity.max() <= 1)):
        return points
    out = np.array(points, dtype=np.float32, copy=True)
    out[:, 3] = np.clip(intensity / scale, 0.0, 1.0)
    return out
