"""Run a baseline (bare KISS-ICP or KISS-SLAM) on a dataset; same run directory as run_slam.

    python scripts/run_baseline.py method=kiss_slam dataset=kitti dataset.root=ROOT \
        dataset.sequence=00 out_dir=DIR

The job is dlc.eval.run.run_baseline (the same run loop and scoring as run_slam).
"""

from __future__ import annotations

from dlc.cli import choice, script_main
from dlc.eval.run import check_out_dir, run_baseline

if __name__ == "__main__":
    script_main(
        "run_baseline", lambda cfg: run_baseline(cfg, choice("dataset")), check_cfg=check_out_dir
    )
