"""Benchmark D-Net inference against the classical filters on one 20 k-point local map.

    python scripts/bench_denoise.py [checkpoint=checkpoints/denoise_net.pt] [points=20000]

See :mod:`dlc.eval.denoise_benchmark` and ``configs/bench_denoise.yaml``.
"""

from __future__ import annotations

from dlc.cli import deferred, script_main

if __name__ == "__main__":
    script_main("bench_denoise", deferred("dlc.eval.denoise_benchmark:run"))
