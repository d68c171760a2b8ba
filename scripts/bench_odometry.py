"""Harness overhead: bare ``KissICP.register_frame`` vs ``pipeline=odometry``, one process.

    python scripts/bench_odometry.py dataset=kitti dataset.root=ROOT frames=100 threads=1

Both loops read every frame from the same dataset object and apply the same scan correction;
the harness additionally runs keyframes, per-stage timing and streams its output files. The
two are stepped alternately frame by frame (so load changes on a shared machine hit both),
over ``repeats`` rounds; the fastest round of each counts. Prints ms/frame of each and the
ratio (target: harness <= 1.05 x bare).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.table import Table

from dlc.io.frame import FirstFrames, Sequence
from dlc.slam.baselines import kiss_settings
from dlc.slam.odometry import correct_scan, kiss_config, normalised_stamps
from dlc.slam.pipeline import build_pipeline


class BareLoop:
    """The bare loop body: read, correct, ``KissICP.register_frame``."""

    def __init__(self, sequence: Sequence, settings: dict, correction: str):
        from kiss_icp.kiss_icp import KissICP

        self.sequence = sequence
        self.kiss = KissICP(kiss_config(**settings))
        self.deskew = settings.get("deskew", True)
        self.correction = correction

    def step(self, i: int) -> None:
        frame = self.sequence[i]
        points = correct_scan(frame.points, self.correction)
        stamps, _ = normalised_stamps(frame.timestamps if self.deskew else None)
        self.kiss.register_frame(points[:, :3].astype(np.float64), stamps)


def interleaved_round(cfg, sequence, settings, correction, dataset_choice, out_dir):
    """Seconds of the bare loop and of the harness over the same frames, alternating per frame
    (which one goes first alternates too), so load changes on the machine hit both alike."""
    bare = BareLoop(sequence, settings, correction)
    run = build_pipeline(cfg, sequence, dataset_choice).start(
        sequence, out_dir, progress=False, plots=False
    )
    t_bare = t_harness = 0.0
    for i in range(len(sequence)):
        order = (bare.step, run.step) if i % 2 == 0 else (run.step, bare.step)
        for step in order:
            start = time.perf_counter()
            step(i)
            elapsed = time.perf_counter() - start
            if step == bare.step:
                t_bare += elapsed
            else:
                t_harness += elapsed
    start = time.perf_counter()
    run.finish()
    run.close()  # final pose files and metrics.json belong to the harness's cost
    t_harness += time.perf_counter() - start
    return t_bare, t_harness


def harness_only_ms(out_dir: Path, rounds: int) -> float:
    """Mean ms/frame of the stages only the harness runs (keyframes, write), from timing.csv."""
    values = []
    for r in range(rounds):
        with open(out_dir / f"round{r}" / "timing.csv") as f:
            rows = list(csv.DictReader(f))
        values += [float(row["keyframes"]) + float(row["write"]) for row in rows]
    return float(np.mean(values)) if values else float("nan")


@hydra.main(config_path="../configs", config_name="bench_odometry", version_base="1.3")
def main(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    out_dir = Path(hydra_cfg.runtime.output_dir)
    dataset_choice = hydra_cfg.runtime.choices.get("dataset")
    cfg.odometry.max_num_threads = int(cfg.threads)
    sequence = FirstFrames(instantiate(cfg.dataset), cfg.frames)
    n = len(sequence)
    settings = kiss_settings(OmegaConf.to_container(cfg.odometry, resolve=True), sequence)
    correction = build_pipeline(cfg, sequence, dataset_choice).scan_correction
    console = Console()
    console.print(
        f"bench_odometry: {n} frames of {sequence.path}, {cfg.threads} thread(s), "
        f"correction={correction}, {cfg.repeats} round(s) each"
    )
    for i in range(min(n, 3)):  # warm the page cache and imports
        sequence[i]
    bare, harness = [], []
    for r in range(int(cfg.repeats)):
        t_bare, t_harness = interleaved_round(
            cfg, sequence, settings, correction, dataset_choice, out_dir / f"round{r}"
        )
        bare.append(t_bare)
        harness.append(t_harness)
        console.print(
            f"round {r}: bare {t_bare / n * 1e3:.2f} ms/frame, "
            f"harness {t_harness / n * 1e3:.2f} ms/frame, ratio {t_harness / t_bare:.3f}"
        )
    bare_ms, harness_ms = min(bare) / n * 1e3, min(harness) / n * 1e3
    ratio = sum(harness) / sum(bare)  # all rounds together: steadier than the fastest alone
    extra_ms = harness_only_ms(out_dir, int(cfg.repeats))
    table = Table(title="KISS-ICP: bare vs harness (pipeline=odometry)")
    for col in ("loop", "ms/frame", "Hz"):
        table.add_column(col, justify="right")
    table.add_row("bare KissICP.register_frame", f"{bare_ms:.2f}", f"{1e3 / bare_ms:.1f}")
    table.add_row("harness pipeline=odometry", f"{harness_ms:.2f}", f"{1e3 / harness_ms:.1f}")
    table.add_row("ratio harness / bare (all rounds)", f"{ratio:.3f}", "")
    table.add_row("harness-only stages (keyframes + write)", f"{extra_ms:.2f}", "")
    console.print(table)
    verdict = "within" if ratio <= 1.05 else "ABOVE"
    console.print(f"harness overhead {100 * (ratio - 1):+.1f} % ({verdict} the 5 % target)")
    result = {
        "frames": n,
        "threads": int(cfg.threads),
        "bare_ms_per_frame": bare_ms,
        "harness_ms_per_frame": harness_ms,
        "ratio": ratio,
        "harness_only_stages_ms_per_frame": extra_ms,
        "bare_rounds_s": bare,
        "harness_rounds_s": harness,
    }
    (out_dir / "bench.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
