"""KITTI odometry format: velodyne ``.bin``, SemanticKITTI ``.label``, calib, times, poses.

Layout (real and synthetic data alike)::

    ROOT/sequences/XX/velodyne/NNNNNN.bin     float32 x, y, z, reflectance
    ROOT/sequences/XX/labels/NNNNNN.label     uint32 (optional)
    ROOT/sequences/XX/clean/NNNNNN.bin        float32 noise-free returns (simulator)
    ROOT/sequences/XX/timestamps/NNNNNN.bin   float64 per-point time rel. to the frame (optional)
    ROOT/sequences/XX/calib.txt               P0..P3 (3x4), Tr (3x4, cam0_T_lidar)
    ROOT/sequences/XX/times.txt               seconds, one line per scan
    ROOT/sequences/XX/imu.txt                 t wx wy wz ax ay az (optional)
    ROOT/sequences/XX/meta.yaml               simulator metadata (optional)
    ROOT/poses/XX.txt                         3x4 row-major cam0 poses (optional)

Pose files are in the left-camera frame; :func:`read_poses` returns world_T_lidar and
:func:`write_poses` writes the camera frame back, so outputs score against official ground truth.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from natsort import natsorted

from dlc.errors import DataError
from dlc.geometry.se3 import cam_to_lidar, lidar_to_cam
from dlc.io.frame import Frame, Sequence
from dlc.io.intensity import IntensityScale, first_intensities, normalise_intensity
from dlc.io.validation import check_count, check_scan, check_scan_period, unpadded_names

CALIB_KEYS = ("P0", "P1", "P2", "P3", "Tr")


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def read_bin_rows(path: Path) -> np.ndarray:
    """Raw ``float32 (N, 4)`` from a ``.bin``; checks existence and size only."""
    if not path.is_file():
        raise DataError(path, "scan file does not exist")
    size = path.stat().st_size
    if size % 16:
        raise DataError(
            path, f"file size {size} B is not a multiple of 16 B (4 x float32 per point)"
        )
    return np.fromfile(path, dtype=np.float32).reshape(-1, 4)


def read_scan(
    path: str | Path, *, nonfinite: str = "raise", allow_empty: bool = False
) -> np.ndarray:
    """Read a velodyne ``.bin`` as ``float32 (N, 4)``; validates size, NaN/inf and emptiness.

    ``nonfinite="drop"`` drops NaN/inf rows with a counted warning instead of raising.
    """
    path = Path(path)
    return check_scan(read_bin_rows(path), path, nonfinite=nonfinite, allow_empty=allow_empty)


def write_scan(path: str | Path, points: np.ndarray) -> None:
    """Write ``(N, 4)`` points as a velodyne ``.bin`` (float32)."""
    points = np.ascontiguousarray(points, dtype=np.float32)
    if points.ndim != 2 or points.shape[1] != 4:
        raise ValueError(f"write_scan expects (N, 4) points, got {points.shape}")
    _atomic_write_bytes(Path(path), points.tobytes())


def read_point_values(
    path: str | Path, dtype: type, what: str, n_points: int | None = None
) -> np.ndarray:
    """Read one ``dtype`` value per point (``(N,)``) from a raw binary file; ``what`` names
    them in errors (``labels``, ``timestamps``). Checks the size and, if given, the count."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, f"{what} file does not exist")
    size, item = path.stat().st_size, np.dtype(dtype)
    if size % item.itemsize:
        raise DataError(
            path, f"file size {size} B is not a multiple of {item.itemsize} B ({item} per point)"
        )
    values = np.fromfile(path, dtype=item)
    if n_points is not None and len(values) != n_points:
        raise DataError(path, f"has {len(values)} {what} but the scan has {n_points} points")
    return values


def read_labels(path: str | Path, n_points: int | None = None) -> np.ndarray:
    """Read a SemanticKITTI ``.label`` file (``uint32 (N,)``); checks the count if given."""
    return read_point_values(path, np.uint32, "labels", n_points)


def write_labels(path: str | Path, labels: np.ndarray) -> None:
    """Write ``uint32 (N,)`` labels."""
    _atomic_write_bytes(Path(path), np.ascontiguousarray(labels, dtype=np.uint32).tobytes())


def read_point_timestamps(path: str | Path, n_points: int | None = None) -> np.ndarray:
    """Read per-point timestamps (``float64 (N,)``, seconds relative to the frame time)."""
    return read_point_values(path, np.float64, "timestamps", n_points)


def write_point_timestamps(path: str | Path, stamps: np.ndarray) -> None:
    """Write per-point timestamps (float64, seconds relative to the frame time)."""
    _atomic_write_bytes(Path(path), np.ascontiguousarray(stamps, dtype=np.float64).tobytes())


