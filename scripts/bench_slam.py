"""Cost of the full system over bare odometry: ``pipeline=odometry`` vs ``pipeline=full``.

    python scripts/bench_slam.py dataset.sequence=00 frames=300 threads=2

Both run in this process on the same first ``frames`` frames, ``repeats`` rounds each (the
fastest round counts). Reported per pipeline: the median per-scan time of the scan path
(``timing.csv``: what delays the next scan), wall time per frame including the keyframe worker
(denoise, loop detection, verification, back end run in a background thread), the rate (Hz),
the keyframe worker's median ms per keyframe, its latency (hand-over to done, queueing
included) and the fraction of keyframes it denoised. ``realtime=true`` plays the frames back
at the sensor rate (a live sensor; the worker uses the idle time between scans) and
``max_backlog`` is the worker's budget (skip denoising while more keyframes wait; null: never).
The ratio full / odometry is the headline
(the paper's full system costs 1.73x its LIO-SAM front end; target <= 1.3x at >= 10 Hz).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import hydra
import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.table import Table

from dlc.io.frame import FirstFrames, Sequence
from dlc.slam.pipeline import build_pipeline


def read_column(path: Path, column: str) -> np.ndarray:
    if not path.is_file():
        return np.zeros(0)
    with open(path, newline="") as f:
        return np.array([float(r[column]) for r in csv.DictReader(f) if r[column] != ""])


def measure(cfg: DictConfig, sequence: Sequence, pipeline_name: str, out_dir: Path) -> dict:
    run_cfg = OmegaConf.merge(cfg, {"out_dir": str(out_dir)})
    if pipeline_name == "odometry":
        run_cfg.pipeline = OmegaConf.load(
            Path(__file__).parents[1] / "configs/pipeline/odometry.yaml"
        )
    pipeline = build_pipeline(run_cfg, sequence, HydraConfig.get().runtime.choices.get("dataset"))
    t0 = time.perf_counter()
    metrics = pipeline.run(
        sequence, out_dir, progress=False, plots=False, realtime=bool(cfg.realtime)
    )
    wall = time.perf_counter() - t0
    timing = out_dir / "keyframe_timing.csv"
    keyframe_ms = read_column(timing, "total")
    latency = read_column(timing, "latency_ms")
    denoised = read_column(timing, "denoised")
    return {
        "pipeline": pipeline_name,
        "scan_path_ms": float(np.median(read_column(out_dir / "timing.csv", "total"))),
        "wall_ms_per_frame": 1e3 * wall / len(sequence),
        "hz": len(sequence) / wall,
        "keyframe_worker_ms": float(np.median(keyframe_ms)) if len(keyframe_ms) else None,
        "keyframe_latency_ms_median": float(np.median(latency)) if len(latency) else None,
        "keyframe_latency_ms_max": float(np.max(latency)) if len(latency) else None,
        "denoised_fraction": float(np.mean(denoised)) if len(denoised) else None,
        "keyframes": metrics.get("keyframes"),
        "ate_rmse_m": metrics.get("ate_rmse_m"),
    }


@hydra.main(config_path="../configs", config_name="bench_slam", version_base="1.3")
def main(cfg: DictConfig) -> None:
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    torch.set_num_threads(int(cfg.threads))
    cfg.odometry.max_num_threads = int(cfg.threads)
    OmegaConf.update(cfg, "pipeline.stages.0.max_backlog", cfg.max_backlog)
    sequence = FirstFrames(instantiate(cfg.dataset), cfg.frames)
    best: dict[str, dict] = {}
    for round_ in range(int(cfg.repeats)):
        for name in ("odometry", "full"):
            result = measure(cfg, sequence, name, out_dir / f"{name}_{round_}")
            if name not in best or result["wall_ms_per_frame"] < best[name]["wall_ms_per_frame"]:
                best[name] = result
    odo, full = best["odometry"], best["full"]
    ratios = {
        "scan_path_ratio": full["scan_path_ms"] / odo["scan_path_ms"],
        "wall_ratio": full["wall_ms_per_frame"] / odo["wall_ms_per_frame"],
    }
    table = Table(
        title=f"bench_slam: {sequence.name}, {len(sequence)} frames, "
        f"{cfg.threads} threads, denoiser / loop from the config"
    )
    for col in (
        "pipeline",
        "scan path ms (median)",
        "wall ms/frame",
        "Hz",
        "keyframe ms",
        "keyframe latency ms (median / max)",
        "denoised",
        "keyframes",
        "ATE [m]",
    ):
        table.add_column(col, justify="right")

    def cell(value, fmt: str = ".1f") -> str:
        return "-" if value is None else format(value, fmt)

    for r in (odo, full):
        table.add_row(
            r["pipeline"],
            cell(r["scan_path_ms"]),
            cell(r["wall_ms_per_frame"]),
            cell(r["hz"]),
            cell(r["keyframe_worker_ms"]),
            f"{cell(r['keyframe_latency_ms_median'], '.0f')} / "
            f"{cell(r['keyframe_latency_ms_max'], '.0f')}",
            cell(r["denoised_fraction"], ".0%"),
            str(r["keyframes"]),
            cell(r["ate_rmse_m"], ".3f"),
        )
    Console().print(table)
    Console().print(
        f"full / odometry: scan path {ratios['scan_path_ratio']:.2f}x, "
        f"wall {ratios['wall_ratio']:.2f}x (target <= 1.3x at >= 10 Hz)"
    )
    (out_dir / "bench_slam.json").write_text(json.dumps({**best, **ratios}, indent=1))


if __name__ == "__main__":
    main()
