"""Trajectory metrics: KITTI devkit segment errors, ATE after SE(3) Umeyama alignment, RPE.

All functions take ``float64 (T, 4, 4)`` poses (``world_T_sensor``) of the same frames, estimate
and ground truth in the same sensor-frame convention (the metrics are computed in whatever frame
the poses are given: camera frame reproduces the KITTI devkit numbers exactly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dlc.geometry.se3 import inverse, rotation_angle

KITTI_LENGTHS_M = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)
KITTI_STEP_FRAMES = 10


def path_distances(poses: np.ndarray) -> np.ndarray:
    """Cumulative distance (m) travelled along ``poses`` at every frame, starting at 0."""
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def path_length(poses: np.ndarray) -> float:
    """Total path length in metres."""
    return float(path_distances(poses)[-1]) if len(poses) else 0.0


@dataclass
class SegmentError:
    """One KITTI segment: start frame, length (m), errors per metre (t: m/m, r: rad/m)."""

    first: int
    length_m: float
    t_err: float
    r_err: float
    speed_mps: float


def kitti_segment_errors(
    est: np.ndarray,
    gt: np.ndarray,
    lengths: tuple[float, ...] = KITTI_LENGTHS_M,
    step: int = KITTI_STEP_FRAMES,
    frame_period_s: float = 0.1,
) -> list[SegmentError]:
    """Segment errors exactly as the KITTI odometry devkit (``evaluate_odometry.cpp``) does.

    For every start frame ``first`` (every ``step`` frames) and every length, the segment ends
    at the first frame whose ground-truth distance exceeds ``dist[first] + length``; the error
    is ``inv(inv(est_f) est_l) @ (inv(gt_f) gt_l)``, its translation norm and rotation angle
    divided by the length.
    """
    _check_pair(est, gt)
    dist = path_distances(gt)
    errors: list[SegmentError] = []
    for first in range(0, len(gt), step):
        for length in lengths:
            beyond = np.nonzero(dist > dist[first] + length)[0]
            if len(beyond) == 0:
                continue
            last = int(beyond[0])
            delta_gt = inverse(gt[first]) @ gt[last]
            delta_est = inverse(est[first]) @ est[last]
            err = inverse(delta_est) @ delta_gt
            n_frames = last - first + 1
            errors.append(
                SegmentError(
                    first=first,
                    length_m=length,
                    t_err=float(np.linalg.norm(err[:3, 3])) / length,
                    r_err=float(rotation_angle(err[:3, :3])) / length,
                    speed_mps=length / (frame_period_s * n_frames),
                )
            )
    return errors


def kitti_metrics(est: np.ndarray, gt: np.ndarray, **kwargs) -> tuple[float | None, float | None]:
    """``(t_err %, r_err deg/100 m)`` averaged over all segments as the devkit does.

    The devkit's rotational error is rad/m; x180/pi gives deg/m and x100 deg/100 m.
    Both are None when the ground-truth path is shorter than the shortest segment.
    """
    errors = kitti_segment_errors(est, gt, **kwargs)
    if not errors:
        return None, None
    t_err = float(np.mean([e.t_err for e in errors])) * 100.0
    r_err = float(np.mean([e.r_err for e in errors])) * 180.0 / math.pi * 100.0
    return t_err, r_err


def errors_by_length(errors: list[SegmentError]) -> dict[float, tuple[float, float]]:
    """Mean ``(t_err %, r_err deg/100 m)`` per segment length (the devkit's error plots)."""
    out: dict[float, tuple[float, float]] = {}
    for length in sorted({e.length_m for e in errors}):
        sel = [e for e in errors if e.length_m == length]
        out[length] = (
            float(np.mean([e.t_err for e in sel])) * 100.0,
            float(np.mean([e.r_err for e in sel])) * 180.0 / math.pi * 100.0,
        )
    return out


def umeyama_alignment(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rigid ``(4, 4)`` transform (no scale) minimising ``sum ||T @ source_i - target_i||^2``.

    ``source`` and ``target`` are ``(N, 3)`` positions (Umeyama 1991, with the reflection fix).
    """
    if len(source) < 1:
        raise ValueError("umeyama_alignment needs at least one point pair")
    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    cov = (target - mu_t).T @ (source - mu_s) / len(source)
    u, _, vt = np.linalg.svd(cov)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1.0
    rot = u @ s @ vt
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = mu_t - rot @ mu_s
    return out


def ate_rmse(est: np.ndarray, gt: np.ndarray, align: bool = True) -> float:
    """Absolute trajectory error (m): RMSE of position residuals after SE(3) Umeyama alignment."""
    _check_pair(est, gt)
    est_xyz = est[:, :3, 3]
    if align:
        t = umeyama_alignment(est_xyz, gt[:, :3, 3])
        est_xyz = est_xyz @ t[:3, :3].T + t[:3, 3]
    residual = np.linalg.norm(est_xyz - gt[:, :3, 3], axis=1)
    return float(np.sqrt(np.mean(residual**2)))


def rpe(est: np.ndarray, gt: np.ndarray, delta: int = 1) -> tuple[float, float]:
    """Relative pose error over ``delta`` frames: ``(RMSE translation m, RMSE rotation deg)``.

    Error per pair ``inv(inv(gt_i) gt_j) @ (inv(est_i) est_j)``, ``j = i + delta`` (evo's RPE).
    """
    _check_pair(est, gt)
    if len(gt) <= delta:
        return float("nan"), float("nan")
    rel_gt = inverse(gt[:-delta]) @ gt[delta:]
    rel_est = inverse(est[:-delta]) @ est[delta:]
    err = inverse(rel_gt) @ rel_est
    trans = np.linalg.norm(err[:, :3, 3], axis=1)
    rot = np.degrees(rotation_angle(err[:, :3, :3]))
    return float(np.sqrt(np.mean(trans**2))), float(np.sqrt(np.mean(rot**2)))


def trajectory_metrics(
    est: np.ndarray, gt: np.ndarray, frame_period_s: float = 0.1
) -> dict[str, float | None]:
    """The odometry metrics of ``metrics.json``: ATE, RPE, KITTI t_err / r_err, path length."""
    t_err, r_err = kitti_metrics(est, gt, frame_period_s=frame_period_s)
    rpe_t, rpe_r = rpe(est, gt)
    return {
        "path_length_m": path_length(gt),
        "ate_rmse_m": ate_rmse(est, gt),
        "rpe_trans_m": _finite_or_none(rpe_t),
        "rpe_rot_deg": _finite_or_none(rpe_r),
        "t_err_pct": t_err,
        "r_err_deg_per_100m": r_err,
    }


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _check_pair(est: np.ndarray, gt: np.ndarray) -> None:
    if est.shape != gt.shape or est.ndim != 3 or est.shape[1:] != (4, 4):
        raise ValueError(f"estimate {est.shape} and ground truth {gt.shape} must both be (T, 4, 4)")
