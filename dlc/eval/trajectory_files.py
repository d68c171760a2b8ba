"""Score any estimated trajectory file against any ground-truth file (KITTI devkit, ATE, RPE):
``scripts/eval_odometry.py``, ``configs/eval_odometry.yaml``.

Both files must be in the same frame convention (a run's poses_kitti.txt is in the frame of
the dataset's ground truth). TUM files are matched by timestamp when their lengths differ.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from dlc.errors import DataError
from dlc.eval.odometry import trajectory_metrics
from dlc.io.generic import read_tum_poses
from dlc.io.kitti import read_pose_matrix_file


def read_trajectory(path: str | Path, fmt: str = "auto") -> tuple[np.ndarray | None, np.ndarray]:
    """``(times or None, poses (T, 4, 4))`` from a KITTI or TUM trajectory file."""
    path = Path(path)
    if fmt == "auto":
        first = (
            next((ln for ln in path.read_text().splitlines() if ln.strip()), "")
            if (path.is_file())
            else ""
        )
        fmt = "tum" if path.suffix == ".tum" or len(first.split()) == 8 else "kitti"
    if fmt == "tum":
        return read_tum_poses(path)
    if fmt == "kitti":
        return None, read_pose_matrix_file(path)
    raise DataError(path, f"unknown trajectory format {fmt!r} (kitti, tum or auto)")


def associate(t_est: np.ndarray, t_gt: np.ndarray, tol: float = 0.02) -> tuple[np.ndarray, ...]:
    """Index pairs of nearest timestamps within ``tol`` seconds."""
    j = np.clip(np.searchsorted(t_gt, t_est), 1, len(t_gt) - 1)
    j = np.where(np.abs(t_gt[j - 1] - t_est) < np.abs(t_gt[j] - t_est), j - 1, j)
    ok = np.abs(t_gt[j] - t_est) <= tol
    return np.flatnonzero(ok), j[ok]


def evaluate_files(est_path, gt_path, fmt: str = "auto", frame_period_s: float = 0.1) -> dict:
    """Metrics of :func:`dlc.eval.odometry.trajectory_metrics` for two trajectory files."""
    t_est, est = read_trajectory(est_path, fmt)
    t_gt, gt = read_trajectory(gt_path, fmt)
    if len(est) != len(gt):
        if t_est is None or t_gt is None:
            raise DataError(est_path, f"has {len(est)} poses but {gt_path} has {len(gt)}")
        i, j = associate(t_est, t_gt)
        if len(i) < 2:
            raise DataError(est_path, f"no timestamps match those of {gt_path}")
        est, gt = est[i], gt[j]
    metrics = trajectory_metrics(est, gt, frame_period_s=frame_period_s)
    return {"est": str(est_path), "gt": str(gt_path), "frames": len(est), **metrics}


def evaluate(cfg: DictConfig) -> dict:
    """``cfg.est`` against ``cfg.gt``: metrics printed, written to ``cfg.out`` (JSON) when set,
    trajectory / error PNGs with the prefix ``cfg.plot`` when set; returns the metrics."""
    from dlc.slam.outputs import print_summary, write_metrics

    metrics = evaluate_files(cfg.est, cfg.gt, cfg.format, cfg.frame_period_s)
    if cfg.plot:
        from dlc.eval.plots import plot_error_vs_distance, plot_trajectory

        _, est = read_trajectory(cfg.est, cfg.format)
        _, gt = read_trajectory(cfg.gt, cfg.format)
        if len(est) == len(gt):
            plot_trajectory(f"{cfg.plot}trajectory.png", est, gt)
            plot_error_vs_distance(f"{cfg.plot}error_vs_distance.png", est, gt)
    if cfg.out:
        write_metrics(cfg.out, metrics)
    print_summary(metrics, title=f"{cfg.est} vs {cfg.gt}")
    return metrics
