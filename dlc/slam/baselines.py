"""Baselines run on the same dataset object and input points as the harness.

- ``kiss_icp``: bare ``kiss_icp.KissICP.register_frame`` in a plain loop (no harness).
- ``kiss_slam``: the ``kiss-slam`` package (KISS-ICP + MapClosures loop closure + pose graph)
  through its Python API (``kiss_slam.slam.KissSLAM``), as its own pipeline drives it.

Both get the scans after :func:`dlc.slam.odometry.correct_scan` (the same correction the
harness applies), per-point timestamps normalised per scan, and the KISS-ICP settings of the
Hydra ``odometry`` group; their end-of-sweep poses are moved to the frame time exactly as the
harness does (:func:`dlc.slam.odometry.sweep_to_frame_time`), so all write comparable files.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

from dlc.errors import ConfigError, DataError
from dlc.io.frame import Sequence
from dlc.slam.odometry import (
    correct_scan,
    kiss_config,
    normalised_stamps,
    sweep_to_frame_time,
)
from dlc.slam.outputs import RunWriter, write_metrics
from dlc.slam.pipeline import accuracy_metrics

KISS_SETTINGS = (
    "max_range_m",
    "min_range_m",
    "voxel_size_m",
    "max_points_per_voxel",
    "deskew",
    "max_num_iterations",
    "convergence_criterion",
    "max_num_threads",
    "initial_threshold_m",
    "min_motion_th_m",
    "fixed_threshold_m",
)


def kiss_settings(odometry_cfg: dict, sequence=None) -> dict:
    """The KISS-ICP fields of an ``odometry`` config (drops ``_target_``, imu, ...), with
    ``deskew: auto`` resolved for ``sequence`` (:func:`dlc.slam.odometry.resolve_deskew`)."""
    from dlc.slam.odometry import resolve_deskew

    settings = {k: odometry_cfg[k] for k in KISS_SETTINGS if k in odometry_cfg}
    settings["deskew"] = resolve_deskew(settings.get("deskew", "auto"), sequence)
    return settings


class _KissICPStepper:
    name = "kiss_icp"

    def __init__(self, settings: dict, method_cfg: dict):
        from kiss_icp.kiss_icp import KissICP

        self.kiss = KissICP(kiss_config(**settings))

    def prior(self) -> np.ndarray:
        return self.kiss.last_delta.copy()

    def step(self, xyz: np.ndarray, stamps: np.ndarray) -> np.ndarray:
        self.kiss.register_frame(xyz, stamps)
        return self.kiss.last_pose.copy()

    def final_poses(self, n: int) -> np.ndarray | None:
        return None


class _KissSLAMStepper:
    name = "kiss_slam"

    def __init__(self, settings: dict, method_cfg: dict):
        from kiss_slam.config import KissSLAMConfig
        from kiss_slam.config.config import KissOdometryConfig
        from kiss_slam.slam import KissSLAM

        kc = kiss_config(**settings)
        odometry = KissOdometryConfig(
            preprocessing=kc.data,
            registration=kc.registration,
            mapping=kc.mapping,
            adaptive_threshold=kc.adaptive_threshold,
        )
        extra = {k: v for k, v in method_cfg.items() if k in KissSLAMConfig.model_fields}
        self.config = KissSLAMConfig(odometry=odometry, **extra)
        self.slam = KissSLAM(self.config)

    def prior(self) -> np.ndarray:
        return self.slam.odometry.last_delta.copy()

    def step(self, xyz: np.ndarray, stamps: np.ndarray) -> np.ndarray:
        self.slam.process_scan(xyz, stamps)
        keypose = self.slam.local_map_graph.last_local_map.keypose
        return keypose @ self.slam.odometry.last_pose

    def final_poses(self, n: int) -> np.ndarray | None:
        # as kiss_slam.pipeline.SlamPipeline._run_pipeline does at the end of a sequence
        self.slam.generate_new_node()
        self.slam.local_map_graph.erase_last_local_map()
        poses, _ = self.slam.fine_grained_optimization()
        poses = np.asarray(poses)
        if len(poses) != n:
            warnings.warn(f"kiss_slam returned {len(poses)} poses for {n} frames", stacklevel=2)
            return None
        return poses

    @property
    def closures(self) -> int:
        return len(self.slam.closures)


STEPPERS = {"kiss_icp": _KissICPStepper, "kiss_slam": _KissSLAMStepper}


def run_baseline(
    method: str,
    sequence: Sequence,
    out_dir: str | Path,
    odometry_cfg: dict,
    method_cfg: dict | None = None,
    scan_correction: str = "none",
    progress: bool = True,
    plots: bool = True,
) -> dict:
    """Run a baseline over ``sequence`` and write the run directory (same files as run_slam).

    Unreadable frames raise, or with ``sequence.skip_bad_frames`` are left out of the input
    and their poses interpolated afterwards.
    """
    if method not in STEPPERS:
        raise ConfigError(f"method={method!r}: choose one of {sorted(STEPPERS)}")
    from dlc.geometry.se3 import interpolate_pose
    from dlc.slam.pipeline import _progress

    out_dir = Path(out_dir)
    settings = kiss_settings(odometry_cfg, sequence)
    stepper = STEPPERS[method](settings, dict(method_cfg or {}))
    deskew = settings["deskew"]
    writer = RunWriter(out_dir, getattr(sequence, "tr", None), ["load", "preprocess", method])
    n = len(sequence)
    good: list[int] = []
    priors, fractions, poses_sweep, frame_ms = [], [], [], []
    bar = _progress(n, progress, f"{method} {getattr(sequence, 'name', '')}")
    skipped: list[int] = []
    try:
        for i in range(n):
            t0 = time.perf_counter()
            try:
                frame = sequence[i]
            except DataError as err:
                if not getattr(sequence, "skip_bad_frames", False):
                    raise
                warnings.warn(f"skipping frame {i}: {err}", stacklevel=2)
                skipped.append(i)
                bar.update(1)
                continue
            t1 = time.perf_counter()
            points = correct_scan(frame.points, scan_correction)
            xyz = points[:, :3].astype(np.float64)
            stamps, fraction = normalised_stamps(frame.timestamps if deskew else None)
            t2 = time.perf_counter()
            prior = stepper.prior()
            pose_sweep = stepper.step(xyz, stamps)
            t3 = time.perf_counter()
            good.append(i)
            priors.append(prior)
            fractions.append(fraction)
            poses_sweep.append(pose_sweep)
            ms = {"load": (t1 - t0) * 1e3, "preprocess": (t2 - t1) * 1e3, method: (t3 - t2) * 1e3}
            writer.timing(i, ms)
            frame_ms.append(sum(ms.values()))
            bar.update(1)
        final = stepper.final_poses(len(good))
        sweep = np.stack(poses_sweep) if final is None else final
        poses_good = np.stack(
            [sweep_to_frame_time(p, d, f) for p, d, f in zip(sweep, priors, fractions, strict=True)]
        )
    finally:
        bar.close()
        writer.close()
    # interpolate unreadable frames between their good neighbours (hold at the ends)
    times = np.asarray(sequence.times)
    poses = np.zeros((n, 4, 4))
    poses[good] = poses_good
    for j in skipped:
        after = [g for g in good if g > j]
        before = [g for g in good if g < j]
        if before and after:
            a, b = before[-1], after[0]
            alpha = (times[j] - times[a]) / max(times[b] - times[a], 1e-12)
            poses[j] = interpolate_pose(poses[a], poses[b], alpha)
        else:
            poses[j] = poses[(before or after)[-1 if before else 0]]
    writer.finalize(times, poses)
    median = float(np.median(frame_ms)) if frame_ms else None
    metrics = {
        "method": method,
        "status": "ok",
        "sequence": getattr(sequence, "name", ""),
        "frames": n,
        "skipped_frames": len(skipped),
        "skipped_frame_indices": skipped,
        "scan_correction": scan_correction,
        "loops": getattr(stepper, "closures", 0),
        "ms_per_frame_median": median,
        "ms_per_frame_mean": float(np.mean(frame_ms)) if frame_ms else None,
        "hz": 1000.0 / median if median else None,
        "ate_rmse_m": None,
        "rpe_trans_m": None,
        "t_err_pct": None,
        "r_err_deg_per_100m": None,
        **accuracy_metrics(sequence, poses),
    }
    write_metrics(out_dir / "metrics.json", metrics)
    if plots:
        from dlc.eval.plots import plot_error_vs_distance, plot_trajectory

        plot_trajectory(out_dir / "trajectory.png", poses, sequence.poses, title=method)
        if sequence.poses is not None:
            plot_error_vs_distance(out_dir / "error_vs_distance.png", poses, sequence.poses)
    return metrics
