"""Trajectory plots: top-down ground truth vs estimate (keyframes marked), error vs distance."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dlc.eval.odometry import errors_by_length, kitti_segment_errors


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_trajectory(
    path: str | Path,
    est: np.ndarray,
    gt: np.ndarray | None = None,
    keyframe_indices: Sequence[int] = (),
    title: str = "",
    others: dict[str, np.ndarray] | None = None,
    loop_edges: Sequence[tuple[int, int]] = (),
) -> Path:
    """Top-down (x-y of the LiDAR world frame) plot of ``(T, 4, 4)`` poses, written as PNG.

    ``loop_edges`` are ``(query_frame, candidate_frame)`` pairs drawn as lines between the
    two estimated positions (accepted loop closures).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    if gt is not None:
        ax.plot(gt[:, 0, 3], gt[:, 1, 3], "k-", lw=1.5, label="ground truth")
    ax.plot(est[:, 0, 3], est[:, 1, 3], "-", color="tab:blue", lw=1.2, label="estimate")
    for name, poses in (others or {}).items():
        ax.plot(poses[:, 0, 3], poses[:, 1, 3], "-", lw=1.0, label=name)
    kf = np.asarray(list(keyframe_indices), dtype=int)
    kf = kf[(kf >= 0) & (kf < len(est))]
    if len(kf):
        ax.plot(est[kf, 0, 3], est[kf, 1, 3], "o", ms=3, color="tab:orange", label="keyframes")
    for n, (a, b) in enumerate(loop_edges):
        if 0 <= a < len(est) and 0 <= b < len(est):
            ax.plot(
                est[[a, b], 0, 3],
                est[[a, b], 1, 3],
                "-",
                color="tab:red",
                lw=0.8,
                label="loop closures" if n == 0 else None,
            )
    ax.plot(est[:1, 0, 3], est[:1, 1, 3], "g^", ms=8, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "trajectory (top-down)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_error_vs_distance(path: str | Path, est: np.ndarray, gt: np.ndarray) -> Path | None:
    """KITTI-style translational / rotational error per segment length (PNG); None if too short."""
    by_length = errors_by_length(kitti_segment_errors(est, gt))
    if not by_length:
        return None
    plt = _pyplot()
    lengths = list(by_length)
    t_err = [by_length[k][0] for k in lengths]
    r_err = [by_length[k][1] for k in lengths]
    fig, (ax_t, ax_r) = plt.subplots(1, 2, figsize=(9, 3.5), dpi=110)
    ax_t.plot(lengths, t_err, "o-")
    ax_t.set_xlabel("segment length [m]")
    ax_t.set_ylabel("translation error [%]")
    ax_r.plot(lengths, r_err, "o-", color="tab:red")
    ax_r.set_xlabel("segment length [m]")
    ax_r.set_ylabel("rotation error [deg/100 m]")
    for ax in (ax_t, ax_r):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
