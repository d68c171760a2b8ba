"""Harness overhead: bare ``KissICP.register_frame`` vs ``pipeline=odometry``, one process.

    python scripts/bench_odometry.py dataset=kitti dataset.root=ROOT frames=100 threads=1

Both loops read every frame from the same dataset object and apply the same scan correction;
the harness additionally runs keyframes, per-stage timing and streams its output files.
Prints ms/frame of each and the ratio (target: harness <= 1.05 x bare); the job is
dlc.eval.bench_slam.bench_odometry.
"""

from __future__ import annotations

import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.errors import DlcError
from dlc.eval.bench_slam import bench_odometry


@hydra.main(config_path=str(config_dir()), config_name="bench_odometry", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        bench_odometry(cfg, HydraConfig.get().runtime.choices.get("dataset"))
    except DlcError as err:
        sys.exit(f"error: {err}")


if __name__ == "__main__":
    main()
