"""Generate synthetic noisy-LiDAR sequences in KITTI layout.

    python scripts/make_synthetic.py scene=urban sensor=hdl64 frames=120 seed=7 sequence=90 \
        root=datasets/synth90
    python scripts/make_synthetic.py suite=demo          # or suite=default / tiny / paper

Prints a table per sequence at the end (frames, points/frame, label fractions, path length,
revisits within 5 m and more than 30 s apart, split by direction).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.table import Table

from dlc.cli import script_main
from dlc.sim import generate_sequence, generate_suite


def summary_table(rows: list[dict], title: str) -> Table:
    """Rich table of :func:`generate_sequence` summaries."""
    table = Table(title=title)
    for col in (
        "seq",
        "scene",
        "sensor",
        "frames",
        "pts/frame",
        "clean",
        "ghost",
        "outlier",
        "mixed",
        "weather",
        "path (m)",
        "revisits same",
        "revisits opp.",
        "crossing",
        "time (s)",
    ):
        table.add_column(col, justify="right")
    for r in rows:
        lf, ev, fr = r["label_fractions"], r["revisit_events"], r["revisit_frames"]
        table.add_row(
            r["sequence"], r.get("scene", ""), r.get("sensor", ""), str(r["frames"]),
            f"{r['points_per_frame']:.0f}", *(f"{100 * lf.get(k, 0.0):.2f}%" for k in
                                             ("clean", "ghost", "outlier", "mixed", "weather")),
            f"{r['path_length_m']:.0f}", f"{ev['same']} ({fr['same']} fr)",
            f"{ev['opposite']} ({fr['opposite']} fr)", f"{ev['crossing']} ({fr['crossing']} fr)",
            "skipped" if r.get("skipped") else f"{r.get('seconds', 0):.1f}",
        )  # fmt: skip
    return table


def main(cfg: DictConfig) -> None:
    """Generate ``cfg.suite`` or one sequence into ``cfg.root``; print the summary table."""
    os.environ.setdefault("OMP_NUM_THREADS", str(cfg.threads))
    base = OmegaConf.to_container(cfg, resolve=True)
    t0 = time.perf_counter()
    root = Path(to_absolute_path(cfg.root))  # root= on the command line, else the suite's
    if cfg.get("suite"):
        suite = base.pop("suite")
        rows = generate_suite(suite, base, root, overwrite=cfg.overwrite, progress=cfg.progress,
                              threads=cfg.threads, only=cfg.only)  # fmt: skip
        title = f"suite={suite.get('name', '?')} -> {root}"
    else:
        rows = [generate_sequence(base, root, cfg.sequence, overwrite=cfg.overwrite,
                                  progress=cfg.progress, threads=cfg.threads)]  # fmt: skip
        title = f"sequence {rows[0]['sequence']} -> {root}"
    console = Console(width=200)
    console.print(summary_table(rows, title))
    console.print(
        "revisits: frames within 5 m of a frame more than 30 s older, as events (contiguous runs) "
        "and frames; same |dyaw| < 45 deg, opposite > 135 deg, crossing in between. Labels: "
        "fractions of all returned points.",
        highlight=False,
    )
    print(f"done in {time.perf_counter() - t0:.1f} s; root {root}")


if __name__ == "__main__":
    script_main("make_synthetic", main)
