"""Run a baseline (bare KISS-ICP or KISS-SLAM) on a dataset; same run directory as run_slam.

    python scripts/run_baseline.py method=kiss_slam dataset=kitti dataset.root=ROOT \
        dataset.sequence=00 out_dir=DIR

The job is dlc.eval.run.run_baseline (the same run loop and scoring as run_slam).
"""

from __future__ import annotations

import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.errors import DlcError
from dlc.eval.run import run_baseline


@hydra.main(config_path=str(config_dir()), config_name="run_baseline", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        run_baseline(cfg, HydraConfig.get().runtime.choices.get("dataset"))
    except DlcError as err:
        sys.exit(f"error: {err}")


if __name__ == "__main__":
    main()
