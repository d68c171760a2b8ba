"""What a run knows so far (:class:`RunState`) and the hooks of a stage after odometry."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dlc.io.frame import Sequence
from dlc.keyframes import Keyframe
from dlc.slam.odometry import OdometryResult


@dataclass
class RunState:
    """What a run knows so far; stages read and extend it.

    Attributes:
        sequence: the input sequence.
        poses: world_T_lidar per frame at the frame time (None until known).
        keyframes: keyframes taken so far (with local maps when enabled).
        loops: loop closures ``(keyframe_id_a, keyframe_id_b, a_T_b (4, 4))`` found by stages.
        skipped: frames that could not be read (poses interpolated).
        degenerate: frames with too few points (poses predicted).
    """

    sequence: Sequence
    poses: list[np.ndarray | None] = field(default_factory=list)
    keyframes: list[Keyframe] = field(default_factory=list)
    loops: list[tuple] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    degenerate: list[int] = field(default_factory=list)


class Stage:
    """A pipeline stage after odometry (e.g. :class:`dlc.slam.keyframe_slam.KeyframeSlam`).

    Override the hooks you need; ``name`` is the stage's column in ``timing.csv``.
    """

    name = "stage"

    def start(self, state: RunState) -> None:
        """Called once before the first frame."""

    def on_frame(self, state: RunState, index: int, result: OdometryResult) -> None:
        """Called after each registered frame."""

    def on_keyframe(self, state: RunState, keyframe: Keyframe) -> None:
        """Called for each new keyframe (its local map is filled when local maps are on)."""

    def finish(self, state: RunState) -> None:
        """Called once after the last frame; a back end may overwrite ``state.poses``."""

    def close(self) -> None:
        """Called once when the run ends, finished or not (error, interrupt): stop threads and
        close files; must not raise for a run that stopped early."""
