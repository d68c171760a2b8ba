"""Score any estimated trajectory file against any ground-truth file (KITTI devkit, ATE, RPE).

    python scripts/eval_odometry.py est=RUN/poses_kitti.txt gt=ROOT/poses/00.txt

See :mod:`dlc.eval.trajectory_files` and ``configs/eval_odometry.yaml``.
"""

from __future__ import annotations

from dlc.cli import script_main
from dlc.eval.trajectory_files import evaluate

if __name__ == "__main__":
    script_main("eval_odometry", evaluate)
