"""Loop-closure success / failure counts of a SLAM run (the paper's Table II).

A query keyframe is a ground-truth *revisit* when an earlier keyframe lies within
``max_distance`` metres (ground-truth positions) and more than ``min_time_gap`` seconds
before it. A revisit is a **success** when the run accepted a loop from it to a keyframe
within ``tolerance_m`` of it (ground truth), a **failure** otherwise. Accepted loops whose
two keyframes are farther apart than ``tolerance_m`` are **false** loops, counted apart.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from dlc.errors import DataError
from dlc.eval.loop_ground_truth import distance_ground_truth


def read_keyframes(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``keyframes.txt`` of a run: keyframe ids and their frame indices (``int64``)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "keyframes file does not exist (is this a run directory?)")
    rows = [ln.split() for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    ids = np.array([int(r[0]) for r in rows], dtype=np.int64)
    frames = np.array([int(r[1]) for r in rows], dtype=np.int64)
    return ids, frames


def read_loops(path: str | Path) -> list[dict]:
    """Rows of a run's ``loops.csv`` (empty list when the run had no loop stage)."""
    path = Path(path)
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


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
        if not int(row["accepted"]):
            continue
        accepted += 1
        q_frame, c_frame = int(row["query_frame"]), int(row["candidate_frame"])
        distance = float(np.linalg.norm(positions[q_frame] - positions[c_frame]))
        if distance > tolerance_m:
            false_loops += 1
        else:
            linked[index_of.get(int(row["query"]), -1)] = True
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
