"""The intensity contract: readers hand the pipeline intensity in ``[0, 1]``.

KITTI and dlc's simulator store reflectance in 0-1; most Velodyne, Hesai and Livox drivers give
0-255, Ouster 16-bit values. A sensor config states the raw scale of its recordings
(``intensity_scale: 1 | 255 | 65535``) or ``auto``: the scale is then inferred from the largest
finite intensity of the first scan(s) (at most 1: scale 1; at most 255: 255; else 65535) and
logged. Readers divide by the scale and clip to ``[0, 1]``; :class:`IntensityScale` counts the
values it clipped and warns once per sequence. ``raw`` hands the file's values through as they
are (the evaluation's comparison rows).
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from dlc.errors import ConfigError, DataError

log = logging.getLogger(__name__)

#: raw scales dlc knows by name; any positive number is accepted as well
KNOWN_SCALES = (1.0, 255.0, 65535.0)
#: the ``intensity_scale`` setting that keeps the file's values as they are (no contract)
RAW = "raw"
#: ``auto`` infers the scale from the first readable scan among this many
PROBE_SCANS = 10


def _is(setting: object, word: str) -> bool:
    return isinstance(setting, str) and setting.strip().lower() == word


def is_auto(setting: float | int | str | None) -> bool:
    """Whether ``setting`` asks for the scale to be inferred (``auto`` or None)."""
    return setting is None or _is(setting, "auto")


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


def resolve_intensity_scale(
    setting: float | int | str | None, intensity: np.ndarray
) -> float | None:
    """The scale to divide by: ``setting`` when it is a number, inferred from ``intensity``
    when it is ``auto`` (or None), logged either way; None for ``raw`` (values kept)."""
    if _is(setting, RAW):
        log.info("intensity_scale=raw: intensities kept as the files hold them")
        return None
    if is_auto(setting):
        scale = infer_intensity_scale(intensity)
        log.info("intensity scale inferred from the recording: %g", scale)
        return scale
    try:
        scale = float(setting)
    except (TypeError, ValueError):
        raise ConfigError(
            f"intensity_scale={setting!r}: give the sensor's raw scale (1, 255, 65535), auto or raw"
        ) from None
    if not scale > 0:
        raise ConfigError(f"intensity_scale={setting!r}: the raw scale must be positive")
    return scale


def normalise_intensity(points: np.ndarray, scale: float | None) -> np.ndarray:
    """``points`` ``(N, 4)`` with column 3 divided by ``scale`` and clipped to ``[0, 1]``
    (a copy when anything changes; the input when ``scale`` is None, or 1 with all values in
    range)."""
    if scale is None:
        return points
    intensity = points[:, 3]
    if scale == 1.0 and (len(intensity) == 0 or (intensity.min() >= 0 and intensity.max() <= 1)):
        return points
    out = np.array(points, dtype=np.float32, copy=True)
    out[:, 3] = np.clip(intensity / scale, 0.0, 1.0)
    return out


def first_intensities(paths: Sequence[Path], read: Callable[[Path], np.ndarray]) -> np.ndarray:
    """The finite intensities of the first scan of ``paths`` (at most :data:`PROBE_SCANS`) that
    ``read`` (path -> ``(N, 4)``) reads and that has a positive one; empty when none has: an
    unreadable or all-dark first scan does not decide the scale."""
    for path in paths[:PROBE_SCANS]:
        try:
            intensity = np.asarray(read(path))[:, 3]
        except (DataError, OSError):
            continue
        intensity = intensity[np.isfinite(intensity)]
        if len(intensity) and intensity.max() > 0:
            return intensity
    return np.zeros(0, np.float32)


def count_outside(intensity: np.ndarray, scale: float) -> int:
    """How many finite ``intensity`` values lie outside ``[0, scale]`` (clipped once divided)."""
    values = np.asarray(intensity)
    return int(np.count_nonzero((values < 0) | (values > scale)))


class IntensityScale:
    """One sequence's intensity scale, resolved once (:func:`resolve_intensity_scale`; for
    ``auto`` from ``sample()``, called only then), applied to every scan it reads.

    Values outside ``[0, 1]`` after the division are clipped and counted in ``clipped``; the
    first scan with any gives one warning (naming ``source``) that says how to set the scale.

    Args:
        setting: ``auto`` | a number (1, 255, 65535, ...) | ``raw``.
        sample: the intensities to infer the scale from (the first readable scan).
        source: the sequence's path, for messages.
    """

    def __init__(
        self, setting: float | int | str | None, sample: Callable[[], np.ndarray], source: Path
    ):
        self.setting = setting
        self.source = source
        self.scale = resolve_intensity_scale(setting, sample() if is_auto(setting) else [])
        self.clipped = 0

    def describe(self) -> float | str:
        """The scale for ``meta["intensity_scale"]``: a number, or ``raw``."""
        return RAW if self.scale is None else self.scale

    def __call__(self, points: np.ndarray, where: Path | str) -> np.ndarray:
        """``points`` ``(N, 4)`` of the scan read from ``where`` per the contract."""
        if self.scale is None or len(points) == 0:
            return points
        outside = count_outside(points[:, 3], self.scale)
        if outside:
            if not self.clipped:
                warnings.warn(
                    f"{where}: {outside} of {len(points)} intensities lie outside"
                    f" [0, {self.scale:g}] (intensity_scale={self.setting}: divided by"
                    f" {self.scale:g}) and were clipped to [0, 1]; later scans of {self.source}"
                    " are clipped without a warning, counted in the sequence's"
                    " intensity.clipped. If the recording's raw scale is larger, set it:"
                    " sensor.intensity_scale=255 or 65535 (or dataset.intensity_scale)",
                    stacklevel=3,
                )
            self.clipped += outside
        return normalise_intensity(points, self.scale)
