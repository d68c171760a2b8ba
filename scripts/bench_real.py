"""The real-data checks of the denoisers: D-Net (one or more checkpoints) and SOR / ROR / DROR
on real KITTI local maps and a real labelled snow scan (WADS), with pass / fail per target.

    python scripts/bench_real.py
    python scripts/bench_real.py "checkpoints=[checkpoints/denoise_net.pt,outputs/dn/X/best.ckpt]"
    python scripts/bench_real.py shared=/path/to/data

See :mod:`dlc.eval.real_checks` and ``configs/bench_real.yaml``.
"""

from __future__ import annotations

from dlc.cli import deferred, script_main

if __name__ == "__main__":
    script_main("bench_real", deferred("dlc.eval.real_checks:run"))
