"""Run-directory writers and readers: poses streamed to disk as they are computed, timing,
the keyframe stage's logs, the map, metrics, summary.

Files (docs/architecture.md, "Runs and outputs"):

- ``poses_kitti.txt``: 3x4 rows, in the frame convention of the dataset's ground-truth file
  (camera frame via ``Tr`` for KITTI layout, LiDAR frame when ``tr`` is None).
- ``poses_tum.txt``: ``t x y z qx qy qz qw`` of world_T_lidar (LiDAR frame, seconds).
- ``keyframes.txt``: ``id frame_index time`` + 3x4 world_T_lidar row per keyframe
  (:func:`read_keyframes`).
- ``timing.csv``: one row per frame, milliseconds per stage.
- ``loops.csv``: one row per verified loop candidate, columns :data:`LOOP_COLUMNS`
  (:class:`LoopWriter`, read back as :class:`LoopRow` by :func:`read_loops`).
- ``keyframe_timing.csv``: ms per keyframe step (:class:`KeyframeTimingWriter`).
- ``map.ply``: the voxelised keyframe local maps at their final poses (:func:`write_map`).
- ``metrics.json`` (:func:`write_metrics`), ``trajectory.png``, ``error_vs_distance.png``.

Streamed rows go out whole as they come (:class:`LineFile`: one write per line), so an
interrupted run keeps every pose it computed and no file ends in half a line; frames that wait
for interpolation (skipped bad frames) are written once the next good pose is known. Every write
error (disk full, no permission) is the :class:`~dlc.errors.DataError` that names the file.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from dlc.errors import DataError
from dlc.geometry.se3 import lidar_to_cam, transform_points
from dlc.geometry.voxel import voxel_downsample
from dlc.io.kitti import write_pose_matrix_file, write_poses
from dlc.io.ply import write_ply
from dlc.slam.loop_record import LoopPair, LoopRecord
from dlc.slam.run_folder import write_error

if TYPE_CHECKING:
    from dlc.keyframes import Keyframe


def _pose_row(pose: np.ndarray) -> str:
    # same number format as dlc.io.kitti.write_pose_matrix_file (17 significant digits)
    return " ".join(f"{v:.16e}" for v in pose[:3, :].reshape(-1)) + "\n"


def tum_row(time: float, pose: np.ndarray) -> str:
    """One TUM line ``t x y z qx qy qz qw`` for a ``(4, 4)`` pose."""
    q = Rotation.from_matrix(pose[:3, :3]).as_quat()
    values = [time, *pose[:3, 3], *q]
    return " ".join(f"{v:.9f}" for v in values) + "\n"


def write_tum(path: str | Path, times: np.ndarray, poses: np.ndarray) -> None:
    """Write a TUM trajectory file (to a temporary file, then renamed)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(tum_row(t, p) for t, p in zip(times, poses, strict=True)))
    os.replace(tmp, path)


def open_stream(path: Path):
    """The unbuffered binary file behind a :class:`LineFile` (one ``write``, one system call)."""
    return open(path, "wb", buffering=0)  # noqa: SIM115 - closed by LineFile.close


@contextlib.contextmanager
def named_write_errors(path: str | Path):
    """Turn an ``OSError`` inside the block into the :class:`DataError` naming ``path`` (its
    ``.tmp`` twin, left by an atomic write that failed, is removed)."""
    path = Path(path)
    try:
        yield
    except OSError as err:
        with contextlib.suppress(OSError):
            path.with_name(path.name + ".tmp").unlink(missing_ok=True)
        raise write_error(path, err) from None


class LineFile:
    """A streamed text file written a whole line per ``write`` call (then flushed).

    A write that fails or comes up short is cut back to the last whole line and raised as the
    :class:`DataError` naming the file, so the file always parses.
    """

    def __init__(self, path: str | Path, header: str | None = None):
        self.path = Path(path)
        with named_write_errors(self.path):
            self._file = open_stream(self.path)
        self._size = 0
        self.lines = 0  # lines written after the header
        if header is not None:
            self.write(header)
            self.lines = 0

    def write(self, line: str) -> None:
        """Append one line (``line`` ends with a newline)."""
        data = line.encode()
        try:
            written = self._file.write(data)
            if written is not None and written < len(data):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            self._file.flush()
        except OSError as err:
            with contextlib.suppress(OSError):
                self._file.truncate(self._size)
            raise write_error(self.path, err) from None
        self._size += len(data)
        self.lines += 1

    def close(self) -> None:
        with contextlib.suppress(OSError):  # nothing is buffered: every line is out already
            self._file.close()


