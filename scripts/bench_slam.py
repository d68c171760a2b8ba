"""Cost of the full system over bare odometry: ``pipeline=odometry`` vs ``pipeline=full``.

    python scripts/bench_slam.py dataset.sequence=00 frames=300 threads=2

Both run in this process on the same first ``frames`` frames, ``repeats`` rounds each (the
fastest round counts). ``realtime=true`` plays the frames back at the sensor rate (a live
sensor; the keyframe worker uses the idle time between scans) and ``max_backlog`` is the
worker's budget (skip denoising while more keyframes wait; null: never). Prints the table and
the ratio full / odometry; the job is dlc.eval.bench_slam.bench_slam.
"""

from __future__ import annotations

import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.errors import DlcError
from dlc.eval.bench_slam import bench_slam


@hydra.main(config_path=str(config_dir()), config_name="bench_slam", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        bench_slam(cfg, HydraConfig.get().runtime.choices.get("dataset"))
    except DlcError as err:
        sys.exit(f"error: {err}")


if __name__ == "__main__":
    main()
