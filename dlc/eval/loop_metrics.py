"""KITTI-style loop-closure metrics from per-query detections.

For each query keyframe the detector's best candidate (among the keyframes old enough in time
and distance travelled, :mod:`dlc.loop.base`) and its score. At a score threshold ``t``: a
query is *predicted* a loop when it has a candidate with score >= t; a prediction is a true
positive when the candidate is one of the query's ground-truth loops, else a false positive.
precision = TP / (TP + FP) (1 when nothing is predicted), recall = TP / (number of queries
that have a ground-truth loop).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlc import pr
from dlc.eval.loop_ground_truth import LoopGroundTruth
from dlc.loop.overlap import wrap_angle


@dataclass
class Detections:
    """Per-query top-1 detections of one detector on one sequence (index = keyframe index).

    ``cand`` is the candidate's keyframe index (-1 when none), ``score`` its score (-inf when
    none), ``yaw`` the predicted yaw (radians), ``time_ms`` the query time.
    """

    cand: np.ndarray
    score: np.ndarray
    yaw: np.ndarray
    time_ms: np.ndarray
    #: per query its best candidates ``[(candidate index, score, yaw), ...]``, best first,
    #: where more than the top one was asked for (:func:`dlc.eval.loop_detection.run_detector`)
    ranked: list[list[tuple[int, float, float]]] | None = None


def judge(det: Detections, gt: LoopGroundTruth) -> tuple[np.ndarray, np.ndarray]:
    """``correct`` (the top-1 candidate is a true loop) and ``has_loop`` per query."""
    correct = np.array(
        [c >= 0 and gt.is_true(i, int(c)) for i, c in enumerate(det.cand)], dtype=bool
    )
    return correct, gt.has_loop


def pr_curve(score: np.ndarray, correct: np.ndarray, has_loop: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`dlc.pr.pr_curve` of the queries with a candidate (finite score), recall over
    every query that has a ground-truth loop."""
    valid = np.isfinite(score)
    return pr.pr_curve(score[valid], correct[valid], int(has_loop.sum()))


def at_threshold(
    score: np.ndarray, correct: np.ndarray, has_loop: np.ndarray, threshold: float
) -> tuple[float, float, int, int]:
    """(precision, recall, TP, FP) at one threshold."""
    pred = np.isfinite(score) & (score >= threshold)
    tp = int((pred & correct).sum())
    fp = int((pred & ~correct).sum())
    n_loops = int(has_loop.sum())
    precision = tp / (tp + fp) if tp + fp > 0 else 1.0
    recall = tp / n_loops if n_loops else 0.0
    return precision, recall, tp, fp


def sequence_metrics(
    det: Detections, gt: LoopGroundTruth, threshold: float | None
) -> dict[str, float | int | dict]:
    """All per-sequence figures; ``threshold`` is the operating threshold chosen elsewhere
    (on a validation sequence), None to leave the operating point out."""
    correct, has_loop = judge(det, gt)
    curve = pr_curve(det.score, correct, has_loop)
    f1, f1_thr = pr.max_f1(curve)
    full = curve["precision"] >= 1.0 - 1e-12
    out: dict[str, float | int | dict] = {
        "queries": len(det.cand),
        "loops": int(has_loop.sum()),
        "f1_max": f1,
        "f1_max_threshold": f1_thr,
        "auc": pr.area_under(curve),
        "recall_at_1": float((correct & has_loop).sum() / max(has_loop.sum(), 1)),
        "recall_at_100_precision": float(curve["recall"][full].max()) if full.any() else 0.0,
        "query_time_ms": float(np.mean(det.time_ms)) if len(det.time_ms) else 0.0,
    }
    if threshold is not None:
        p, r, tp, fp = at_threshold(det.score, correct, has_loop, threshold)
        f1_at = 2 * p * r / (p + r) if p + r > 0 else 0.0
        out.update(threshold=threshold, precision=p, recall=r, f1=f1_at, tp=tp, fp=fp)
        pred_tp = np.isfinite(det.score) & (det.score >= threshold) & correct
    else:
        pred_tp = correct.copy()
    out["yaw_error_deg"] = _yaw_error(det, gt, pred_tp)
    by_dir = {}
    directions = np.array([gt.direction(i) for i in range(len(det.cand))])
    for d in ("same", "opposite"):
        sel = directions == d
        entry = {
            "loops": int(sel.sum()),
            "recall_at_1": float((correct & sel).sum() / max(sel.sum(), 1)),
            "yaw_error_deg": _yaw_error(det, gt, pred_tp & sel),
        }
        if threshold is not None:
            entry["recall"] = float((pred_tp & sel).sum() / max(sel.sum(), 1))
        by_dir[d] = entry
    out["by_direction"] = by_dir
    return out


def _yaw_error(det: Detections, gt: LoopGroundTruth, sel: np.ndarray) -> float:
    """Mean absolute yaw error (degrees) of the selected true positives (nan when none)."""
    idx = np.flatnonzero(sel)
    if len(idx) == 0:
        return float("nan")
    err = [abs(float(wrap_angle(det.yaw[i] - gt.yaw(i, int(det.cand[i]))))) for i in idx]
    return float(np.degrees(np.mean(err)))
