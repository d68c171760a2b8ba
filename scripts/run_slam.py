"""Run the SLAM pipeline on one sequence and write its run directory.

    python scripts/run_slam.py dataset=kitti dataset.root=ROOT dataset.sequence=00 \
        pipeline=odometry out_dir=DIR

Writes poses_kitti.txt (frame convention of the dataset's ground truth), poses_tum.txt,
keyframes.txt, timing.csv, metrics.json, trajectory.png (see dlc.slam.outputs); the job is
dlc.eval.run.run_slam.
"""

from __future__ import annotations

from dlc.cli import choice, script_main
from dlc.eval.run import check_out_dir, run_slam

if __name__ == "__main__":
    script_main("run_slam", lambda cfg: run_slam(cfg, choice("dataset")), check_cfg=check_out_dir)
