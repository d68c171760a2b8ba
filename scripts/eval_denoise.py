"""Denoising quality of D-Net and the classical filters on local maps of test sequences.

    python scripts/eval_denoise.py dataset=synthetic denoisers=[dnet,sor,ror,dror,none]
    python scripts/eval_denoise.py dnet_checkpoint=outputs/train/denoise/X/best.ckpt

``denoisers=[...]`` lists options of ``configs/denoiser``; metrics and outputs are those of
:mod:`dlc.eval.denoising`.
"""

from __future__ import annotations

from dlc.cli import script_main
from dlc.eval.denoising import evaluate
from dlc.eval.script_config import reject_group_lists

if __name__ == "__main__":
    script_main("eval_denoise", evaluate, check_argv=reject_group_lists)
