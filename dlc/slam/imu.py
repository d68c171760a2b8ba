"""Gyroscope integration between scans (the rotation prior of the LiDAR-inertial odometry).

IMU samples are ``(M, 7)`` rows ``t wx wy wz ax ay az`` (seconds since the sequence start,
rad/s, m/s²) in the LiDAR frame (``imu.txt``; IMU frame == LiDAR frame).
"""

from __future__ import annotations

import numpy as np

from dlc.geometry.se3 import exp_so3


class GyroIntegrator:
    """Integrates the angular rate over time intervals; the rate is held piecewise constant
    from each sample to the next (zero-order hold), the first/last sample extends outward.

    Args:
        imu: ``(M, 7)`` samples, times non-decreasing.
        bias: ``(3,)`` gyro bias in rad/s subtracted from every sample.
    """

    def __init__(self, imu: np.ndarray, bias: np.ndarray | None = None):
        imu = np.asarray(imu, dtype=np.float64)
        if imu.ndim != 2 or imu.shape[1] != 7 or len(imu) == 0:
            raise ValueError(f"IMU samples must be a non-empty (M, 7) array, got {imu.shape}")
        self.t = imu[:, 0]
        self.gyro = imu[:, 1:4] - (np.zeros(3) if bias is None else np.asarray(bias))

    def covers(self, t0: float, t1: float) -> bool:
        """True when ``[t0, t1]`` lies within the recorded samples."""
        return bool(self.t[0] <= t0 and t1 <= self.t[-1])

    def rotation(self, t0: float, t1: float) -> np.ndarray:
        """``(3, 3)`` rotation ``R_{t0 t1}``: body at ``t1`` expressed in the body at ``t0``."""
        if t1 < t0:
            return self.rotation(t1, t0).T
        samples, dt = hold_intervals(np.c_[self.t, self.gyro], t0, t1)
        rot = np.eye(3)
        for step in exp_so3(samples[:, 1:4] * dt[:, None]):
            rot = rot @ step
        return rot


def hold_intervals(samples: np.ndarray, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples and their durations (s) inside ``[t0, t1]`` under a zero-order hold (sample k
    holds from its time to the next sample's; the first one extends back to ``t0``)."""
    t = samples[:, 0]
    k0 = max(int(np.searchsorted(t, t0, side="right")) - 1, 0)
    k1 = max(int(np.searchsorted(t, t1, side="left")), k0 + 1)
    starts = t[k0:k1].copy()
    starts[0] = t0
    ends = np.minimum(np.append(t[k0 + 1 : k1], t1), t1)
    return samples[k0:k1], np.clip(ends - starts, 0.0, None)
