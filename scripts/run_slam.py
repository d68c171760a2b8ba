"""Run the SLAM pipeline on one sequence and write its run directory.

    python scripts/run_slam.py dataset=kitti dataset.root=ROOT dataset.sequence=00 \
        pipeline=odometry out_dir=DIR

Writes poses_kitti.txt (frame convention of the dataset's ground truth), poses_tum.txt,
keyframes.txt, timing.csv, metrics.json, trajectory.png (see dlc.slam.outputs); the job is
dlc.eval.run.run_slam.
"""

from __future__ import annotations

import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.errors import DlcError
from dlc.eval.run import run_slam


@hydra.main(config_path=str(config_dir()), config_name="run_slam", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        run_slam(cfg, HydraConfig.get().runtime.choices.get("dataset"))
    except DlcError as err:
        sys.exit(f"error: {err}")


if __name__ == "__main__":
    main()
