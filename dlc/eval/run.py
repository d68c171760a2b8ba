"""The run driver: claim the run folder (:mod:`dlc.slam.run_folder`), run a pipeline over a
sequence (:mod:`dlc.slam.run_loop`), then score the run folder: ``metrics.json`` (the run's
summary plus the trajectory metrics against the ground truth), ``trajectory.png`` and
``error_vs_distance.png``. ``metrics.json`` says ``status: running`` from the start and ends
``ok``, ``failed`` or ``interrupted`` (SIGINT / SIGTERM).

:func:`run_slam` (``scripts/run_slam.py``) and :func:`run_baseline`
(``scripts/run_baseline.py``) build the pipeline of a composed config and call
:func:`run_and_score`; the benchmarks (:mod:`dlc.eval.bench_slam`) use it too.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig

from dlc.errors import DlcError
from dlc.eval.odometry import path_length, trajectory_metrics
from dlc.eval.plots import plot_error_vs_distance, plot_trajectory
from dlc.geometry.se3 import lidar_to_cam
from dlc.io.frame import Sequence
from dlc.slam.interrupts import RunInterrupted, stop_on_signals
from dlc.slam.outputs import named_write_errors, print_summary, write_metrics
from dlc.slam.pipeline import build_baseline, build_pipeline
from dlc.slam.run_folder import check_run_folder, claim_run_folder
from dlc.slam.run_loop import Pipeline, RunLoop, RunResult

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
            with named_write_errors(out_dir / "trajectory.png"):
                plot_trajectory(out_dir / "trajectory.png", result.poses, sequence.poses,
                                result.keyframe_frames, title=title,
                                loop_edges=result.loop_frames)  # fmt: skip
            if sequence.poses is not None:
                with named_write_errors(out_dir / "error_vs_distance.png"):
                    plot_error_vs_distance(out_dir / "error_vs_distance.png", result.poses,
                                           sequence.poses)  # fmt: skip
    write_metrics(out_dir / "metrics.json", metrics)
    return metrics


def _record_stop(run: RunLoop, err: BaseException, sequence: Sequence, out_dir: Path,
                 info: Mapping[str, Any] | None) -> None:  # fmt: skip
    """``metrics.json`` of a run that an error or a signal stopped (also one stopped while
    it was being scored); a folder that cannot take it any more only gets a warning, so the
    error that stopped the run is the one reported."""
    result = run.result if run.result is not None else run.close()
    if isinstance(err, RunInterrupted):
        err.frames_done = result.summary["frames_done"]
    if result.summary["status"] in ("running", "ok"):
        interrupted = isinstance(err, KeyboardInterrupt)
        result.summary["status"] = "interrupted" if interrupted else "failed"
        result.error = None if interrupted else f"{type(err).__name__}: {err}"
    try:
        score_run(result, sequence, out_dir, info=info, plots=False)
    except DlcError as write_err:
        warnings.warn(f"the run's status is not recorded: {write_err}", stacklevel=3)


def run_and_score(
    pipeline: Pipeline,
    sequence: Sequence,
    out_dir: str | Path,
    *,
    progress: bool = True,
    info: Mapping[str, Any] | None = None,
    plots: bool = True,
    realtime: bool = False,
    overwrite: bool = False,
    keep: Collection[str] = (),
) -> dict:
    """Run ``pipeline`` over every frame of ``sequence`` into ``out_dir`` and score it
    (:func:`score_run`); returns the metrics.

    The folder is claimed first (:func:`~dlc.slam.run_folder.claim_run_folder`: locked, and
    refused when it holds anything but ``keep`` unless ``overwrite``). ``metrics.json`` says
    ``status: running`` until the run ends; it is written also when an error, Ctrl-C or
    SIGTERM stops the run (status failed / interrupted), before the error or
    :class:`~dlc.slam.interrupts.RunInterrupted` propagates.
    """
    out_dir = Path(out_dir)
    with stop_on_signals(), claim_run_folder(out_dir, overwrite=overwrite, keep=keep):
        try:
            run = pipeline.start(sequence, out_dir, progress=progress)
        except DlcError as err:  # its files cannot be opened: nothing ran
            failed = {**(info or {}), "status": "failed", "error": f"{type(err).__name__}: {err}",
                      "frames": len(sequence), "frames_done": 0}  # fmt: skip
            with contextlib.suppress(DlcError):
                write_metrics(out_dir / "metrics.json", failed)
            raise
        try:
            running = {**(info or {}), **run.summary(), **dict.fromkeys(ACCURACY_KEYS)}
            write_metrics(out_dir / "metrics.json", running)
            run.drive(realtime)
            return score_run(run.result, sequence, out_dir, info=info, plots=plots)
        except BaseException as err:
            _record_stop(run, err, sequence, out_dir, info)
            raise


def check_out_dir(cfg: DictConfig) -> None:
    """Before Hydra starts a ``run_slam`` / ``run_baseline`` job: refuse an ``out_dir`` that
    holds an earlier run unless ``overwrite=true`` (:func:`check_run_folder`)."""
    check_run_folder(cfg.out_dir, overwrite=bool(cfg.overwrite))


def hydra_entries(out_dir: Path) -> set[str]:
    """What Hydra wrote into ``out_dir`` before the job started (its output subfolder,
    ``.hydra/``, and the job log): names a run folder may hold before the run."""
    if not HydraConfig.initialized():
        return set()
    hydra = HydraConfig.get()
    if Path(hydra.runtime.output_dir).resolve() != out_dir.resolve():
        return set()
    return {name for name in (hydra.output_subdir, f"{hydra.job.name}.log") if name}


def run_job(pipeline: Pipeline, sequence: Sequence, cfg: DictConfig, info: dict,
            title: str) -> dict:  # fmt: skip
    """A script's run: :func:`run_and_score` into ``cfg.out_dir`` (``cfg.overwrite``), the
    summary printed. A signal ends the process after one line, with exit code 130 (SIGINT)
    or 143 (SIGTERM)."""
    out_dir = Path(cfg.out_dir)
    try:
        metrics = run_and_score(pipeline, sequence, out_dir, progress=cfg.progress, info=info,
                                plots=cfg.plots, overwrite=cfg.overwrite,
                                keep=hydra_entries(out_dir))  # fmt: skip
    except RunInterrupted as err:
        print(f"interrupted: {out_dir}: stopped by {err.signal_name} after {err.frames_done or 0}"
              " frames; their poses are kept, metrics.json says status interrupted",
              file=sys.stderr)  # fmt: skip
        raise SystemExit(err.exit_code) from None
    print_summary(metrics, title=title)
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
    return run_job(pipeline, sequence, cfg, info, f"run_slam: {out_dir}")


def run_baseline(cfg: DictConfig, dataset_choice: str | None = None) -> dict:
    """The ``run_baseline`` job: the ``method`` front end (bare KISS-ICP or KISS-SLAM) over
    the dataset of ``cfg`` into ``cfg.out_dir``, through the same run loop and scoring as
    :func:`run_slam`; prints the summary and returns the metrics."""
    out_dir = Path(cfg.out_dir)
    sequence = instantiate(cfg.dataset)
    pipeline = build_baseline(cfg, sequence, dataset_choice)
    info = {"method": pipeline.name, "dataset": dataset_choice}
    return run_job(pipeline, sequence, cfg, info, f"run_baseline {pipeline.name}: {out_dir}")
