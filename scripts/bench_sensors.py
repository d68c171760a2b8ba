"""The per-sensor loop-closure checks: LC-Net vs Scan Context on simulated VLP-16, Ouster and
Livox test sequences at per-sensor thresholds, and the full pipeline's accepted loops.

    python scripts/make_synthetic.py suite=sensors        # validation 35-39 (thresholds)
    python scripts/make_synthetic.py suite=sensors_test   # test 50-52
    python scripts/bench_sensors.py [lcnet_checkpoint=outputs/.../lc_net.pt] [slam=false]

See :mod:`dlc.eval.sensor_checks` and ``configs/bench_sensors.yaml``.
"""

from __future__ import annotations

from dlc.cli import deferred, script_main

if __name__ == "__main__":
    script_main("bench_sensors", deferred("dlc.eval.sensor_checks:run"))
