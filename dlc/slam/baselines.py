"""Baseline front ends, run by the same run loop on the same input points as the harness.

- ``method=kiss_icp``: :class:`BareKissICP`, bare ``kiss_icp.KissICP.register_frame``.
- ``method=kiss_slam``: :class:`KissSlamFrontEnd`, the ``kiss-slam`` package (KISS-ICP +
  MapClosures loop closure + pose graph) through its Python API
  (``kiss_slam.slam.KissSLAM``), driven as its own pipeline drives it.

Both get the scans after :func:`dlc.slam.odometry.correct_scan` (the run loop applies the same
correction as for the harness), per-point timestamps normalised per scan, and the KISS-ICP
settings of the Hydra ``odometry`` group (:func:`kiss_settings`); their end-of-sweep poses are
moved to the frame time exactly as the harness does
(:func:`dlc.slam.odometry.sweep_to_frame_time`), so all write comparable files. Neither
predicts the pose of an unreadable frame (the frame is left out of its input).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from dlc.io.frame import Frame, Sequence
from dlc.slam.frontend import FinalTrajectory, OdometryResult
from dlc.slam.odometry import kiss_config, normalised_stamps, resolve_deskew, sweep_to_frame_time
from dlc.slam.odometry_range import resolve_max_range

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


def kiss_settings(odometry_cfg: Mapping[str, Any], sequence: Sequence | None = None) -> dict:
    """The KISS-ICP fields of an ``odometry`` config (drops ``_target_``, imu, ...), with
    ``deskew: auto`` resolved for ``sequence`` (:func:`dlc.slam.odometry.resolve_deskew`) and
    ``max_range_m: auto`` from its ranges (:func:`dlc.slam.odometry_range.resolve_max_range`)."""
    settings = {k: odometry_cfg[k] for k in KISS_SETTINGS if k in odometry_cfg}
    settings["deskew"] = resolve_deskew(settings.get("deskew", "auto"), sequence)
    if "max_range_m" in settings:
        settings["max_range_m"] = resolve_max_range(settings["max_range_m"], sequence)
    return settings


class _SweepFrontEnd:
    """Shared by the baselines: stamps per scan, frame-time poses, no prediction on skips."""

    def __init__(self, settings: Mapping[str, Any]):
        self.deskew = bool(settings["deskew"])

    def start(self, sequence: Sequence, track_points: bool) -> None:
        """Nothing to set up: the baselines read no IMU and track no points."""

    def skip(self, frame_time: float) -> None:
        """An unreadable frame is left out of the input."""
        return None

    def _input(self, frame: Frame, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        xyz = points[:, :3].astype(np.float64)
        stamps, fraction = normalised_stamps(frame.timestamps if self.deskew else None)
        return xyz, stamps, fraction


class BareKissICP(_SweepFrontEnd):
    """``kiss_icp.KissICP.register_frame`` in a plain loop (``method=kiss_icp``).

    Args:
        settings: :func:`kiss_settings` of the ``odometry`` config.
    """

    name = "kiss_icp"

    def __init__(self, settings: Mapping[str, Any]):
        from kiss_icp.kiss_icp import KissICP

        super().__init__(settings)
        self.kiss = KissICP(kiss_config(**settings))

    def register(self, frame: Frame, points: np.ndarray) -> OdometryResult:
        xyz, stamps, fraction = self._input(frame, points)
        prior = self.kiss.last_delta.copy()
        deskewed, _ = self.kiss.register_frame(xyz, stamps)
        sweep = self.kiss.last_pose.copy()
        return OdometryResult(sweep_to_frame_time(sweep, prior, fraction), sweep, deskewed, None)

    def finish(self) -> FinalTrajectory:
        return FinalTrajectory()


class KissSlamFrontEnd(_SweepFrontEnd):
    """The ``kiss-slam`` package's ``KissSLAM`` (``method=kiss_slam``).

    Poses stream as ``keypose x odometry pose`` of the current local map; at the end the
    package's fine-grained optimisation gives the final trajectory (as
    ``kiss_slam.pipeline.SlamPipeline`` does at the end of a sequence).

    Args:
        settings: :func:`kiss_settings` of the ``odometry`` config.
        local_mapper, loop_closer, pose_graph_optimizer: ``kiss_slam.config.KissSLAMConfig``
            fields (the package's defaults when None).
    """

    name = "kiss_slam"

    def __init__(
        self,
        settings: Mapping[str, Any],
        local_mapper: Mapping[str, Any] | None = None,
        loop_closer: Mapping[str, Any] | None = None,
        pose_graph_optimizer: Mapping[str, Any] | None = None,
    ):
        from kiss_slam.config import KissSLAMConfig
        from kiss_slam.config.config import KissOdometryConfig
        from kiss_slam.slam import KissSLAM

        super().__init__(settings)
        kc = kiss_config(**settings)
        odometry = KissOdometryConfig(
            preprocessing=kc.data,
            registration=kc.registration,
            mapping=kc.mapping,
            adaptive_threshold=kc.adaptive_threshold,
        )
        fields = {"local_mapper": local_mapper, "loop_closer": loop_closer,
                  "pose_graph_optimizer": pose_graph_optimizer}  # fmt: skip
        extra = {k: dict(v) for k, v in fields.items() if v is not None}
        self.config = KissSLAMConfig(odometry=odometry, **extra)
        self.slam = KissSLAM(self.config)
        self._priors: list[np.ndarray] = []
        self._fractions: list[float] = []

    def register(self, frame: Frame, points: np.ndarray) -> OdometryResult:
        xyz, stamps, fraction = self._input(frame, points)
        prior = self.slam.odometry.last_delta.copy()
        self.slam.process_scan(xyz, stamps)
        keypose = self.slam.local_map_graph.last_local_map.keypose
        sweep = keypose @ self.slam.odometry.last_pose
        self._priors.append(prior)
        self._fractions.append(fraction)
        pose = sweep_to_frame_time(sweep, prior, fraction)
        return OdometryResult(pose, sweep, np.zeros((0, 3)), None)

    def finish(self) -> FinalTrajectory:
        self.slam.generate_new_node()
        self.slam.local_map_graph.erase_last_local_map()
        poses, _ = self.slam.fine_grained_optimization()
        poses, n = np.asarray(poses), len(self._priors)
        loops = len(self.slam.closures)
        if len(poses) != n:
            warnings.warn(f"kiss_slam returned {len(poses)} poses for {n} frames", stacklevel=2)
            return FinalTrajectory(None, loops)
        final = [
            sweep_to_frame_time(p, d, f)
            for p, d, f in zip(poses, self._priors, self._fractions, strict=True)
        ]
        return FinalTrajectory(np.stack(final), loops)
