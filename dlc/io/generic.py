"""A folder of scans (``.bin`` / ``.pcd`` / ``.ply``), sorted naturally, with optional poses.

Per-point time: a ``.pcd`` / ``.ply`` scan's ``t``, ``time``, ``timestamp`` or ``offset_time``
field (``time_field=auto``; a name, or ``none`` to ignore them) becomes ``Frame.timestamps``,
float64 seconds relative to the frame time, by the rules of :mod:`dlc.io.point_time` for a
file without a stamp: relative values as they are, absolute ones counted from the scan's
earliest point. Decided once from the first readable scan, kept in ``meta["point_time"]``.
``.bin`` scans have no per-point times.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from natsort import natsorted

from dlc.errors import DataError
from dlc.geometry.se3 import make_pose
from dlc.io.frame import Frame, Sequence
from dlc.io.intensity import PROBE_SCANS, IntensityScale, first_intensities
from dlc.io.kitti import read_bin_rows, read_pose_matrix_file, read_times
from dlc.io.pcd import pcd_points, read_pcd_fields
from dlc.io.ply import ply_points, read_ply_vertices
from dlc.io.point_time import TIME_FIELDS, PointTimeRule, detect_point_time
from dlc.io.validation import (
    POSES_FORMATS,
    check_choice,
    check_count,
    check_scan,
    check_scan_period,
    finite_rows,
)

SCAN_SUFFIXES = (".bin", ".pcd", ".ply")


def _read_scan(path: Path) -> tuple[np.ndarray, Mapping[str, np.ndarray]]:
    """The ``(N, 4)`` rows of a ``.bin`` / ``.pcd`` / ``.ply`` scan, unchecked, and every
    per-point field of the file by name (``.bin``: none)."""
    suffix = path.suffix.lower()
    if suffix == ".bin":
        return read_bin_rows(path), {}
    if suffix == ".pcd":
        fields = read_pcd_fields(path)
        return pcd_points(fields), fields
    if suffix == ".ply":
        vertices = read_ply_vertices(path)
        return ply_points(vertices), vertices
    raise DataError(path, f"unsupported scan type {suffix!r}; use one of {SCAN_SUFFIXES}")


def _read_points(path: Path) -> np.ndarray:
    """The ``(N, 4)`` rows of a ``.bin`` / ``.pcd`` / ``.ply`` scan, unchecked."""
    return _read_scan(path)[0]


def read_any_scan(path: str | Path, *, nonfinite: str = "raise", allow_empty: bool = False):
    """Read one scan from ``.bin`` (KITTI float32 x4), ``.pcd`` or ``.ply`` as ``(N, 4)``
    (intensity as the file holds it); validates NaN/inf and emptiness."""
    path = Path(path)
    return check_scan(_read_points(path), path, nonfinite=nonfinite, allow_empty=allow_empty)


def read_tum_poses(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a TUM trajectory (``t x y z qx qy qz qw``) as ``(times (T,), poses (T, 4, 4))``."""
    from scipy.spatial.transform import Rotation

    path = Path(path)
    if not path.is_file():
        raise DataError(path, "pose file does not exist")
    try:
        data = np.loadtxt(path, ndmin=2, comments="#")
    except ValueError as err:
        raise DataError(path, f"not a TUM trajectory ({err})") from None
    if data.shape[1] != 8:
        raise DataError(path, f"a TUM trajectory has 8 columns, got {data.shape[1]}")
    rot = Rotation.from_quat(data[:, 4:8]).as_matrix()
    poses = np.stack([make_pose(r, t) for r, t in zip(rot, data[:, 1:4], strict=True)])
    return data[:, 0], poses


