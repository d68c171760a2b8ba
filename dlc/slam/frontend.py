"""The front-end protocol of the one run loop (:class:`dlc.slam.run_loop.RunLoop`).

A front end turns scans into poses. The run loop reads the frames, applies the scan
correction, skips unreadable frames, interpolates their poses, streams the outputs and hands
keyframes to later stages; the front end only registers. Implementations:
:class:`dlc.slam.odometry.KissOdometry` (the harness's KISS-ICP odometry),
:class:`dlc.slam.baselines.BareKissICP` (bare ``KissICP.register_frame``) and
:class:`dlc.slam.baselines.KissSlamFrontEnd` (the ``kiss-slam`` package).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from dlc.io.frame import Frame, Sequence


@dataclass
class OdometryResult:
    """Front-end output of one frame.

    Attributes:
        pose: ``(4, 4)`` world_T_lidar at the frame time (world = LiDAR frame of frame 0).
        sweep_pose: ``(4, 4)`` world_T_lidar at KISS-ICP's reference (end of sweep), the frame
            in which ``deskewed`` is expressed.
        deskewed: ``float64 (M, 3)`` motion-compensated points (range-cropped).
        keep: ``(N,)`` bool mask of the input points that ``deskewed`` holds, in order (None
            when not tracked or the correspondence was lost).
        degenerate: True when the scan had too few points and the pose was predicted.
    """

    pose: np.ndarray
    sweep_pose: np.ndarray
    deskewed: np.ndarray
    keep: np.ndarray | None
    degenerate: bool = False


@dataclass
class FinalTrajectory:
    """What a front end reports when the sequence ends.

    Attributes:
        poses: ``(R, 4, 4)`` final world_T_lidar at the frame times of the ``R`` registered
            frames, in order (e.g. after the front end's own pose-graph optimisation); None
            when the poses returned by ``register`` stand.
        loops: loop closures the front end made itself.
        replayed: the poses were replayed from an earlier registration
            (:mod:`dlc.slam.odometry_replay`): the run's times per frame leave its odometry out.
    """

    poses: np.ndarray | None = None
    loops: int = 0
    replayed: bool = False


class FrontEnd(Protocol):
    """Register frames one by one; report the final trajectory at the end."""

    #: the front end's column in ``timing.csv``
    name: str

    def start(self, sequence: Sequence, track_points: bool) -> None:
        """Called once before the first frame; ``track_points``: the run consumes per-point
        results (``OdometryResult.keep``, for keyframe local maps)."""

    def register(self, frame: Frame, points: np.ndarray) -> OdometryResult:
        """Register one frame (``points``: its scan after the run's scan correction)."""

    def skip(self, frame_time: float) -> np.ndarray | None:
        """A frame that could not be read: returns the predicted world_T_lidar (held until
        the run interpolates it), or None when the front end does not predict."""

    def finish(self) -> FinalTrajectory:
        """Called once after the last frame."""
