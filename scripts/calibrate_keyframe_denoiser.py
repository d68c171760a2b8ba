"""Choose a D-Net checkpoint's single-scan operating point for the loop detector's keyframes.

    python scripts/make_synthetic.py suite=noise_val     # validation sequences 100-104
    python scripts/calibrate_keyframe_denoiser.py [checkpoint=PATH] [output=PATH]

Runs eval_loop_closure once per candidate threshold (the checkpoint's local-map threshold plus
each of ``offsets``) and writes the one with the best mean LC-Net F1max into the checkpoint's
``operating_points``. See :mod:`dlc.eval.keyframe_denoiser` and
``configs/calibrate_keyframe_denoiser.yaml``.
"""

from __future__ import annotations

from dlc.cli import deferred, script_main

if __name__ == "__main__":
    script_main("calibrate_keyframe_denoiser", deferred("dlc.eval.keyframe_denoiser:run"))
