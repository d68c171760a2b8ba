"""Harness overhead: bare ``KissICP.register_frame`` vs ``pipeline=odometry``, one process.

    python scripts/bench_odometry.py dataset=kitti dataset.root=ROOT frames=100 threads=1

Both loops read every frame from the same dataset object and apply the same scan correction;
the harness additionally runs keyframes, per-stage timing and streams its output files.
Prints ms/frame of each and the ratio (target: harness <= 1.05 x bare); the job is
dlc.eval.bench_slam.bench_odometry.
"""

from __future__ import annotations

from dlc.cli import choice, script_main
from dlc.eval.bench_slam import bench_odometry

if __name__ == "__main__":
    script_main("bench_odometry", lambda cfg: bench_odometry(cfg, choice("dataset")))
