"""Run-directory writers: poses streamed to disk as they are computed, timing, metrics, summary.

Files (DESIGN.md, "Runs and outputs"):

- ``poses_kitti.txt``: 3x4 rows, in the frame convention of the dataset's ground-truth file
  (camera frame via ``Tr`` for KITTI layout, LiDAR frame when ``tr`` is None).
- ``poses_tum.txt``: ``t x y z qx qy qz qw`` of world_T_lidar (LiDAR frame, seconds).
- ``keyframes.txt``: ``id frame_index time`` + 3x4 world_T_lidar row per keyframe.
- ``timing.csv``: one row per frame, milliseconds per stage.
- ``metrics.json``, ``trajectory.png``, ``error_vs_distance.png``.

Rows are flushed as they come, so an interrupted run keeps every pose it computed; frames that
wait for interpolation (skipped bad frames) are written once the next good pose is known.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from dlc.geometry.se3 import lidar_to_cam
from dlc.io.kitti import write_pose_matrix_file, write_poses


def _pose_row(pose: np.ndarray) -> str:
    # same number format as dlc.io.kitti.write_pose_matrix_file (17 significant digits)
    return " ".join(f"{v:.16e}" for v in pose[:3, :].reshape(-1)) + "\n"


def tum_row(time: float, pose: np.ndarray) -> str:
    """One TUM line ``t x y z qx qy qz qw`` for a ``(4, 4)`` pose."""
    q = Rotation.from_matrix(pose[:3, :3]).as_quat()
    values = [time, *pose[:3, 3], *q]
    return " ".join(f"{v:.9f}" for v in values) + "\n"


def write_tum(path: str | Path, times: np.ndarray, poses: np.ndarray) -> None:
    """Write a TUM trajectory file."""
    Path(path).write_text("".join(tum_row(t, p) for t, p in zip(times, poses, strict=True)))


class RunWriter:
    """Streams the per-frame outputs of a run into ``out_dir``.

    Args:
        out_dir: run directory (created).
        tr: ``(4, 4)`` cam0_T_lidar of a KITTI-layout sequence, or None for LiDAR-frame files.
        stage_names: timing columns, in order.
    """

    def __init__(self, out_dir: str | Path, tr: np.ndarray | None, stage_names: list[str]):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.tr = tr
        self.stage_names = list(stage_names)
        self._kitti = open(self.out_dir / "poses_kitti.txt", "w")  # noqa: SIM115
        self._tum = open(self.out_dir / "poses_tum.txt", "w")  # noqa: SIM115
        self._keyframes = open(self.out_dir / "keyframes.txt", "w")  # noqa: SIM115
        self._keyframes.write("# id frame_index time_s world_T_lidar(3x4 row-major)\n")
        self._timing = open(self.out_dir / "timing.csv", "w")  # noqa: SIM115
        self._timing.write(",".join(["frame", *self.stage_names, "total"]) + "\n")
        self.closed = False

    def _file_pose(self, pose: np.ndarray) -> np.ndarray:
        return pose if self.tr is None else lidar_to_cam(pose, self.tr)

    def pose(self, time: float, pose: np.ndarray) -> None:
        """Append the pose (world_T_lidar) of the next frame."""
        self._kitti.write(_pose_row(self._file_pose(pose)))
        self._tum.write(tum_row(time, pose))
        self._kitti.flush()
        self._tum.flush()

    def keyframe(self, keyframe) -> None:
        """Append one :class:`dlc.keyframes.Keyframe`."""
        row = " ".join(f"{v:.16e}" for v in keyframe.pose[:3, :].reshape(-1))
        self._keyframes.write(f"{keyframe.id} {keyframe.frame_index} {keyframe.time:.9f} {row}\n")
        self._keyframes.flush()

    def timing(self, frame_index: int, stages_ms: dict[str, float]) -> None:
        """Append one row of per-stage times (ms); missing stages are written empty."""
        cells = [f"{stages_ms[s]:.3f}" if s in stages_ms else "" for s in self.stage_names]
        total = sum(stages_ms.values())
        self._timing.write(",".join([str(frame_index), *cells, f"{total:.3f}"]) + "\n")
        self._timing.flush()

    def finalize(self, times: np.ndarray, poses: np.ndarray) -> None:
        """Rewrite the pose files whole (with the final poses, e.g. after a back end) and close."""
        self.close()
        if self.tr is None:
            write_pose_matrix_file(self.out_dir / "poses_kitti.txt", poses)
        else:
            write_poses(self.out_dir / "poses_kitti.txt", poses, self.tr)
        write_tum(self.out_dir / "poses_tum.txt", times, poses)

    def close(self) -> None:
        if not self.closed:
            for f in (self._kitti, self._tum, self._keyframes, self._timing):
                f.close()
            self.closed = True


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
    """Write ``metrics.json`` atomically (NaN/inf become null)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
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
