"""GPS and IMU measurements tied to keyframes (the back end's sensor factors).

:meth:`SensorFactors.collect` runs on the per-scan path when a keyframe is taken (it reads the
odometry poses of the frames since the previous keyframe) and returns a :class:`SensorData`
that travels with the keyframe to the back end; :func:`add_gps_factors` turns its GPS samples
into factors once the keyframe is in the graph.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dlc.errors import ConfigError
from dlc.geometry.se3 import inverse
from dlc.io.frame import Sequence
from dlc.keyframes import Keyframe
from dlc.slam.backend import Backend, ImuConfig, ImuSegment


@dataclass
class SensorData:
    """The sensor measurements of one keyframe.

    Attributes:
        gps: ``(position_m (3,), offset_m (3,))`` per GPS sample: the world-frame position of
            the sample's frame and that frame's odometry offset from the keyframe (in the
            keyframe's LiDAR frame).
        imu: the IMU samples since the previous keyframe (None without ``backend.imu``).
        gravity_up: the world "up" measured at the start (first keyframe with
            ``gravity_from_start`` only), for :meth:`Backend.set_gravity`.
    """

    gps: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    imu: ImuSegment | None = None
    gravity_up: np.ndarray | None = None


class SensorFactors:
    """Ties the sequence's ``gps.txt`` / ``imu.txt`` samples to keyframes.

    Args:
        gps: tie each GPS sample (``t x y z``, metres, the LiDAR origin in the poses' world
            frame) to the frame nearest in time, within ``gps_max_dt_s`` seconds.
        gps_max_dt_s: largest time gap between a GPS sample and its frame (seconds).
        imu: the back end's IMU settings (None: no IMU segments).
    """

    def __init__(self, gps: bool, gps_max_dt_s: float, imu: ImuConfig | None):
        self.use_gps = bool(gps)
        self.gps_max_dt_s = float(gps_max_dt_s)
        self.imu = imu
        self._gps_next = 0  # first gps.txt row not yet tied to a keyframe
        self._last: Keyframe | None = None

    def collect(self, seq: Sequence, poses: list[np.ndarray | None], kf: Keyframe) -> SensorData:
        """Measurements of the new keyframe ``kf``; ``poses``: world_T_lidar per frame so far."""
        out = SensorData()
        if self.use_gps:
            out.gps = self._gps(seq, poses, kf)
        if self.imu is not None:
            self._imu(seq, kf, out)
        self._last = kf
        return out

    def _gps(self, seq: Sequence, poses: list, kf: Keyframe) -> list:
        if seq.gps is None:
            raise ConfigError(f"pipeline gps=true, but {seq.path} has no gps.txt")
        samples = []
        while self._gps_next < len(seq.gps):
            t, *xyz = seq.gps[self._gps_next]
            j = int(np.argmin(np.abs(seq.times - t)))
            if j > kf.frame_index:
                break  # belongs to a later keyframe
            self._gps_next += 1
            if abs(seq.times[j] - t) <= self.gps_max_dt_s and poses[j] is not None:
                offset = (inverse(kf.pose) @ poses[j])[:3, 3]
                samples.append((np.array(xyz), offset))
        return samples

    def _imu(self, seq: Sequence, kf: Keyframe, out: SensorData) -> None:
        if seq.imu is None or not len(seq.imu):
            raise ConfigError(f"backend.imu is set, but {seq.path} has no imu.txt")
        prev = self._last
        if prev is None:
            if self.imu.gravity_from_start:
                start = seq.imu[seq.imu[:, 0] <= seq.imu[0, 0] + 0.5, 4:7].mean(axis=0)
                out.gravity_up = kf.pose[:3, :3] @ start
            out.imu = ImuSegment(None, kf.time, kf.time, np.zeros(3))
            return
        t0, t1 = prev.time, kf.time
        lo, hi = np.searchsorted(seq.imu[:, 0], [t0, t1])
        rows = seq.imu[max(lo - 1, 0) : hi + 1]
        velocity = (kf.pose[:3, 3] - prev.pose[:3, 3]) / max(t1 - t0, 1e-3)
        out.imu = ImuSegment(rows if len(rows) else None, t0, t1, velocity)


def add_gps_factors(backend: Backend, key: int, data: SensorData) -> None:
    """GPS factors of keyframe ``key`` (already in the graph): each sample is its frame's
    position, i.e. the keyframe's plus the rotated odometry offset."""
    for position, offset in data.gps:
        backend.add_gps(key, position - backend.pose(key)[:3, :3] @ offset)
