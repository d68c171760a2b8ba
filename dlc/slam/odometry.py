"""KISS-ICP odometry behind dlc's frame/pose conventions (a thin wrapper over ``kiss_icp.KissICP``).

What the wrapper adds to ``KissICP.register_frame``:

- input: a :class:`dlc.io.Frame` (``float32 (N, 4)`` points, per-point timestamps in seconds
  relative to the frame time). KISS-ICP normalises timestamps per scan to [0, 1] and deskews to
  the **end** of the sweep; we hand it normalised stamps and convert its pose back to the
  **frame time** (timestamp 0, the time of the ground-truth pose) with :func:`sweep_to_frame_time`.
- KISS-ICP crops to (min_range, max_range) after deskewing and returns the deskewed points in
  input order; the wrapper recovers which input points survived (``OdometryResult.keep``), so
  intensities and labels travel with the deskewed points.
- ``imu=true``: the gyro integrated between two scans replaces the rotation of the
  constant-velocity prediction, which KISS-ICP uses both as the ICP initial guess and to deskew.
- scans with fewer than ``min_points`` points are not registered: the pose coasts on the
  constant-velocity model and the frame is reported ``degenerate``.
- ``replay``: register a sequence once and replay its poses in later runs
  (:mod:`dlc.slam.odometry_replay`).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from kiss_icp.config import KISSConfig
from kiss_icp.config.config import (
    AdaptiveThresholdConfig,
    DataConfig,
    MappingConfig,
    RegistrationConfig,
)
from kiss_icp.kiss_icp import KissICP

from dlc.errors import ConfigError
from dlc.geometry.se3 import make_pose, scale_motion, se3_exp, se3_log
from dlc.io.frame import Frame, Sequence
from dlc.slam.frontend import FinalTrajectory, OdometryResult
from dlc.slam.imu import GyroIntegrator
from dlc.slam.odometry_replay import OdometryRecord, record_key, replay_mode

SCAN_CORRECTIONS = ("none", "kitti_hdl64")


def correct_scan(points: np.ndarray, correction: str) -> np.ndarray:
    """Sensor-specific point correction, applied identically to every method's input.

    ``kitti_hdl64``: KISS-ICP's vertical-angle fix for KITTI's HDL-64E intrinsic calibration
    (from IMLS-SLAM / CT-ICP; its KITTI loader applies it). It belongs to the real KITTI
    recordings only: never apply it to other sensors or to simulated HDL-64 scans.
    """
    if correction == "none":
        return points
    if correction == "kitti_hdl64":
        from kiss_icp.pybind import kiss_icp_pybind

        xyz = np.asarray(
            kiss_icp_pybind._correct_kitti_scan(
                kiss_icp_pybind._Vector3dVector(points[:, :3].astype(np.float64))
            )
        )
        out = points.copy()
        out[:, :3] = xyz
        return out
    raise ConfigError(f"scan_correction={correction!r}: choose one of {SCAN_CORRECTIONS}")


def points_motion_compensated(sequence) -> bool:
    """Whether a sequence's scans are already motion-compensated (deskewed).

    ``meta.yaml`` may say so (``points_motion_compensated``); dlc's simulator always writes
    compensated scans (every point in the sensor frame at the frame time, per-point timestamps
    kept), so its sequences count as compensated when the key is absent.
    """
    meta = getattr(sequence, "meta", None) or {}
    if "points_motion_compensated" in meta:
        return bool(meta["points_motion_compensated"])
    return meta.get("generator") == "dlc.sim"


def resolve_deskew(setting: bool | str, sequence) -> bool:
    """``odometry.deskew``: true / false, or ``auto`` = deskew unless the scans are already
    motion-compensated (:func:`points_motion_compensated`). Deskewing needs per-point stamps."""
    if isinstance(setting, str):
        if setting != "auto":
            raise ConfigError(f"odometry.deskew={setting!r}: use true, false or auto")
        return not points_motion_compensated(sequence)
    return bool(setting)


def normalised_stamps(stamps: np.ndarray | None) -> tuple[np.ndarray, float]:
    """Per-scan timestamps for KISS-ICP and the sweep fraction back to the frame time.

    Returns ``(stamps in [0, 1], fraction)``; ``fraction = t_max / (t_max - t_min)`` is how many
    sweep lengths lie between the frame time (t = 0) and KISS-ICP's reference (the last point).
    Without usable stamps (None, empty, or all equal) returns an empty array and 0.
    """
    if stamps is None or len(stamps) == 0:
        return np.zeros(0), 0.0
    lo, hi = float(stamps.min()), float(stamps.max())
    if not hi - lo > 1e-9:
        return np.zeros(0), 0.0
    return (stamps - lo) / (hi - lo), hi / (hi - lo)


def sweep_to_frame_time(pose_sweep_end: np.ndarray, delta: np.ndarray, fraction: float):
    """Pose at the frame time from KISS-ICP's end-of-sweep pose.

    ``delta`` is the motion over one sweep that KISS-ICP deskewed with (its constant-velocity
    prediction ``last_delta`` at the time of the call), ``fraction`` from
    :func:`normalised_stamps`: ``pose @ exp(-fraction * log(delta))``.
    """
    if fraction == 0.0:
        return pose_sweep_end
    return pose_sweep_end @ scale_motion(delta, -fraction)


def kiss_config(
    *,
    max_range_m: float = 100.0,
    min_range_m: float = 0.0,
    voxel_size_m: float | None = None,
    max_points_per_voxel: int = 20,
    deskew: bool = True,
    max_num_iterations: int = 500,
    convergence_criterion: float = 1e-4,
    max_num_threads: int = 0,
    initial_threshold_m: float = 2.0,
    min_motion_th_m: float = 0.1,
    fixed_threshold_m: float | None = None,
) -> KISSConfig:
    """KISS-ICP's pydantic config from our Hydra ``odometry`` fields (same defaults as KISS-ICP;
    ``voxel_size_m=None`` -> ``max_range_m / 100`` as in ``kiss_icp.config.load_config``)."""
    if max_range_m <= min_range_m:
        raise ConfigError(f"odometry.max_range_m={max_range_m} must exceed min_range_m")
    return KISSConfig(
        data=DataConfig(max_range=max_range_m, min_range=min_range_m, deskew=deskew),
        mapping=MappingConfig(
            voxel_size=voxel_size_m if voxel_size_m is not None else max_range_m / 100.0,
            max_points_per_voxel=max_points_per_voxel,
        ),
        registration=RegistrationConfig(
            max_num_iterations=max_num_iterations,
            convergence_criterion=convergence_criterion,
            max_num_threads=max_num_threads,
        ),
        adaptive_threshold=AdaptiveThresholdConfig(
            fixed_threshold=fixed_threshold_m,
            initial_threshold=initial_threshold_m,
            min_motion_th=min_motion_th_m,
        ),
    )


class KissOdometry:
    """KISS-ICP scan-to-map odometry in dlc's conventions (see the module docstring); the
    harness's :class:`~dlc.slam.frontend.FrontEnd`.

    Args: the KISS-ICP settings of :func:`kiss_config`, plus
        imu: use the gyro of ``imu`` samples (set with :meth:`set_imu`) as rotation prior.
        min_points: scans with fewer points (after the range crop) are not registered.
        pose_reference: ``"frame_time"`` (ground-truth convention) or ``"sweep_end"``
            (KISS-ICP's raw output).
        deskew: true / false; ``auto`` is resolved per sequence by the pipeline
            (:func:`resolve_deskew`) and means true when no sequence is known.
        replay: false | ``record`` | true: register every scan / and save the poses in
            ``replay_cache`` / replay saved poses of the same scans and settings when there
            are (:mod:`dlc.slam.odometry_replay`).
        replay_cache: folder of the saved poses (one ``.npz`` per sequence and settings).
        scan_correction: the correction the run applies to the scans before they reach
            :meth:`register` (:func:`correct_scan`); part of the saved poses' key.
    """

    name = "odometry"

    def __init__(
        self,
        *,
        imu: bool = False,
        min_points: int = 100,
        pose_reference: str = "frame_time",
        replay: bool | str = False,
        replay_cache: str | Path = "datasets/cache/odometry",
        scan_correction: str = "none",
        **kiss_settings,
    ):
        if pose_reference not in ("frame_time", "sweep_end"):
            raise ConfigError(f"odometry.pose_reference={pose_reference!r}: frame_time|sweep_end")
        if kiss_settings.get("deskew") == "auto":
            kiss_settings["deskew"] = True
        self.config = kiss_config(**kiss_settings)
        self.kiss = KissICP(self.config)
        self.use_imu = imu
        self.min_points = int(min_points)
        self.pose_reference = pose_reference
        self.gyro: GyroIntegrator | None = None
        self._prev_ref_time: float | None = None
        self._registered = 0
        self._sweep_offset = 0.0
        #: recover which input points the deskewed scan holds (``OdometryResult.keep``); the
        #: run turns it off when nothing consumes per-point attributes (no local maps)
        self.track_points = True
        self.replay = replay_mode(replay)
        self.replay_cache = Path(replay_cache)
        self.scan_correction = scan_correction
        self._record_path: Path | None = None
        self._replayed: OdometryRecord | None = None  # the poses this run replays
        self._recording: OdometryRecord | None = None  # the poses this run saves

    def start(self, sequence: Sequence, track_points: bool) -> None:
        """Before the first frame: the sequence's IMU samples, whether to track points, and
        with ``replay`` the saved poses to replay or the record to fill."""
        self.set_imu(sequence.imu)
        self.track_points = bool(track_points)
        if not self.replay:
            return
        settings = {"kiss": self.config.model_dump(), "imu": self.use_imu,
                    "min_points": self.min_points,
                    "scan_correction": self.scan_correction}  # fmt: skip
        self._record_path = self.replay_cache / f"{record_key(settings, sequence)}.npz"
        if self.replay is True:
            self._replayed = OdometryRecord.load(self._record_path, len(sequence))
        if self._replayed is None:
            self._recording = OdometryRecord.empty(len(sequence))

    def finish(self) -> FinalTrajectory:
        """The registered poses stand (no optimisation of its own); with ``replay`` a run that
        registered saves them."""
        if self._recording is not None:
            self._recording.save(self._record_path)
        return FinalTrajectory(replayed=self._replayed is not None)

    def set_imu(self, imu: np.ndarray | None) -> None:
        """Give the IMU samples of the sequence (``(M, 7)``); ignored unless ``imu=true``."""
        if not self.use_imu:
            return
        if imu is None:
            warnings.warn(
                "odometry.imu=true but the sequence has no imu.txt: LiDAR only", stacklevel=2
            )
            self.gyro = None
            return
        self.gyro = GyroIntegrator(imu)

    def register(self, frame: Frame, points: np.ndarray | None = None) -> OdometryResult:
        """Register one frame; ``points`` overrides ``frame.points`` (e.g. after a correction)."""
        points = frame.points if points is None else points
        keep = np.ones(len(points), dtype=bool)
        xyz = points[:, :3].astype(np.float64)
        stamps = frame.timestamps
        norm_stamps, fraction = normalised_stamps(stamps if self.config.data.deskew else None)
        self._sweep_offset = float(stamps.max()) if fraction else 0.0
        ref_time = frame.time + self._sweep_offset
        kiss = self.kiss
        if self.gyro is not None and self._prev_ref_time is not None and self._registered:
            if self.gyro.covers(self._prev_ref_time, ref_time):
                rot = self.gyro.rotation(self._prev_ref_time, ref_time)
                kiss.last_delta = make_pose(rot, kiss.last_delta[:3, 3])
        if self._too_few_in_range(xyz):
            # coast: constant-velocity prediction, map and threshold untouched
            previous = kiss.last_pose
            kiss.last_pose = previous @ kiss.last_delta
            self._prev_ref_time = ref_time
            pose = sweep_to_frame_time(kiss.last_pose, kiss.last_delta, fraction)
            return OdometryResult(
                self._reference(pose, kiss.last_pose), kiss.last_pose.copy(), xyz, keep, True
            )
        prior = kiss.last_delta.copy()  # the motion KISS-ICP deskews with
        if self._replayed is not None:
            deskewed = self._replay_frame(frame.index, xyz, norm_stamps)
        else:
            deskewed, _ = kiss.register_frame(xyz, norm_stamps)
        if self._recording is not None:
            self._recording.put(frame.index, xyz, kiss.last_pose)
        self._registered += 1
        self._prev_ref_time = ref_time
        sweep_pose = kiss.last_pose.copy()
        if not self.track_points:
            keep = None
        elif len(deskewed) != len(xyz):  # KISS-ICP crops after deskewing: find what it dropped
            keep = self._recover_keep(keep, xyz, norm_stamps, prior, len(deskewed))
        pose = sweep_to_frame_time(sweep_pose, prior, fraction)
        return OdometryResult(self._reference(pose, sweep_pose), sweep_pose, deskewed, keep)

    def _replay_frame(self, index: int, xyz: np.ndarray, stamps: np.ndarray) -> np.ndarray:
        """What ``KissICP.register_frame`` does to frame ``index``, its pose from the record:
        the scan cropped (and deskewed) by KISS-ICP's preprocessing, pose and motion set."""
        kiss = self.kiss
        deskewed = kiss.preprocessor.preprocess(xyz, stamps, kiss.last_delta)
        pose = self._replayed.pose(index, xyz, self._record_path)
        kiss.last_delta = np.linalg.inv(kiss.last_pose) @ pose
        kiss.last_pose = pose
        return deskewed

    def _too_few_in_range(self, xyz: np.ndarray) -> bool:
        """Whether fewer than ``min_points`` returns lie inside the range crop (an empty or
        all-zero scan, a blocked sensor): counted exactly for small scans, estimated from an
        even subsample of ``10 x min_points`` points for large ones (cheap on every scan)."""
        if len(xyz) < self.min_points:
            return True
        if len(xyz) < 50 * self.min_points:
            return int(self._in_range(xyz).sum()) < self.min_points
        step = len(xyz) // (10 * self.min_points)
        return int(self._in_range(xyz[::step]).sum()) * step < self.min_points

    def _in_range(self, xyz: np.ndarray) -> np.ndarray:
        r = np.linalg.norm(xyz, axis=1)
        return (r > self.config.data.min_range) & (r < self.config.data.max_range)

    def _recover_keep(
        self, keep: np.ndarray, xyz: np.ndarray, stamps: np.ndarray, prior: np.ndarray, m: int
    ) -> np.ndarray | None:
        """Input mask of the points KISS-ICP kept when its crop (after deskewing with ``prior``)
        dropped some: only points within the deskew displacement of a range limit can go."""
        data = self.config.data
        r = np.linalg.norm(xyz, axis=1)
        twist = se3_log(prior)
        bound = 1.1 * (np.linalg.norm(prior[:3, 3]) + np.linalg.norm(twist[3:]) * r) + 1e-3
        unsure = np.flatnonzero(
            (np.abs(r - data.max_range) <= bound) | (np.abs(r - data.min_range) <= bound)
        )
        kept = self._in_range(xyz)  # exact without deskewing; else exact outside ``unsure``
        if len(stamps):
            for i in unsure:
                q = se3_exp((stamps[i] - 1.0) * twist) @ np.append(xyz[i], 1.0)
                rq = float(np.linalg.norm(q[:3]))
                kept[i] = data.min_range < rq < data.max_range
        if kept.sum() != m:
            return None
        out = np.zeros_like(keep)
        out[np.flatnonzero(keep)[kept]] = True
        return out

    def skip(self, frame_time: float) -> np.ndarray:
        """Coast over a frame that could not be read: predict its pose (constant velocity) so
        the next frame's initial guess stays one frame ahead. Returns the predicted pose."""
        kiss = self.kiss
        kiss.last_pose = kiss.last_pose @ kiss.last_delta
        if self._prev_ref_time is not None:
            self._prev_ref_time = frame_time + self._sweep_offset
        return kiss.last_pose.copy()

    def _reference(self, frame_time_pose: np.ndarray, sweep_pose: np.ndarray) -> np.ndarray:
        return frame_time_pose if self.pose_reference == "frame_time" else sweep_pose.copy()


def resolve_scan_correction(
    setting: str, dataset_choice: str | None, sequence, sensor: str | None
) -> str:
    """``scan_correction=auto`` -> ``kitti_hdl64`` for KITTI's own recordings, else ``none``.

    KITTI's own: the ``dataset=kitti`` config group, read with ``sensor=hdl64`` (``sensor`` is
    the sensor group's name, None without one) and not dlc's simulator output (its
    ``meta.yaml`` says ``generator: dlc.sim``; simulated HDL-64 scans do not have the
    calibration defect the correction undoes). Another sensor's recording in KITTI layout gets
    ``none``: the fix tilts every ray by 0.205 deg (a real Livox Avia recording: ATE 3.39 m with
    it, 1.54 m without).
    """
    if setting != "auto":
        if setting not in SCAN_CORRECTIONS:
            raise ConfigError(
                f"scan_correction={setting!r}: choose auto or one of {SCAN_CORRECTIONS}"
            )
        return setting
    meta = getattr(sequence, "meta", None) or {}
    kitti_hdl64 = dataset_choice == "kitti" and sensor == "hdl64"
    return "kitti_hdl64" if kitti_hdl64 and meta.get("generator") != "dlc.sim" else "none"
