"""Loops of SLAM runs: success / failure counts (the paper's Table II) and the calibration of
the loop-verification thresholds, both read from run folders (``keyframes.txt``,
``loops.csv``; the schema is :mod:`dlc.slam.outputs`).

A query keyframe is a ground-truth *revisit* when an earlier keyframe lies within
``max_distance`` metres (ground-truth positions), more than ``min_time_gap`` seconds before it
and more than ``min_travelled_m`` (8 m, the detectors' default) back along the trajectory
(:func:`dlc.eval.loop_ground_truth.distance_ground_truth`). A revisit is a **success** when
the run accepted a loop from it to a keyframe within ``tolerance_m`` of it (ground truth), a
**failure** otherwise. Accepted loops whose
two keyframes are farther apart than ``tolerance_m`` are **false** loops, counted apart.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from omegaconf import DictConfig
from rich.console import Console
from rich.table import Table

from dlc.errors import ConfigError
from dlc.eval.loop_ground_truth import distance_ground_truth
from dlc.io import KittiSequence
from dlc.loop.range_image import recorded_sensor_name
from dlc.slam.outputs import read_keyframes, read_loops


def loop_closure_counts(
    run_dir: str | Path,
    gt_poses: np.ndarray,
    times: np.ndarray,
    max_distance: float = 4.0,
    min_time_gap: float = 30.0,
    tolerance_m: float = 4.0,
) -> dict:
    """Success / failure / false-loop counts of the run in ``run_dir``.

    ``gt_poses`` (``(T, 4, 4)`` world_T_lidar) and ``times`` (``(T,)`` s) are the sequence's
    ground truth per frame. Counts are also split by revisit direction (same / opposite).
    """
    run_dir = Path(run_dir)
    ids, frames = read_keyframes(run_dir / "keyframes.txt")
    gt = distance_ground_truth(ids, gt_poses[frames], times[frames], max_distance, min_time_gap)
    index_of = {int(k): i for i, k in enumerate(ids)}
    positions = gt_poses[:, :3, 3]
    linked: dict[int, bool] = {}
    false_loops = 0
    accepted = 0
    for row in read_loops(run_dir / "loops.csv"):
        if not row.accepted:
            continue
        accepted += 1
        distance = float(
            np.linalg.norm(positions[row.query_frame] - positions[row.candidate_frame])
        )
        if distance > tolerance_m:
            false_loops += 1
        else:
            linked[index_of.get(row.query, -1)] = True
    counts = {"revisits": 0, "success": 0, "failure": 0, "false": false_loops, "accepted": accepted}
    for direction in ("same", "opposite"):
        counts[f"success_{direction}"] = counts[f"failure_{direction}"] = 0
    for q in np.flatnonzero(gt.has_loop):
        ok = linked.get(int(q), False)
        direction = gt.direction(int(q))
        counts["revisits"] += 1
        counts["success" if ok else "failure"] += 1
        counts[f"{'success' if ok else 'failure'}_{direction}"] += 1
    return counts


# -- verification thresholds ------------------------------------------------------------------
def verified_candidates(run: Path, root: str | Path) -> np.ndarray:
    """``(n, 5)`` gt distance (m), fitness, structure fitness, rmse (m) and the registered
    distance between the keyframes (m) of the candidates the run in ``run`` registered (the
    sequence named in its ``metrics.json``, under ``root``)."""
    metrics = json.loads((run / "metrics.json").read_text())
    poses = KittiSequence(root, metrics["sequence"]).poses
    if poses is None:
        raise ConfigError(f"{run}: sequence {metrics['sequence']} has no ground truth")
    out = []
    for row in read_loops(run / "loops.csv"):
        if not np.isfinite(row.fitness):
            continue  # rejected before registration (drift gate)
        q, c = row.query_frame, row.candidate_frame
        distance = float(np.linalg.norm(poses[q, :3, 3] - poses[c, :3, 3]))
        apart = float(np.linalg.norm([row.tx_m, row.ty_m, row.tz_m]))
        out.append((distance, row.fitness, row.structure_fitness, row.rmse_m, apart))
    return np.asarray(out, dtype=float).reshape(-1, 5)


def choose_thresholds(data: np.ndarray, true: np.ndarray,
                      max_false: int) -> tuple[float, float, int, int]:  # fmt: skip
    """Thresholds (fitness, structure) with the most true accepts and <= max_false false,
    on a 0.01 grid; among equals the one farthest above the false candidates (the largest
    fitness + structure: the margin that unseen sequences need). Returns ``(fitness,
    structure, true accepted, false accepted)``."""
    best = (1.0, 1.0, 0, 0)
    for f in np.round(np.arange(0.3, 0.96, 0.01), 2):
        for s in np.round(np.arange(0.3, 0.99, 0.01), 2):
            accepted = (data[:, 1] >= f) & (data[:, 2] >= s)
            tp, fp = int((accepted & true).sum()), int((accepted & ~true).sum())
            if fp <= max_false and (tp > best[2] or (tp == best[2] > 0 and f + s > sum(best[:2]))):
                best = (float(f), float(s), tp, fp)
    return best


def run_sensor(run: Path, root: str | Path) -> str:
    """Name of the sensor of the sequence the run in ``run`` processed (its meta.yaml; ``""``
    when it records none)."""
    metrics = json.loads((run / "metrics.json").read_text())
    return recorded_sensor_name(KittiSequence(root, metrics["sequence"]))


def calibrate_verification(cfg: DictConfig) -> dict:
    """The ``calibrate_verification`` job: label every verified candidate of ``cfg.runs`` true
    (keyframes within ``cfg.true_distance_m``, ground truth) or false, print the
    distributions and the threshold choice, write ``calibration.json`` into ``cfg.out_dir``."""
    sensor = str((cfg.get("sensor") or {}).get("name") or "")
    if sensor:
        wrong = {str(r): run_sensor(Path(r), cfg.dataset.root) for r in cfg.runs}
        wrong = {r: s for r, s in wrong.items() if s and s != sensor}
        if wrong:
            raise ConfigError(f"sensor={sensor}, but runs {wrong} recorded other sensors")
    data = np.concatenate([verified_candidates(Path(r), cfg.dataset.root) for r in cfg.runs])
    if cfg.max_translation_m is not None:  # the verifier rejects these whatever the thresholds
        data = data[data[:, 4] <= cfg.max_translation_m]
    true = data[:, 0] <= cfg.true_distance_m
    if not true.any() or true.all():
        raise ConfigError(f"runs={list(cfg.runs)}: the runs need both true and false candidates")
    table = Table(title=f"{len(data)} verified candidates ({int(true.sum())} true)")
    for col in ("value", "true p10", "true median", "false median", "false p90", "false max"):
        table.add_column(col, justify="right")
    for name, i in (("fitness", 1), ("structure", 2), ("rmse m", 3)):
        t, f = data[true, i], data[~true, i]
        stats = (np.percentile(t, 10), np.median(t), np.median(f), np.percentile(f, 90), f.max())
        table.add_row(name, *(f"{v:.3f}" for v in stats))
    Console().print(table)
    f, s, tp, fp = choose_thresholds(data, true, int(cfg.max_false))
    v = cfg.verification
    default_ok = (data[:, 1] >= v.min_fitness) & (data[:, 2] >= v.min_structure_fitness)
    default_tp, default_fp = int((default_ok & true).sum()), int((default_ok & ~true).sum())
    Console().print(
        f"verification={v.method} as configured: min_fitness={v.min_fitness} "
        f"min_structure_fitness={v.min_structure_fitness} -> {default_tp}/{int(true.sum())} "
        f"true accepted, {default_fp} false"
    )
    Console().print(
        f"choice: verification.min_fitness={f} verification.min_structure_fitness={s}"
        f" -> {tp}/{int(true.sum())} true accepted, {fp} false"
    )
    tightens = f >= v.min_fitness and s >= v.min_structure_fitness and tp >= default_tp
    if sensor and tightens:
        Console().print(
            f"for configs/sensor/{sensor}.yaml (tighter than the configured thresholds, no true "
            f"candidate lost):\nverification:\n  {v.method}:\n    min_fitness: {f}\n"
            f"    min_structure_fitness: {s}"
        )
    elif sensor:
        Console().print(
            f"configs/sensor/{sensor}.yaml: keep the configured thresholds (the choice would "
            "loosen them; a sensor's thresholds only tighten the defaults)"
        )
    result = {
        "sensor": sensor or None,
        "method": str(v.method),
        "configured": {
            "min_fitness": float(v.min_fitness),
            "min_structure_fitness": float(v.min_structure_fitness),
            "true_accepted": default_tp,
            "false_accepted": default_fp,
        },  # fmt: skip
        "min_fitness": f,
        "min_structure_fitness": s,
        "tightens_configured": bool(tightens),
        "true_accepted": tp,
        "true_total": int(true.sum()),
        "false_accepted": fp,
        "runs": list(cfg.runs),
    }
    (Path(cfg.out_dir) / "calibration.json").write_text(json.dumps(result, indent=1))
    return result
