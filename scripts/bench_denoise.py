"""D-Net variants side by side: points / s, FLOP / point, ms per real KITTI keyframe and F1,
beside SOR / ROR / DROR, with an accuracy-against-cost plot.

    python scripts/bench_denoise.py ['checkpoints=[checkpoints/denoise_net_lite.pt,...]']

See :mod:`dlc.eval.denoise_benchmark` and ``configs/bench_denoise.yaml``.
"""

from __future__ import annotations

from dlc.cli import deferred, script_main

if __name__ == "__main__":
    script_main("bench_denoise", deferred("dlc.eval.denoise_benchmark:run"))
