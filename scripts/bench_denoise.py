"""Benchmark D-Net inference against the classical filters on one 20 k-point local map.

    python scripts/bench_denoise.py [checkpoint=checkpoints/denoise_net.pt] [points=20000]

See :mod:`dlc.eval.denoise_benchmark` and ``configs/bench_denoise.yaml``.
"""

from __future__ import annotations

import os

from omegaconf import DictConfig

from dlc.cli import script_main


def main(cfg: DictConfig) -> None:
    """Set the thread pools, then run the benchmark."""
    os.environ.setdefault("OMP_NUM_THREADS", str(cfg.threads))  # before numpy / torch load
    from dlc.eval.denoise_benchmark import run

    run(cfg)


if __name__ == "__main__":
    script_main("bench_denoise", main)
