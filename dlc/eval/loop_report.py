"""Outputs of the loop-closure evaluation: per-query detections (CSV), PR curves (PNG) and the
paper-shaped tables (Markdown)."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from dlc.eval.loop_metrics import Detections
from dlc.keyframes import Keyframe
from dlc.markdown import markdown_table


def write_detections(
    path: Path, det: Detections, keyframes: Sequence[Keyframe], correct: np.ndarray,
    has_loop: np.ndarray,
) -> None:  # fmt: skip
    """One row per query: keyframe, frame, top-1 candidate, score, yaw (radians), whether the
    candidate is a true loop, whether the query has one, query time (ms)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["query", "frame", "candidate", "score", "yaw_rad", "correct", "has_loop", "ms"])
        for i in range(len(det.cand)):
            w.writerow([i, keyframes[i].frame_index, int(det.cand[i]),
                        f"{det.score[i]:.6g}", f"{det.yaw[i]:.6f}", int(correct[i]),
                        int(has_loop[i]), f"{det.time_ms[i]:.3f}"])  # fmt: skip


def plot_pr(path: Path, curves: Mapping[str, Mapping], seq: str) -> None:
    """Precision over recall of every method on sequence ``seq``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    for label, c in curves.items():
        ax.plot(c["recall"], c["precision"], label=label)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_title(f"loop closure, sequence {seq}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _fmt(x: float | None) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3f}"


def loop_tables(results: Mapping[str, Mapping], sequences: Sequence[str]) -> str:
    """Two tables, rows = methods: precision and recall at the operating threshold per
    sequence (the paper's shape), then F1max and recall@1."""
    tables = []
    for a, b, key_a, key_b in (("Precision", "Recall", "precision", "recall"),
                               ("F1max", "R@1", "f1_max", "recall_at_1")):  # fmt: skip
        header = ["Method"] + [f"{a} {s}" for s in sequences] + [f"{b} {s}" for s in sequences]
        rows = [
            [method]
            + [_fmt(per_seq.get(s, {}).get(key_a)) for s in sequences]
            + [_fmt(per_seq.get(s, {}).get(key_b)) for s in sequences]
            for method, per_seq in results.items()
        ]
        tables.append(markdown_table(header, rows))
    return "\n".join(tables)
