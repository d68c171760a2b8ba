"""Score any estimated trajectory file against any ground-truth file (KITTI devkit, ATE, RPE).

    python scripts/eval_odometry.py est=RUN/poses_kitti.txt gt=ROOT/poses/00.txt

See :mod:`dlc.eval.trajectory_files` and ``configs/eval_odometry.yaml``.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.eval.script_config import exit_on_error
from dlc.eval.trajectory_files import evaluate


@hydra.main(config_path=str(config_dir()), config_name="eval_odometry", version_base="1.3")
def main(cfg: DictConfig) -> None:
    with exit_on_error():
        evaluate(cfg)


if __name__ == "__main__":
    main()
