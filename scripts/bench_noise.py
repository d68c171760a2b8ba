"""The noisy-scene benchmark: loop closing in falling snow / rain and glass-dense scenes, LC-Net
against Scan Context on raw and denoised keyframes, and the full pipeline with D-Net against the
classical filters.

    python scripts/make_synthetic.py suite=noise_test     # test sequences 110-117
    python scripts/bench_noise.py [slam=false] [run=all] [out_dir=DIR]

See :mod:`dlc.eval.noise_benchmark` and ``configs/bench_noise.yaml``.
"""

from __future__ import annotations

from dlc.cli import deferred, script_main

if __name__ == "__main__":
    script_main("bench_noise", deferred("dlc.eval.noise_benchmark:run"))
