"""Evaluation: odometry metrics (KITTI devkit protocol, ATE, RPE) and plots."""

from dlc.eval.odometry import (
    ate_rmse,
    kitti_metrics,
    kitti_segment_errors,
    path_length,
    rpe,
    trajectory_metrics,
    umeyama_alignment,
)

__all__ = [
    "ate_rmse",
    "kitti_metrics",
    "kitti_segment_errors",
    "path_length",
    "rpe",
    "trajectory_metrics",
    "umeyama_alignment",
]
