"""The frame type every dataloader returns, and the sequence interface."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dlc.errors import ConfigError
from dlc.io.validation import NONFINITE, check_choice


@dataclass
class Frame:
    """One LiDAR scan.

    Attributes:
        index: frame number inside its sequence.
        time: scan time in seconds since the start of the sequence.
        points: ``float32 (N, 4)`` x, y, z (metres, sensor frame), intensity.
        timestamps: ``float64 (N,)`` per-point time in seconds relative to ``time``, or None.
        labels: ``uint32 (N,)`` SemanticKITTI-style labels (noise class in the lower
            16 bits), or None.
        clean: ``float32 (M, 4)`` noise-free returns (simulator only), or None.
    """

    index: int
    time: float
    points: np.ndarray
    timestamps: np.ndarray | None = None
    labels: np.ndarray | None = None
    clean: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.points)


class Sequence:
    """Interface of a LiDAR sequence: ``len()``, ``seq[i] -> Frame``, ``poses``, ``imu``.

    Subclasses set ``name``, ``times`` (``float64 (T,)`` seconds), ``poses``
    (``float64 (T, 4, 4)`` world_T_lidar or None), ``imu`` (``(M, 7)`` t, gyro xyz rad/s,
    accel xyz m/s², or None), ``gps`` (``(M, 4)`` t, x y z metres in the poses' world frame, or
    None) and ``path``, and implement :meth:`load_frame`. ``skip_bad_frames`` lets a run skip
    unreadable frames, up to the fraction ``max_bad_frames`` of them (``dataset.*``).
    """

    name: str = ""
    path: Path
    times: np.ndarray
    poses: np.ndarray | None = None
    imu: np.ndarray | None = None
    gps: np.ndarray | None = None
    meta: dict
    skip_bad_frames: bool = False
    max_bad_frames: float = 0.05

    def __len__(self) -> int:
        return len(self.times)

    def load_frame(self, index: int) -> Frame:  # pragma: no cover - interface
        raise NotImplementedError

    def __getitem__(self, index: int) -> Frame:
        n = len(self)
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError(f"frame {index} out of range for {self.name!r} with {n} frames")
        return self.load_frame(index)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def frame_path(self, index: int) -> Path:  # pragma: no cover - interface
        """Path of the file that holds frame ``index`` (for error messages)."""
        raise NotImplementedError

    def _take_reading(
        self,
        nonfinite: str = "raise",
        allow_empty: bool = False,
        skip_bad_frames: bool = False,
        max_bad_frames: float = 0.05,
    ) -> None:
        """Check (when the sequence is built, before the first frame) and keep how frames are
        read, the ``dataset.*`` settings every reader takes: ``nonfinite`` ``raise`` on rows
        with NaN/inf or ``drop`` them (a counted warning); ``allow_empty`` returns empty scans
        instead of raising; ``skip_bad_frames`` lets the run skip unreadable frames (their
        poses interpolated) instead of stopping, up to the fraction
        ``max_bad_frames`` of them."""
        check_choice("dataset.nonfinite", nonfinite, NONFINITE)
        for setting, value in (("allow_empty", allow_empty), ("skip_bad_frames", skip_bad_frames)):
            if not isinstance(value, bool):
                raise ConfigError(f"dataset.{setting}={value!r}: use true or false")
        self.nonfinite, self.allow_empty = nonfinite, allow_empty
        self.skip_bad_frames = skip_bad_frames
        self.max_bad_frames = check_max_bad_frames(max_bad_frames)


class FirstFrames(Sequence):
    """The first ``n`` frames of ``sequence`` (same frames, poses, calibration, metadata);
    ``n=None`` keeps all. Benchmarks use it to time a prefix of a long sequence."""

    def __init__(self, sequence: Sequence, n: int | None):
        self.inner = sequence
        n = len(sequence) if n is None else min(int(n), len(sequence))
        self.name, self.path, self.meta = sequence.name, sequence.path, sequence.meta
        self.times = sequence.times[:n]
        self.poses = None if sequence.poses is None else sequence.poses[:n]
        self.imu, self.skip_bad_frames = sequence.imu, sequence.skip_bad_frames
        self.max_bad_frames = sequence.max_bad_frames
        self.gps = sequence.gps
        if hasattr(sequence, "tr"):
            self.tr = sequence.tr

    def load_frame(self, index: int) -> Frame:
        return self.inner.load_frame(index)

    def frame_path(self, index: int) -> Path:
        return self.inner.frame_path(index)


def check_max_bad_frames(value: float) -> float:
    """``dataset.max_bad_frames``: a fraction of the frames in ``[0, 1]``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
        raise ConfigError(
            f"dataset.max_bad_frames={value!r}: use a fraction of the frames from 0 to 1"
            " (0.05: up to 5 % unreadable frames are skipped)"
        )
    return float(value)
