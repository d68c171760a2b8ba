"""Run a baseline (bare KISS-ICP or KISS-SLAM) on a dataset; same run directory as run_slam.

    python scripts/run_baseline.py method=kiss_slam dataset=kitti dataset.root=ROOT \
        dataset.sequence=00 out_dir=DIR
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from dlc.errors import DlcError
from dlc.slam.baselines import run_baseline
from dlc.slam.odometry import resolve_scan_correction
from dlc.slam.outputs import print_summary


@hydra.main(config_path="../configs", config_name="run_baseline", version_base="1.3")
def main(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    out_dir = Path(hydra_cfg.runtime.output_dir)
    dataset_choice = hydra_cfg.runtime.choices.get("dataset")
    try:
        sequence = instantiate(cfg.dataset)
        correction = resolve_scan_correction(cfg.scan_correction, dataset_choice, sequence)
        method_cfg = OmegaConf.to_container(cfg.method, resolve=True)
        name = method_cfg.pop("name")
        metrics = run_baseline(
            name,
            sequence,
            out_dir,
            OmegaConf.to_container(cfg.odometry, resolve=True),
            method_cfg,
            scan_correction=correction,
            progress=cfg.progress,
            plots=cfg.plots,
        )
    except DlcError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(1)
    print_summary(metrics, title=f"run_baseline {name}: {out_dir}")


if __name__ == "__main__":
    main()
