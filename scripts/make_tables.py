"""The paper's Tables I-IV on the synthetic suite, from runs it starts or finds.

    python scripts/make_tables.py                       # run missing configurations, print
    python scripts/make_tables.py run=none format=latex # only read finished runs
    python scripts/make_tables.py sequences=[80,81,82] runs_dir=outputs/demo/tables

See :mod:`dlc.eval.paper_tables` and ``configs/make_tables.yaml``.
"""

from __future__ import annotations

from pathlib import Path

import hydra
from omegaconf import DictConfig

from dlc.config_path import config_dir
from dlc.eval.paper_tables import make_tables
from dlc.eval.script_config import exit_on_error


@hydra.main(config_path=str(config_dir()), config_name="make_tables", version_base="1.3")
def main(cfg: DictConfig) -> None:
    with exit_on_error():
        make_tables(cfg, scripts=Path(__file__).resolve().parent)


if __name__ == "__main__":
    main()
