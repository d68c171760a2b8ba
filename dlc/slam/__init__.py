"""SLAM: front ends (KISS-ICP harness, baselines), the one run loop, the keyframe stage
(denoise, loop closing, back end) and the run-folder writers."""

from dlc.keyframes import Keyframe, KeyframeBuilder
from dlc.slam.frontend import FinalTrajectory, FrontEnd, OdometryResult
from dlc.slam.odometry import KissOdometry, correct_scan
from dlc.slam.run_loop import Pipeline, RunLoop, RunResult
from dlc.slam.stage import RunState, Stage

__all__ = [
    "FinalTrajectory",
    "FrontEnd",
    "Keyframe",
    "KeyframeBuilder",
    "KissOdometry",
    "OdometryResult",
    "Pipeline",
    "RunLoop",
    "RunResult",
    "RunState",
    "Stage",
    "correct_scan",
]
