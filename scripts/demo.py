"""``make demo``: the main job on the embedded synthetic default, end to end (generate the demo
suite, Tables I-IV, the denoising evaluation); see :mod:`dlc.eval.demo`."""

from __future__ import annotations

from pathlib import Path

import hydra
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.eval.demo import run


@hydra.main(config_path=str(config_dir()), config_name="demo", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg, scripts=Path(__file__).resolve().parent)


if __name__ == "__main__":
    main()
