"""Per-query time of the loop detectors against a large keyframe database, in one run.

    python scripts/bench_loop.py                     # 5000 keyframes, lcnet/scancontext/mapclosures
    python scripts/bench_loop.py db_sizes=[500,5000] loops=[lcnet,scancontext]

See :mod:`dlc.eval.loop_benchmark` and ``configs/bench_loop.yaml``.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.eval.loop_benchmark import run


@hydra.main(config_path=str(config_dir()), config_name="bench_loop", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