def _parse_numbers(path: Path, line_no: int, text: str) -> np.ndarray:
    try:
        return np.array([float(v) for v in text.split()], dtype=np.float64)
    except ValueError as err:
        raise DataError(path, f"line {line_no}: not a list of numbers ({err})") from None


def read_calib(path: str | Path) -> dict[str, np.ndarray]:
    """Read ``calib.txt``: ``P0``..``P3`` as ``(3, 4)`` and ``Tr`` (cam0_T_lidar) as ``(4, 4)``."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "calibration file does not exist")
    calib: dict[str, np.ndarray] = {}
    for line_no, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        if ":" not in line:
            raise DataError(path, f"line {line_no}: expected 'KEY: 12 numbers', got {line[:40]!r}")
        key, values = line.split(":", 1)
        numbers = _parse_numbers(path, line_no, values)
        if numbers.size != 12:
            raise DataError(
                path, f"line {line_no}: {key.strip()} has {numbers.size} numbers, need 12"
            )
        calib[key.strip()] = numbers.reshape(3, 4)
    if "Tr" not in calib:
        raise DataError(path, "no 'Tr:' line (the cam0_T_lidar extrinsic)")
    tr = np.eye(4)
    tr[:3, :] = calib["Tr"]
    rot = tr[:3, :3]
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-4):
        raise DataError(path, "Tr rotation part is not orthonormal")
    calib["Tr"] = tr
    return calib


def write_calib(path: str | Path, tr: np.ndarray, projections: dict | None = None) -> None:
    """Write ``calib.txt`` with ``Tr`` (``(4, 4)`` cam0_T_lidar) and optional ``P0``..``P3``."""
    projections = projections or {}
    lines = []
    for key in ("P0", "P1", "P2", "P3"):
        p = np.asarray(projections.get(key, np.hstack([np.eye(3), np.zeros((3, 1))])))
        lines.append(f"{key}: " + " ".join(f"{v:.12e}" for v in p.reshape(-1)[:12]))
    lines.append("Tr: " + " ".join(f"{v:.12e}" for v in np.asarray(tr)[:3, :].reshape(-1)))
    _atomic_write_bytes(Path(path), ("\n".join(lines) + "\n").encode())


def read_times(path: str | Path) -> np.ndarray:
    """Read ``times.txt`` (seconds, one per line) as ``float64 (T,)``."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "times file does not exist")
    values = []
    for line_no, line in enumerate(path.read_text().splitlines(), start=1):
        if line.strip():
            numbers = _parse_numbers(path, line_no, line)
            if numbers.size != 1:
                raise DataError(
                    path, f"line {line_no}: expected one time, got {numbers.size} numbers"
                )
            values.append(numbers[0])
    times = np.asarray(values, dtype=np.float64)
    if len(times) > 1 and np.any(np.diff(times) < 0):
        raise DataError(path, "times are not non-decreasing")
    return times


def write_times(path: str | Path, times: np.ndarray) -> None:
    """Write ``times.txt`` in KITTI's ``%e`` style (enough digits to round-trip microseconds)."""
    text = "".join(f"{t:.9e}\n" for t in np.asarray(times, dtype=np.float64))
    _atomic_write_bytes(Path(path), text.encode())