def read_keyframes(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``keyframes.txt`` of a run: keyframe ids and their frame indices (``int64``)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "keyframes file does not exist (is this a run directory?)")
    rows = [ln.split() for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    ids = np.array([int(r[0]) for r in rows], dtype=np.int64)
    frames = np.array([int(r[1]) for r in rows], dtype=np.int64)
    return ids, frames


class RunWriter:
    """Streams the per-frame outputs of a run into ``out_dir``.

    Args:
        out_dir: run directory (created).
        tr: ``(4, 4)`` cam0_T_lidar of a KITTI-layout sequence, or None for LiDAR-frame files.
        stage_names: timing columns, in order.
    """

    def __init__(self, out_dir: str | Path, tr: np.ndarray | None, stage_names: list[str]):
        self.out_dir = Path(out_dir)
        with named_write_errors(self.out_dir):
            self.out_dir.mkdir(parents=True, exist_ok=True)
        self.tr = tr
        self.stage_names = list(stage_names)
        self.closed = False
        self._files: list[LineFile] = []
        self._kitti = self._open("poses_kitti.txt")
        self._tum = self._open("poses_tum.txt")
        self._keyframes = self._open(
            "keyframes.txt", "# id frame_index time_s world_T_lidar(3x4 row-major)\n"
        )
        self._timing = self._open("timing.csv", ",".join(["frame", *stage_names, "total"]) + "\n")

    def _open(self, name: str, header: str | None = None) -> LineFile:
        try:
            self._files.append(LineFile(self.out_dir / name, header))
        except DataError:
            self.close()
            raise
        return self._files[-1]

    @property
    def poses_written(self) -> int:
        """Rows of ``poses_kitti.txt`` so far."""
        return self._kitti.lines

    def _file_pose(self, pose: np.ndarray) -> np.ndarray:
        return pose if self.tr is None else lidar_to_cam(pose, self.tr)

    def pose(self, time: float, pose: np.ndarray) -> None:
        """Append the pose (world_T_lidar) of the next frame."""
        self._kitti.write(_pose_row(self._file_pose(pose)))
        self._tum.write(tum_row(time, pose))

    def keyframe(self, keyframe) -> None:
        """Append one :class:`dlc.keyframes.Keyframe`."""
        row = " ".join(f"{v:.16e}" for v in keyframe.pose[:3, :].reshape(-1))
        self._keyframes.write(f"{keyframe.id} {keyframe.frame_index} {keyframe.time:.9f} {row}\n")

    def timing(self, frame_index: int, stages_ms: dict[str, float]) -> None:
        """Append one row of per-stage times (ms); missing stages are written empty."""
        cells = [f"{stages_ms[s]:.3f}" if s in stages_ms else "" for s in self.stage_names]
        total = sum(stages_ms.values())
        self._timing.write(",".join([str(frame_index), *cells, f"{total:.3f}"]) + "\n")

    def finalize(self, times: np.ndarray, poses: np.ndarray) -> None:
        """Rewrite the pose files whole (with the final poses, e.g. after a back end) and close."""
        self.close()
        kitti, tum = self.out_dir / "poses_kitti.txt", self.out_dir / "poses_tum.txt"
        with named_write_errors(kitti):
            if self.tr is None:
                write_pose_matrix_file(kitti, poses)
            else:
                write_poses(kitti, poses, self.tr)
        with named_write_errors(tum):
            write_tum(tum, times, poses)

    def close(self) -> None:
        if not self.closed:
            for f in self._files:
                f.close()
            self.closed = True


# -- loops.csv: the one schema ----------------------------------------------------------------
LOOP_COLUMNS = [
    "query",
    "candidate",
    "query_frame",
    "candidate_frame",
    "score",
    "yaw_deg",
    "accepted",
    "fitness",
    "structure_fitness",
    "rmse_m",
    "distinctiveness",
    "tx_m",
    "ty_m",
    "tz_m",
    "gt_distance_m",
    "reason",
]
# decimals written per float column
_LOOP_DIGITS = {"score": 6, "yaw_deg": 3, "fitness": 4, "structure_fitness": 4, "rmse_m": 4,
                "distinctiveness": 4, "tx_m": 3, "ty_m": 3, "tz_m": 3}  # fmt: skip


#: per-keyframe denoising result (``save_keyframe_points``): ``keyframes/NNNNNN_kept.npy`` and
#: ``NNNNNN_removed.npy``, ``float32 (N, 4)`` x y z intensity in the keyframe's LiDAR frame
KEYFRAME_POINTS_DIR = "keyframes"
KEYFRAME_POINT_KINDS = ("kept", "removed")


def keyframe_points_path(out_dir: str | Path, keyframe_id: int, kind: str) -> Path:
    """``out_dir/keyframes/{id:06d}_{kind}.npy`` (``kind``: ``kept`` or ``removed``)."""
    if kind not in KEYFRAME_POINT_KINDS:
        raise ValueError(f"kind must be one of {KEYFRAME_POINT_KINDS}, got {kind!r}")
    return Path(out_dir) / KEYFRAME_POINTS_DIR / f"{int(keyframe_id):06d}_{kind}.npy"


def write_keyframe_points(
    out_dir: str | Path, keyframe_id: int, kept: np.ndarray, removed: np.ndarray
) -> None:
    """Write a keyframe's kept and removed local-map points (atomic per file)."""
    for kind, points in (("kept", kept), ("removed", removed)):
        path = keyframe_points_path(out_dir, keyframe_id, kind)
        tmp = path.with_name(path.name + ".tmp.npy")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            np.save(tmp, np.ascontiguousarray(points, dtype=np.float32))
            os.replace(tmp, path)
        except OSError as err:
            raise write_error(path, err) from None


@dataclass(frozen=True)
class LoopRow(LoopPair):
    """One row of ``loops.csv`` (:class:`~dlc.slam.loop_record.LoopPair`'s fields, then): the
    measured query_T_candidate translation (metres; NaN without registration), the
    ground-truth distance of the two keyframes (metres; None without ground truth) and why a
    candidate was rejected."""

    tx_m: float
    ty_m: float
    tz_m: float
    gt_distance_m: float | None
    reason: str

    @classmethod
    def from_cells(cls, cells: Mapping[str, str]) -> LoopRow:
        """A row from its ``csv.DictReader`` cells."""
        ints = {k: int(cells[k]) for k in ("query", "candidate", "query_frame", "candidate_frame")}
        floats = {k: float(cells.get(k, "nan")) for k in _LOOP_DIGITS}  # older runs: no
        # distinctiveness column
        gt = float(cells["gt_distance_m"]) if cells["gt_distance_m"] != "" else None
        accepted = bool(int(cells["accepted"]))
        return cls(**ints, **floats, accepted=accepted, gt_distance_m=gt, reason=cells["reason"])


def loop_cells(record: LoopRecord) -> dict[str, object]:
    """The ``loops.csv`` cells of one verified candidate (rounded as written)."""
    t = record.query_T_candidate[:3, 3] if record.query_T_candidate is not None else [np.nan] * 3
    values: dict[str, object] = {
        "query": record.query,
        "candidate": record.candidate,
        "query_frame": record.query_frame,
        "candidate_frame": record.candidate_frame,
        "score": record.score,
        "yaw_deg": record.yaw_deg,
        "accepted": int(record.accepted),
        "fitness": record.fitness,
        "structure_fitness": record.structure_fitness,
        "rmse_m": record.rmse_m,
        "distinctiveness": record.distinctiveness,
        "tx_m": t[0],
        "ty_m": t[1],
        "tz_m": t[2],
        "gt_distance_m": "" if record.gt_distance_m is None else round(record.gt_distance_m, 3),
        "reason": record.reason,
    }
    for key, digits in _LOOP_DIGITS.items():
        values[key] = round(float(values[key]), digits)
    return values


def read_loops(path: str | Path) -> list[LoopRow]:
    """Rows of a run's ``loops.csv`` (empty list when the run had no loop stage)."""
    path = Path(path)
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return [LoopRow.from_cells(cells) for cells in csv.DictReader(f)]


class LoopWriter:
    """Streams ``loops.csv``: the header at once, then the rows of each keyframe, each row
    whole (:class:`LineFile`)."""

    def __init__(self, path: str | Path):
        self._row = io.StringIO()
        self._csv = csv.DictWriter(self._row, fieldnames=LOOP_COLUMNS)
        self._csv.writeheader()
        self._file = LineFile(path, self._take())

    def _take(self) -> str:
        text = self._row.getvalue()
        self._row.seek(0)
        self._row.truncate()
        return text

    def write(self, records: Iterable[LoopRecord]) -> None:
        for record in records:
            self._csv.writerow(loop_cells(record))
            self._file.write(self._take())

    def close(self) -> None:
        self._file.close()


KEYFRAME_STEPS = ["denoise", "detect", "verify", "backend"]


class KeyframeTimingWriter:
    """Streams ``keyframe_timing.csv``: per keyframe the ms of each step in
    :data:`KEYFRAME_STEPS`, their total, whether it was denoised and its latency (ms from the
    hand-over to the keyframe stage until done, queueing included)."""

    COLUMNS = ["keyframe", "frame", *KEYFRAME_STEPS, "total", "denoised", "latency_ms"]

    def __init__(self, path: str | Path):
        self._file = LineFile(path, ",".join(self.COLUMNS) + "\n")

    def write(self, keyframe: Keyframe, ms: Mapping[str, float], denoised: bool,
              latency_ms: float) -> None:  # fmt: skip
        cells = [f"{ms[s]:.3f}" for s in KEYFRAME_STEPS]
        total = sum(ms.values())
        row = [str(keyframe.id), str(keyframe.frame_index), *cells, f"{total:.3f}",
               str(int(denoised)), f"{latency_ms:.1f}"]  # fmt: skip
        self._file.write(",".join(row) + "\n")

    def close(self) -> None:
        self._file.close()


def write_map(path: str | Path, keyframes: Iterable[Keyframe], poses: Mapping[int, np.ndarray],
              voxel_m: float) -> None:  # fmt: skip
    """``map.ply``: the local maps of ``keyframes`` moved to ``poses`` (keyframe id ->
    world_T_lidar), voxel-downsampled (metres); nothing is written without points."""
    parts = [
        transform_points(poses[kf.id], kf.cloud())
        for kf in keyframes
        if kf.id in poses and kf.local_map is not None and len(kf.local_map)
    ]
    if not parts:
        return
    cloud = voxel_downsample(np.concatenate(parts), voxel_m)
    with named_write_errors(path):
        write_ply(path, {"x": cloud[:, 0], "y": cloud[:, 1], "z": cloud[:, 2],
                         "intensity": cloud[:, 3]})  # fmt: skip


def _clean(value):
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_metrics(path: str | Path, metrics: dict) -> None:
    """Write ``metrics.json`` atomically (NaN/inf become null); a write error is the
    :class:`DataError` naming it."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with named_write_errors(path):
        tmp.write_text(json.dumps(_clean(metrics), indent=2) + "\n")
        os.replace(tmp, path)


def print_summary(metrics: dict, title: str = "run summary") -> None:
    """A short rich table of the headline metrics."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    keys = [
        "method",
        "sequence",
        "frames",
        "skipped_frames",
        "degenerate_frames",
        "keyframes",
        "path_length_m",
        "ate_rmse_m",
        "rpe_trans_m",
        "t_err_pct",
        "r_err_deg_per_100m",
        "ms_per_frame_median",
        "hz",
    ]
    for key in keys:
        if key not in metrics:
            continue
        value = metrics[key]
        if isinstance(value, float):
            text = f"{value:.4g}" if math.isfinite(value) else "-"
        elif value is None:
            text = "-"
        else:
            text = str(value)
        table.add_row(key, text)
    Console().print(table)
