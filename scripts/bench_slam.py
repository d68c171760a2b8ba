"""Cost of the full system over bare odometry: ``pipeline=odometry`` vs ``pipeline=full``.

    python scripts/bench_slam.py dataset.sequence=00 frames=300 threads=2

Both run in this process on the same first ``frames`` frames, ``repeats`` rounds each (the
fastest round counts). ``realtime=true`` plays the frames back at the sensor rate (a live
sensor; the keyframe worker uses the idle time between scans) and ``max_backlog`` is the
worker's budget (skip denoising while more keyframes wait; null: never). Prints the table and
the ratio full / odometry; the job is dlc.eval.bench_slam.bench_slam.
"""

from __future__ import annotations

from dlc.cli import choice, script_main
from dlc.eval.bench_slam import bench_slam

if __name__ == "__main__":
    script_main("bench_slam", lambda cfg: bench_slam(cfg, choice("dataset")))