def read_pose_matrix_file(path: str | Path) -> np.ndarray:
    """Read a KITTI pose file (``3x4`` row-major per line) as ``(T, 4, 4)`` without conversion."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "pose file does not exist")
    rows, line_numbers = [], []
    for line_no, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        numbers = _parse_numbers(path, line_no, line)
        if numbers.size != 12:
            raise DataError(path, f"line {line_no}: {numbers.size} numbers, a KITTI pose needs 12")
        rows.append(numbers)
        line_numbers.append(line_no)
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    if rows:
        poses[:, :3, :] = np.stack(rows).reshape(-1, 3, 4)
    if not np.isfinite(poses).all():
        raise DataError(path, "contains NaN/inf values")
    check_rigid(path, poses, line_numbers)
    return poses


#: largest deviation of a pose file's rotation block from orthonormal (|R^T R - I|, max entry)
#: and of its determinant from +1; KITTI's ground truth is orthonormal to ~1e-6.
RIGID_TOLERANCE = 1e-3


def check_rigid(path: Path, poses: np.ndarray, line_numbers: list[int] | None = None) -> None:
    """Raise :class:`DataError` naming the file and line of the first pose ``(T, 4, 4)`` whose
    rotation block is not a rotation (within :data:`RIGID_TOLERANCE`)."""
    rot = poses[:, :3, :3]
    gram = np.abs(np.swapaxes(rot, 1, 2) @ rot - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(rot)
    bad = np.flatnonzero((gram > RIGID_TOLERANCE) | (np.abs(det - 1.0) > RIGID_TOLERANCE))
    if len(bad):
        i = int(bad[0])
        line = line_numbers[i] if line_numbers else i + 1
        raise DataError(
            path,
            f"line {line}: the rotation block is not a rotation (|R^T R - I| = {gram[i]:.3g},"
            f" det = {det[i]:.4f}; tolerance {RIGID_TOLERANCE}): poses must be rigid"
            f" ({int(len(bad))} such line(s))",
        )


def write_pose_matrix_file(path: str | Path, poses: np.ndarray) -> None:
    """Write ``(T, 4, 4)`` poses as KITTI ``3x4`` rows without conversion.

    17 significant digits (``%.16e``), so reading the file back gives the same float64 values.
    """
    poses = np.asarray(poses, dtype=np.float64)
    text = "".join(" ".join(f"{v:.16e}" for v in p[:3, :].reshape(-1)) + "\n" for p in poses)
    _atomic_write_bytes(Path(path), text.encode())


def read_poses(path: str | Path, tr: np.ndarray) -> np.ndarray:
    """Read KITTI camera-frame poses and return ``world_T_lidar`` (``float64 (T, 4, 4)``)."""
    return cam_to_lidar(read_pose_matrix_file(path), tr)


def write_poses(path: str | Path, poses_lidar: np.ndarray, tr: np.ndarray) -> None:
    """Write ``world_T_lidar`` poses as a KITTI camera-frame pose file (inverse of read_poses)."""
    write_pose_matrix_file(path, lidar_to_cam(np.asarray(poses_lidar, dtype=np.float64), tr))


def read_table(path: str | Path, columns: str, what: str) -> np.ndarray:
    """Read a whitespace table of finite numbers with ``len(columns.split())`` columns
    (``#`` comments) as ``float64 (M, C)``; ``what`` names the file kind in errors."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, f"{what} file does not exist")
    try:
        data = np.loadtxt(path, dtype=np.float64, ndmin=2, comments="#")
    except ValueError as err:
        raise DataError(path, f"not a table of numbers ({err})") from None
    n = len(columns.split())
    if data.size == 0:
        return np.zeros((0, n))
    if data.shape[1] != n:
        raise DataError(path, f"expected {n} columns ({columns}), got {data.shape[1]}")
    if not np.isfinite(data).all():
        raise DataError(path, "contains NaN/inf values")
    return data


def read_imu(path: str | Path) -> np.ndarray:
    """Read ``imu.txt``: ``(M, 7)`` t [s], gyro xyz [rad/s], accel xyz [m/s²] in the LiDAR frame."""
    return read_table(path, "t wx wy wz ax ay az", "IMU")


def read_gps(path: str | Path) -> np.ndarray:
    """Read ``gps.txt``: ``(M, 4)`` t [s since the sequence start], x y z [m] of the LiDAR origin
    in the world frame of the poses (the simulator writes it, 1 Hz, with noise)."""
    data = read_table(path, "t x y z", "GPS")
    if len(data) > 1 and np.any(np.diff(data[:, 0]) < 0):
        raise DataError(Path(path), "GPS times must be non-decreasing")
    return data


def write_imu(path: str | Path, imu: np.ndarray) -> None:
    """Write ``(M, 7)`` IMU samples (t wx wy wz ax ay az)."""
    imu = np.asarray(imu, dtype=np.float64)
    header = "# t[s] wx wy wz [rad/s] ax ay az [m/s^2], IMU frame == LiDAR frame\n"
    body = "".join(" ".join(f"{v:.9e}" for v in row) + "\n" for row in imu)
    _atomic_write_bytes(Path(path), (header + body).encode())


def read_meta(path: str | Path) -> dict:
    """Read a simulator ``meta.yaml`` (a mapping); a broken file is a :class:`DataError`."""
    path = Path(path)
    try:
        meta = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(err, "problem", None) or type(err).__name__
        raise DataError(
            path, f"{where}not valid YAML ({problem}); fix it or regenerate the sequence"
        ) from None
    if meta is None:
        return {}
    if not isinstance(meta, dict):
        raise DataError(path, f"expected a mapping of keys, got {type(meta).__name__}")
    return meta


def sequence_name(sequence: str | int) -> str:
    """KITTI sequence folder name: ``0 -> '00'``, ``'5' -> '05'``, other strings unchanged."""
    text = str(sequence)
    return f"{int(text):02d}" if text.isdigit() else text


class KittiSequence(Sequence):
    """A sequence in KITTI odometry layout (real KITTI, SemanticKITTI, or dlc's simulator).

    Scans are read lazily on indexing. ``poses`` is world_T_lidar (converted from the camera
    frame with ``Tr``), or None when ``ROOT/poses/XX.txt`` does not exist. Intensities follow
    :mod:`dlc.io.intensity` (``[0, 1]``; the scale is kept in ``meta["intensity_scale"]``).

    Args:
        root: dataset root holding ``sequences/`` and ``poses/``.
        sequence: sequence name or number (``0`` and ``"00"`` are the same).
        reading: how frames are read, the keywords of
            :meth:`dlc.io.frame.Sequence._take_reading` (``nonfinite=raise|drop``, ...).
        scan_period_s: nominal scan period used when ``times.txt`` is missing.
        intensity_scale: the scans' raw intensity scale (KITTI and dlc's simulator: 1), ``auto``
            (inferred from the first readable scan) or ``raw`` (the file's values as they are).
    """

    def __init__(
        self,
        root: str | Path,
        sequence: str | int = "00",
        *,
        scan_period_s: float = 0.1,
        intensity_scale: float | int | str = "auto",
        **reading: Any,
    ):
        self._take_reading(**reading)
        check_scan_period(scan_period_s)
        self.root = Path(root).expanduser()
        self.name = sequence_name(sequence)
        self.path = self.root / "sequences" / self.name
        if not self.path.is_dir():
            found = sorted(p.name for p in (self.root / "sequences").glob("*") if p.is_dir())
            hint = (
                f"; sequences found: {', '.join(found)}"
                if found
                else "; expected ROOT/sequences/XX/velodyne/*.bin (set dataset.root, or data.root"
                " for train.py)"
            )
            raise DataError(self.path, f"sequence folder does not exist{hint}")
        self.scan_dir = self.path / "velodyne"
        self.scan_paths = natsorted(self.scan_dir.glob("*.bin"), key=lambda p: p.name)
        if not self.scan_paths:
            raise DataError(self.scan_dir, "no .bin scans found")
        if problem := unpadded_names(self.scan_paths):
            warnings.warn(f"{self.scan_dir}: {problem}", stacklevel=2)
        n = len(self.scan_paths)

        times_path = self.path / "times.txt"
        if times_path.is_file():
            self.times = read_times(times_path)
            check_count(times_path, "times.txt", len(self.times), n, "scans")
        else:
            warnings.warn(
                f"{times_path} missing: assuming {scan_period_s} s per scan", stacklevel=2
            )
            self.times = np.arange(n, dtype=np.float64) * scan_period_s

        calib_path = self.path / "calib.txt"
        self.calib = read_calib(calib_path) if calib_path.is_file() else {"Tr": np.eye(4)}
        self.tr = self.calib["Tr"]

        poses_path = self.root / "poses" / f"{self.name}.txt"
        self.poses_path = poses_path if poses_path.is_file() else None
        self.poses = None
        if self.poses_path is not None:
            if not calib_path.is_file():
                raise DataError(calib_path, "missing, but needed to convert the camera-frame poses")
            self.poses = read_poses(poses_path, self.tr)
            check_count(poses_path, "pose file", len(self.poses), n, "scans")

        imu_path = self.path / "imu.txt"
        self.imu = read_imu(imu_path) if imu_path.is_file() else None
        gps_path = self.path / "gps.txt"
        self.gps = read_gps(gps_path) if gps_path.is_file() else None
        meta_path = self.path / "meta.yaml"
        self.meta = read_meta(meta_path) if meta_path.is_file() else {}
        self.intensity = IntensityScale(
            intensity_scale, lambda: first_intensities(self.scan_paths, read_bin_rows), self.path
        )
        self.meta["intensity_scale"] = self.intensity.describe()
        self.has_labels = (self.path / "labels").is_dir()
        self.has_clean = (self.path / "clean").is_dir()
        self.has_timestamps = (self.path / "timestamps").is_dir()

    def frame_path(self, index: int) -> Path:
        return self.scan_paths[index]

    def load_frame(self, index: int) -> Frame:
        scan_path = self.scan_paths[index]
        stem = scan_path.stem
        raw = read_bin_rows(scan_path)
        finite = np.isfinite(raw).all(axis=1)
        points = check_scan(raw, scan_path, nonfinite=self.nonfinite, allow_empty=self.allow_empty)
        points = self.intensity(points, scan_path)

        def per_point(values: np.ndarray | None) -> np.ndarray | None:
            if values is None or finite.all():
                return values
            return values[finite]

        labels = stamps = clean = None
        if self.has_labels:
            labels = per_point(read_labels(self.path / "labels" / f"{stem}.label", len(raw)))
        if self.has_timestamps:
            stamps = per_point(
                read_point_timestamps(self.path / "timestamps" / f"{stem}.bin", len(raw))
            )
        if self.has_clean:
            clean = read_scan(self.path / "clean" / f"{stem}.bin", allow_empty=True)
            clean = normalise_intensity(clean, self.intensity.scale)
        return Frame(index, float(self.times[index]), points, stamps, labels, clean)

    def __repr__(self) -> str:
        gt = "with" if self.poses is not None else "without"
        return f"KittiSequence({self.path}, {len(self)} frames, {gt} poses)"
