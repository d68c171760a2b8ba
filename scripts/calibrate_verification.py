"""Choose loop-verification thresholds (fitness, structure fitness) on validation runs.

    python scripts/calibrate_verification.py runs=[outputs/calib/19] \
        dataset.root=datasets/synthetic_loop

Reads ``loops.csv`` of ``pipeline=full`` runs made with permissive verification, labels every
verified candidate true / false by the ground-truth distance of its keyframes, and grid-searches
the pair of thresholds that accepts the most true candidates with at most ``max_false`` false
ones. Prints the distributions and the choice; writes ``calibration.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from rich.console import Console
from rich.table import Table

from dlc.errors import ConfigError, DlcError
from dlc.eval.slam_loops import read_loops
from dlc.io import KittiSequence


def candidates(run: Path, root: str) -> np.ndarray:
    """``(n, 4)`` gt distance, fitness, structure fitness, rmse of the verified candidates."""
    metrics = json.loads((run / "metrics.json").read_text())
    poses = KittiSequence(root, metrics["sequence"]).poses
    if poses is None:
        raise ConfigError(f"{run}: sequence {metrics['sequence']} has no ground truth")
    out = []
    for row in read_loops(run / "loops.csv"):
        fitness = float(row["fitness"])
        if not np.isfinite(fitness):
            continue  # rejected before registration (drift gate)
        q, c = int(row["query_frame"]), int(row["candidate_frame"])
        distance = float(np.linalg.norm(poses[q, :3, 3] - poses[c, :3, 3]))
        out.append((distance, fitness, float(row["structure_fitness"]), float(row["rmse_m"])))
    return np.asarray(out, dtype=float).reshape(-1, 4)


def choose(data: np.ndarray, true: np.ndarray, max_false: int) -> tuple[float, float, int, int]:
    """Thresholds (fitness, structure) with the most true accepts and <= max_false false."""
    best = (1.0, 1.0, 0, 0)
    for f in np.round(np.arange(0.3, 0.96, 0.01), 2):
        for s in np.round(np.arange(0.3, 0.99, 0.01), 2):
            accepted = (data[:, 1] >= f) & (data[:, 2] >= s)
            tp, fp = int((accepted & true).sum()), int((accepted & ~true).sum())
            if fp <= max_false and tp > best[2]:
                best = (float(f), float(s), tp, fp)
    return best


@hydra.main(config_path="../configs", config_name="calibrate_verification", version_base="1.3")
def main(cfg: DictConfig) -> None:
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        data = np.concatenate([candidates(Path(r), cfg.dataset.root) for r in cfg.runs])
    except (DlcError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(1)
    true = data[:, 0] <= cfg.true_distance_m
    if not true.any() or true.all():
        print("error: the runs need both true and false candidates", file=sys.stderr)
        sys.exit(1)
    table = Table(title=f"{len(data)} verified candidates ({int(true.sum())} true)")
    for col in ("value", "true p10", "true median", "false median", "false p90", "false max"):
        table.add_column(col, justify="right")
    for name, i in (("fitness", 1), ("structure", 2), ("rmse m", 3)):
        t, f = data[true, i], data[~true, i]
        table.add_row(
            name,
            *(
                f"{v:.3f}"
                for v in (
                    np.percentile(t, 10),
                    np.median(t),
                    np.median(f),
                    np.percentile(f, 90),
                    f.max(),
                )
            ),
        )
    Console().print(table)
    f, s, tp, fp = choose(data, true, int(cfg.max_false))
    Console().print(
        f"choice: verification.min_fitness={f} verification.min_structure_fitness={s}"
        f" -> {tp}/{int(true.sum())} true accepted, {fp} false"
    )
    (out_dir / "calibration.json").write_text(
        json.dumps(
            {
                "min_fitness": f,
                "min_structure_fitness": s,
                "true_accepted": tp,
                "true_total": int(true.sum()),
                "false_accepted": fp,
                "runs": list(cfg.runs),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
