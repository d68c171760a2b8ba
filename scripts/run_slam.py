"""Run the SLAM pipeline on one sequence and write its run directory.

    python scripts/run_slam.py dataset=kitti dataset.root=ROOT dataset.sequence=00 \
        pipeline=odometry out_dir=DIR

Writes poses_kitti.txt (frame convention of the dataset's ground truth), poses_tum.txt,
keyframes.txt, timing.csv, metrics.json, trajectory.png (see dlc.slam.outputs).
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig

from dlc.errors import DlcError
from dlc.slam.pipeline import build_pipeline, summarize


@hydra.main(config_path="../configs", config_name="run_slam", version_base="1.3")
def main(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    out_dir = Path(hydra_cfg.runtime.output_dir)
    dataset_choice = hydra_cfg.runtime.choices.get("dataset")
    try:
        sequence = instantiate(cfg.dataset)
        pipeline = build_pipeline(cfg, sequence, dataset_choice)
        info = {"method": f"dlc/{pipeline.name}", "dataset": dataset_choice}
        metrics = pipeline.run(sequence, out_dir, progress=cfg.progress, info=info, plots=cfg.plots)
    except DlcError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(1)
    summarize(metrics, title=f"run_slam: {out_dir}")


if __name__ == "__main__":
    main()
