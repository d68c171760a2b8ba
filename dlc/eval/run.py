"""The run driver: run a pipeline over a sequence (:mod:`dlc.slam.run_loop`), then score the
run folder: ``metrics.json`` (the run's summary plus the trajectory metrics against the ground
truth), ``trajectory.png`` and ``error_vs_distance.png``.

:func:`run_slam` (``scripts/run_slam.py``) and :func:`run_baseline`
(``scripts/run_baseline.py``) build the pipeline of a composed config and call
:func:`run_and_score`; the benchmarks (:mod:`dlc.eval.bench_slam`) use it too.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig

from dlc.eval.odometry import path_length, trajectory_metrics
from dlc.eval.plots import plot_error_vs_distance, plot_trajectory
from dlc.geometry.se3 import lidar_to_cam
from dlc.io.frame import Sequence
from dlc.slam.outputs import print_summary, write_metrics
from dlc.slam.pipeline import build_baseline, build_pipeline
from dlc.slam.run_loop import Pipeline, RunResult

#: trajectory metrics of ``metrics.json`` (None until scored, or without ground truth)
ACCURACY_KEYS = (
    "path_length_m",
    "ate_rmse_m",
    "rpe_trans_m",
    "rpe_rot_deg",
    "t_err_pct",
    "r_err_deg_per_100m",
)


def accuracy_metrics(sequence: Sequence, poses: np.ndarray) -> dict:
    """Trajectory metrics of ``poses`` (world_T_lidar) against the sequence's ground truth.

    Computed in the frame convention of the ground-truth file (camera frame for KITTI layout,
    so t_err / r_err equal the devkit's); only ``path_length_m`` (of the estimate) without GT.
    """
    gt = sequence.poses
    if gt is None:
        return {"path_length_m": path_length(poses), "ground_truth": False}
    tr = getattr(sequence, "tr", None)
    est_f, gt_f = (poses, gt) if tr is None else (lidar_to_cam(poses, tr), lidar_to_cam(gt, tr))
    times = np.asarray(sequence.times)
    period = float(np.median(np.diff(times))) if len(times) > 1 else 0.1
    return {**trajectory_metrics(est_f, gt_f, frame_period_s=period), "ground_truth": True}


def score_run(
    result: RunResult,
    sequence: Sequence,
    out_dir: str | Path,
    *,
    info: Mapping[str, Any] | None = None,
    plots: bool = True,
) -> dict:
    """Write ``metrics.json`` (``info``, the run's summary, its error, and for a finished run
    the trajectory metrics) and, with ``plots``, the trajectory plots; returns the metrics."""
    out_dir = Path(out_dir)
    metrics = {**(info or {}), **result.summary, **dict.fromkeys(ACCURACY_KEYS)}
    if result.error:
        metrics["error"] = result.error
    if result.poses is not None:
        metrics.update(accuracy_metrics(sequence, result.poses))
        if plots:
            title = f"{result.summary['pipeline']}: {result.summary['sequence']}"
            plot_trajectory(out_dir / "trajectory.png", result.poses, sequence.poses,
                            result.keyframe_frames, title=title,
                            loop_edges=result.loop_frames)  # fmt: skip
            if sequence.poses is not None:
                plot_error_vs_distance(out_dir / "error_vs_distance.png", result.poses,
                                       sequence.poses)  # fmt: skip
    write_metrics(out_dir / "metrics.json", metrics)
    return metrics


def run_and_score(
    pipeline: Pipeline,
    sequence: Sequence,
    out_dir: str | Path,
    *,
    progress: bool = True,
    info: Mapping[str, Any] | None = None,
    plots: bool = True,
    realtime: bool = False,
) -> dict:
    """Run ``pipeline`` over every frame of ``sequence`` into ``out_dir`` and score it
    (:func:`score_run`); returns the metrics. ``metrics.json`` is written also when an error
    or Ctrl-C stops the run (status failed / interrupted), before the error propagates."""
    run = pipeline.start(sequence, out_dir, progress=progress)
    try:
        run.drive(realtime)
    finally:
        metrics = score_run(run.result, sequence, out_dir, info=info, plots=plots)
    return metrics


def run_slam(cfg: DictConfig, dataset_choice: str | None = None) -> dict:
    """The ``run_slam`` job: the harness pipeline of ``cfg`` over its dataset into
    ``cfg.out_dir``, scored; prints the summary and returns the metrics.

    ``dataset_choice`` is the ``dataset=`` option (``scan_correction: auto`` depends on it).
    """
    out_dir = Path(cfg.out_dir)
    sequence = instantiate(cfg.dataset)
    pipeline = build_pipeline(cfg, sequence, dataset_choice)
    info = {"method": f"dlc/{pipeline.name}", "dataset": dataset_choice}
    metrics = run_and_score(pipeline, sequence, out_dir, progress=cfg.progress, info=info,
                            plots=cfg.plots)  # fmt: skip
    print_summary(metrics, title=f"run_slam: {out_dir}")
    return metrics


def run_baseline(cfg: DictConfig, dataset_choice: str | None = None) -> dict:
    """The ``run_baseline`` job: the ``method`` front end (bare KISS-ICP or KISS-SLAM) over
    the dataset of ``cfg`` into ``cfg.out_dir``, through the same run loop and scoring as
    :func:`run_slam`; prints the summary and returns the metrics."""
    out_dir = Path(cfg.out_dir)
    sequence = instantiate(cfg.dataset)
    pipeline = build_baseline(cfg, sequence, dataset_choice)
    info = {"method": pipeline.name, "dataset": dataset_choice}
    metrics = run_and_score(pipeline, sequence, out_dir, progress=cfg.progress, info=info,
                            plots=cfg.plots)  # fmt: skip
    print_summary(metrics, title=f"run_baseline {pipeline.name}: {out_dir}")
    return metrics
