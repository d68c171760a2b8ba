"""Choose loop-verification thresholds (fitness, structure fitness) on validation runs.

    python scripts/calibrate_verification.py runs=[outputs/calib/19] \
        dataset.root=datasets/synthetic_loop

Reads ``loops.csv`` of ``pipeline=full`` runs made with permissive verification, labels every
verified candidate true / false by the ground-truth distance of its keyframes, and grid-searches
the pair of thresholds that accepts the most true candidates with at most ``max_false`` false
ones. Prints the distributions and the choice; writes ``calibration.json``. The job is
dlc.eval.slam_loops.calibrate_verification.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.errors import DlcError
from dlc.eval.slam_loops import calibrate_verification


@hydra.main(config_path=str(config_dir()), config_name="calibrate_verification", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        calibrate_verification(cfg)
    except (DlcError, FileNotFoundError) as err:
        sys.exit(f"error: {err}")


if __name__ == "__main__":
    main()
