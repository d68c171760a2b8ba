"""Trailing context: a keyframe described together with the keyframes of the last metres.

A sensor that sees all around describes a place with one scan. A narrow forward field of view
(Livox Avia: 70 deg) cannot: on an opposite-direction revisit it looks at what the first pass
had behind it, and two single scans share nothing. The keyframes of the last ``context_m``
metres of travel do: each pass has driven through what the other one looks at. With context, a
detector describes keyframe ``k`` by its cloud merged with the clouds of the earlier keyframes
at most ``context_m`` metres back along the trajectory, in ``k``'s LiDAR frame (chained with
their world_T_lidar poses, so the odometry's local accuracy is all it needs), voxel-downsampled
(the keyframe's own points first, so they win their voxels).

``context_m="auto"`` (:func:`resolve_context_m`): :data:`NARROW_FOV_CONTEXT_M` for a sensor
whose horizontal field of view is narrower than :data:`NARROW_FOV_DEG` (``fov_h_deg`` of the
sensor config, else measured on the first cloud, :func:`horizontal_coverage_deg`), 0 (the
keyframe alone) for sensors that see all around. The same :class:`TrailingContext` builds the
detectors' descriptions (:class:`dlc.loop.base.LoopDetector`) and LC-Net's training inputs
(:mod:`dlc.data.loop_pairs`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np

from dlc.errors import ConfigError
from dlc.geometry.voxel import voxel_downsample_indices
from dlc.keyframes import merge_local_map

#: a horizontal field of view below this (degrees) gets trailing context with ``auto``
NARROW_FOV_DEG = 180.0
#: ``auto`` context for narrow fields of view (metres of travel). Chosen on the Livox Avia
#: validation sequence 39 (17 same- and 28 opposite-direction revisits within 4 m): the share
#: whose OverlapNet overlap exceeds LC-Net's 0.3 positive threshold, same / opposite, was
#: 0.94 / 0.00 for the keyframe alone, 0.71 / 0.00 with 20 m, 0.71 / 0.46 with 30 m,
#: 0.71 / 0.64 with 40 m, 0.65 / 0.61 with 45 m and 0.59 / 0.57 with 60 m.
NARROW_FOV_CONTEXT_M = 40.0
#: voxel size of the merged description (metres)
CONTEXT_VOXEL_M = 0.25
#: azimuth bins of :func:`horizontal_coverage_deg`
_COVERAGE_BINS = 360


def horizontal_coverage_deg(points: np.ndarray, min_range_m: float = 0.5) -> float:
    """Degrees of azimuth (around the LiDAR's z axis) in which ``points`` ``(N, 3+)`` (LiDAR
    frame) have at least one return farther than ``min_range_m``, in 1-degree bins."""
    pts = np.asarray(points)[:, :3]
    pts = pts[np.linalg.norm(pts[:, :2], axis=1) > min_range_m]
    if len(pts) == 0:
        return 0.0
    az = np.arctan2(pts[:, 1], pts[:, 0])
    bins = np.floor((az + np.pi) / (2 * np.pi) * _COVERAGE_BINS).astype(np.int64)
    return float(len(np.unique(np.clip(bins, 0, _COVERAGE_BINS - 1))) * 360.0 / _COVERAGE_BINS)


def horizontal_fov_deg(
    sensor: Mapping[str, Any] | str | None, sample_points: np.ndarray | None = None
) -> tuple[float | None, str]:
    """``(degrees, source)``: the sensor config's ``fov_h_deg`` (``"sensor config"``), else the
    azimuth coverage of ``sample_points`` (``"measured on the first scan"``); ``(None, "")``
    without either."""
    fov = sensor.get("fov_h_deg") if isinstance(sensor, Mapping) else None
    if fov is not None:
        return float(fov), "sensor config"
    if sample_points is not None and len(sample_points):
        return horizontal_coverage_deg(sample_points), "measured on the first scan"
    return None, ""


def is_narrow_fov(
    sensor: Mapping[str, Any] | str | None, sample_points: np.ndarray | None = None
) -> bool | None:
    """Whether the horizontal field of view (:func:`horizontal_fov_deg`) is below
    :data:`NARROW_FOV_DEG`; None when neither the sensor nor ``sample_points`` tell."""
    fov, _ = horizontal_fov_deg(sensor, sample_points)
    return None if fov is None else fov < NARROW_FOV_DEG


def resolve_context_m(
    setting: float | str | None,
    sensor: Mapping[str, Any] | str | None = None,
    sample_points: np.ndarray | None = None,
) -> float | None:
    """Metres of trailing context for ``setting`` (a number, or ``auto``).

    ``auto``: :data:`NARROW_FOV_CONTEXT_M` for a narrow field of view (:func:`is_narrow_fov`),
    else 0. Returns None when ``auto`` can tell neither way (decide on the first cloud)."""
    if setting is None:
        return 0.0
    if isinstance(setting, str):
        if setting == "auto":
            narrow = is_narrow_fov(sensor, sample_points)
            return None if narrow is None else (NARROW_FOV_CONTEXT_M if narrow else 0.0)
        try:
            setting = float(setting)
        except ValueError:
            raise ConfigError(
                f"loop context_m must be a number of metres or auto, got {setting!r}"
            ) from None
    value = float(setting)
    if not value >= 0:
        raise ConfigError(f"loop context_m must be >= 0 metres, got {value}")
    return value


def context_decision(sensor: Mapping[str, Any] | str | None, sample_points: np.ndarray) -> str:
    """The ``auto`` decision for a recording, in words (``scripts/inspect_data.py``)."""
    fov, source = horizontal_fov_deg(sensor, sample_points)
    if fov is None:  # an empty first scan: nothing is seen
        fov, source = 0.0, "measured on the first scan"
    view = f"horizontal field of view {fov:.0f} deg ({source})"
    if fov < NARROW_FOV_DEG:
        return (
            f"{NARROW_FOV_CONTEXT_M:.0f} m of trailing keyframes: {view} < {NARROW_FOV_DEG:.0f} deg"
        )
    return f"none, each keyframe alone: {view}"


class TrailingContext:
    """The clouds of the last ``distance_m`` metres of keyframes, and descriptions with them.

    Call :meth:`describe` for a keyframe, then :meth:`push` it (keyframes in trajectory
    order). ``travelled_m`` is the distance travelled from the first keyframe (metres), poses
    are world_T_lidar."""

    def __init__(self, distance_m: float, voxel_m: float = CONTEXT_VOXEL_M):
        self.distance_m = float(distance_m)
        self.voxel_m = float(voxel_m)
        self._entries: deque[tuple[float, np.ndarray, np.ndarray]] = deque()

    def _drop_older_than(self, travelled_m: float) -> None:
        while self._entries and self._entries[0][0] < travelled_m - self.distance_m:
            self._entries.popleft()

    def describe(self, cloud: np.ndarray, pose: np.ndarray, travelled_m: float) -> np.ndarray:
        """``cloud`` ``(N, C)`` (its LiDAR frame) merged with the buffered keyframes at most
        ``distance_m`` back from ``travelled_m``, voxel-downsampled (the cloud itself when
        ``distance_m`` is 0)."""
        if self.distance_m <= 0:
            return cloud
        self._drop_older_than(travelled_m)
        # nearest keyframes first after the keyframe's own points: they win shared voxels
        entries = list(reversed(self._entries))
        merged, _ = merge_local_map(
            pose, [pose] + [p for _, p, _ in entries], [cloud] + [c for _, _, c in entries],
            voxel_size_m=self.voxel_m,
        )  # fmt: skip
        return merged

    def push(self, cloud: np.ndarray, pose: np.ndarray, travelled_m: float) -> None:
        """Buffer a keyframe's cloud (voxel-downsampled) for the next descriptions."""
        if self.distance_m <= 0:
            return
        cloud = np.asarray(cloud)
        if len(cloud):
            cloud = cloud[voxel_downsample_indices(cloud, self.voxel_m)]
        self._entries.append((float(travelled_m), np.asarray(pose, dtype=np.float64), cloud))
        self._drop_older_than(travelled_m)


def with_context(
    clouds: list[np.ndarray], poses: np.ndarray, travelled_m: np.ndarray, distance_m: float
) -> list[np.ndarray]:
    """Every keyframe's description (:class:`TrailingContext`), keyframes in trajectory order
    with ``poses`` ``(K, 4, 4)`` world_T_lidar and ``travelled_m`` ``(K,)``."""
    if distance_m <= 0:
        return list(clouds)
    ctx = TrailingContext(distance_m)
    out = []
    for cloud, pose, t in zip(clouds, poses, travelled_m, strict=True):
        out.append(ctx.describe(cloud, pose, float(t)))
        ctx.push(cloud, pose, float(t))
    return out
