"""Denoising quality of D-Net and the classical filters on local maps of test sequences.

    python scripts/eval_denoise.py dataset=synthetic denoisers=[dnet,sor,ror,dror,none]
    python scripts/eval_denoise.py dnet_checkpoint=outputs/train/denoise/X/best.ckpt

``denoisers=[...]`` lists options of ``configs/denoiser``; metrics and outputs are those of
:mod:`dlc.eval.denoising`.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.eval.denoising import evaluate
from dlc.eval.script_config import reject_group_lists


@hydra.main(config_path=str(config_dir()), config_name="eval_denoise", version_base="1.3")
def main(cfg: DictConfig) -> None:
    evaluate(cfg)


if __name__ == "__main__":
    reject_group_lists(sys.argv[1:])
    main()
