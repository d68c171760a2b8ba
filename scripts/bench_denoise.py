"""Benchmark D-Net inference against the classical filters on one 20 k-point local map.

    python scripts/bench_denoise.py [checkpoint=checkpoints/denoise_net.pt] [points=20000]

See :mod:`dlc.eval.denoise_benchmark` and ``configs/bench_denoise.yaml``.
"""

from __future__ import annotations

import os

import hydra
from omegaconf import DictConfig

from dlc.config_path import config_dir


@hydra.main(config_path=str(config_dir()), config_name="bench_denoise", version_base="1.3")
def main(cfg: DictConfig) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", str(cfg.threads))  # before numpy / torch load
    from dlc.eval.denoise_benchmark import run

    run(cfg)


if __name__ == "__main__":
    main()
