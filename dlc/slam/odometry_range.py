"""KISS-ICP's range (and so its map voxel) from a recording's own range distribution.

KISS-ICP keeps returns up to ``max_range_m`` and sizes its map voxels ``max_range_m / 100``.
Its 100 m default suits a car's spinning LiDAR; a handheld narrow-field sensor or an indoor
recording returns most points within a few metres, and 1 m voxels then leave too few points
to register. ``odometry.max_range_m: auto`` (the default of ``sensor=auto``, so of
``dataset=generic`` and ``dataset=rosbag``) takes the range from the scans instead
(:attr:`RangeProfile.odometry_max_range_m`): :data:`RANGE_FACTOR` times the
:data:`RANGE_PERCENTILE`-th percentile of the ranges of :data:`SAMPLE_SCANS` scans spread over
the recording, rounded to 5 m and kept within :data:`RANGE_LIMITS_M`. The named sensors keep
their configs' ranges.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from dlc.errors import ConfigError, DataError
from dlc.io.frame import Sequence

log = logging.getLogger(__name__)

#: the percentile of the ranges the rule scales (robust to a few far returns)
RANGE_PERCENTILE = 90.0
#: max_range_m = factor x that percentile. Chosen on the simulated validation sequences and
#: the shared real recording (``docs/real-data.md``, "Odometry range from the data")
RANGE_FACTOR = 2.5
#: the rule's result stays within these metres (KISS-ICP's own default is the upper bound)
RANGE_LIMITS_M = (20.0, 100.0)
#: scans read, evenly spaced over the recording
SAMPLE_SCANS = 20
#: returns closer than this (metres) are the sensor's housing or invalid, not the scene
_MIN_RETURN_M = 0.3


@dataclass(frozen=True)
class RangeProfile:
    """Range percentiles (metres) of a recording's returns: ``{50: .., 90: .., 99: ..}``,
    from ``scans`` scans holding ``points`` returns farther than 0.3 m."""

    percentiles: dict[float, float]
    scans: int
    points: int

    @property
    def odometry_max_range_m(self) -> float:
        """The ``auto`` KISS-ICP range for these returns (metres, see the module docstring)."""
        lo, hi = RANGE_LIMITS_M
        value = RANGE_FACTOR * self.percentiles[RANGE_PERCENTILE]
        return float(min(hi, max(lo, 5.0 * round(value / 5.0))))

    def describe(self) -> str:
        """The percentiles in words, e.g. ``median 10.7 m, 90% within 24.0 m, 99% within ..``."""
        p = self.percentiles
        return (f"median {p[50.0]:.1f} m, 90% within {p[90.0]:.1f} m, 99% within "
                f"{p[99.0]:.1f} m ({self.points} returns of {self.scans} scans)")  # fmt: skip


def range_profile(sequence: Sequence, scans: int = SAMPLE_SCANS) -> RangeProfile:
    """The :class:`RangeProfile` of up to ``scans`` scans evenly spaced over ``sequence``."""
    if len(sequence) == 0:
        raise DataError(sequence.path, "no scans to take the odometry range from")
    picks = np.unique(np.linspace(0, len(sequence) - 1, min(scans, len(sequence))).astype(int))
    ranges = [np.linalg.norm(sequence[int(i)].points[:, :3], axis=1) for i in picks]
    r = np.concatenate(ranges)
    r = r[np.isfinite(r) & (r > _MIN_RETURN_M)]
    if len(r) == 0:
        raise DataError(
            sequence.path,
            "no return farther than 0.3 m in the sampled scans: set odometry.max_range_m",
        )
    qs = (50.0, RANGE_PERCENTILE, 99.0)
    values = np.percentile(r, qs)
    return RangeProfile({q: float(v) for q, v in zip(qs, values, strict=True)}, len(picks), len(r))


def resolve_max_range(setting: float | str, sequence: Sequence | None) -> float:
    """``odometry.max_range_m``: a number of metres as given, or ``auto``: the recording's
    :attr:`RangeProfile.odometry_max_range_m` (KISS-ICP's 100 m when no sequence is known)."""
    if isinstance(setting, str):
        if setting != "auto":
            try:
                setting = float(setting)
            except ValueError:
                raise ConfigError(
                    f"odometry.max_range_m={setting!r}: give metres or auto"
                ) from None
        elif sequence is None:
            return RANGE_LIMITS_M[1]
        else:
            profile = range_profile(sequence)
            log.info("odometry.max_range_m=auto: %g m from the scans' ranges (%s)",
                     profile.odometry_max_range_m, profile.describe())  # fmt: skip
            return profile.odometry_max_range_m
    value = float(setting)
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"odometry.max_range_m={setting!r}: give metres > 0 or auto")
    return value
