"""Show a run folder in rerun: trajectory vs ground truth, loops, map, keyframe points.

    python scripts/view_run.py out_dir=RUN_DIR            # writes RUN_DIR/run.rrd
    python scripts/view_run.py out_dir=RUN_DIR live=true  # and opens a viewer (with a display)

See :mod:`dlc.eval.viewer` and ``configs/view_run.yaml``.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.eval.script_config import exit_on_error
from dlc.eval.viewer import view_run


@hydra.main(config_path=str(config_dir()), config_name="view_run", version_base="1.3")
def main(cfg: DictConfig) -> None:
    with exit_on_error():
        view_run(cfg)


if __name__ == "__main__":
    main()