class GenericFolderSequence(Sequence):
    """Scans in one folder, naturally sorted (``scan2`` before ``scan10``). Intensities follow
    :mod:`dlc.io.intensity` (``[0, 1]``; the scale is kept in ``meta["intensity_scale"]``).

    Args:
        path: folder holding ``.bin`` / ``.pcd`` / ``.ply`` scans (one type or mixed).
        poses: optional pose file in the LiDAR frame: KITTI ``3x4`` rows or TUM (``.tum``
            suffix or ``poses_format="tum"``). world_T_lidar, no calibration applied.
        times: optional ``times.txt``; otherwise the TUM pose file's stamps, else frames
            ``scan_period_s`` apart (``meta["times_from"]`` says which).
        intensity_scale: the scans' raw intensity scale (1, 255, 65535), ``auto`` (inferred
            from the first readable scan) or ``raw`` (the file's values as they are).
        time_field: per-point time field name, ``auto`` (the first of
            :data:`~dlc.io.point_time.TIME_FIELDS` the first readable scan has) or ``none``.
        nonfinite: ``"drop"`` rows with NaN/inf (with their times; one warning per sequence:
            organised clouds mark missing returns with NaN, the default) or ``"raise"``.
        reading: how frames are read, the other keywords of
            :meth:`dlc.io.frame.Sequence._take_reading` (``allow_empty``, ...).
    """

    def __init__(
        self,
        path: str | Path,
        poses: str | Path | None = None,
        times: str | Path | None = None,
        *,
        poses_format: str = "auto",
        scan_period_s: float = 0.1,
        intensity_scale: float | int | str = "auto",
        time_field: str | None = "auto",
        nonfinite: str = "drop",
        **reading: Any,
    ):
        self._take_reading(nonfinite=nonfinite, **reading)
        self._dropped_nonfinite = False
        check_choice("dataset.poses_format", poses_format, POSES_FORMATS)
        check_scan_period(scan_period_s)
        self.path = Path(path).expanduser()
        self.name = self.path.name
        self.meta = {}
        self.imu = None
        if not self.path.is_dir():
            raise DataError(self.path, "scan folder does not exist (set dataset.path)")
        self.scan_paths = natsorted(
            (p for p in self.path.iterdir() if p.suffix.lower() in SCAN_SUFFIXES), key=str
        )
        if not self.scan_paths:
            raise DataError(self.path, f"no scans with suffix {SCAN_SUFFIXES} found")
        self.intensity = IntensityScale(
            intensity_scale, lambda: first_intensities(self.scan_paths, _read_points), self.path
        )
        self.meta["intensity_scale"] = self.intensity.describe()
        self.point_time = self._time_rule(time_field)
        self.meta["point_time"] = None if self.point_time is None else self.point_time.describe()
        n = len(self.scan_paths)
        if times is not None:
            self.times = read_times(times)
            check_count(times, "times file", len(self.times), n, "scans")
            self.meta["times_from"] = "times file"
        else:
            self.times = np.arange(n, dtype=np.float64) * scan_period_s
            self.meta["times_from"] = "assumed: dataset.scan_period_s"
        self.poses = None
        if poses is not None:
            poses = Path(poses)
            fmt = poses_format
            if fmt == "auto":
                fmt = "tum" if poses.suffix.lower() == ".tum" else "kitti"
            if fmt == "tum":
                stamps, self.poses = read_tum_poses(poses)
                if times is None and len(stamps) == n:
                    self.times = stamps - stamps[0]
                    self.meta["times_from"] = "TUM poses"
            else:
                self.poses = read_pose_matrix_file(poses)
            check_count(poses, "pose file", len(self.poses), n, "scans")
        elif (self.path / "poses.txt").is_file():
            warnings.warn(f"{self.path}/poses.txt found but not used: pass poses=", stacklevel=2)

    def frame_path(self, index: int) -> Path:
        return self.scan_paths[index]

    def _time_rule(self, setting: str | None) -> PointTimeRule | None:
        """The per-point time rule of the first readable scan's time field (None: none)."""
        if setting is None or setting == "none":
            return None
        for path in self.scan_paths[:PROBE_SCANS]:
            try:
                _, fields = _read_scan(path)
            except (DataError, OSError):
                continue
            if setting == "auto":
                field = next((n for n in TIME_FIELDS if n in fields), None)
                if field is None:
                    return None
            elif setting not in fields:
                raise DataError(
                    path,
                    f"no per-point field {setting!r} (fields: {sorted(fields)}); fix"
                    " dataset.time_field (auto, none or a field name)",
                )
            else:
                field = setting
            return detect_point_time(fields[field], field, None, path, "first scan")
        return None

    def _point_times(self, path: Path, raw: np.ndarray, fields) -> np.ndarray | None:
        """``float64 (N,)`` seconds relative to the frame time for the rows of ``raw``."""
        if self.point_time is None:
            return None
        field = self.point_time.field
        if field not in fields:
            raise DataError(
                path,
                f"no per-point time field {field!r}, which the first scan has (fields:"
                f" {sorted(fields)}); set dataset.time_field=none to ignore per-point times",
            )
        return self.point_time.offsets(fields[field], None)

    def load_frame(self, index: int) -> Frame:
        path = self.scan_paths[index]
        raw, fields = _read_scan(path)
        stamps = self._point_times(path, raw, fields)
        finite = finite_rows(raw)
        keep = finite if stamps is None else finite & np.isfinite(stamps)
        if self.nonfinite == "drop" and not keep.all():
            if not self._dropped_nonfinite:  # organised clouds: NaN in every scan, warn once
                warnings.warn(
                    f"{path}: dropped {int((~keep).sum())} rows with NaN/inf values (missing"
                    " returns of an organised cloud?); later scans drop theirs silently",
                    stacklevel=2,
                )
                self._dropped_nonfinite = True
            raw, stamps = raw[keep], None if stamps is None else stamps[keep]
        elif stamps is not None and not keep[finite].all():
            raise DataError(
                path, f"{int((finite & ~keep).sum())} points have a NaN/inf"
                f" {self.point_time.field!r}; set dataset.time_field=none to ignore them",
            )  # fmt: skip
        points = check_scan(raw, path, nonfinite=self.nonfinite, allow_empty=self.allow_empty)
        points = self.intensity(points, path)
        return Frame(index=index, time=float(self.times[index]), points=points, timestamps=stamps)
