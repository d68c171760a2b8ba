"""SLAM harness: KISS-ICP odometry, keyframes with local maps, the staged pipeline, outputs."""

from dlc.keyframes import Keyframe, KeyframeBuilder
from dlc.slam.odometry import KissOdometry, OdometryResult, correct_scan
from dlc.slam.pipeline import Pipeline, RunState, Stage

__all__ = [
    "Keyframe",
    "KeyframeBuilder",
    "KissOdometry",
    "OdometryResult",
    "Pipeline",
    "RunState",
    "Stage",
    "correct_scan",
]
