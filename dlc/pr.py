"""Precision/recall over ranked scores: the one PR sweep, the one average precision and the
one F1, for the loopnet task, D-Net calibration and the loop-closure evaluation."""

from __future__ import annotations

import numpy as np


def _ranked(scores: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sweep: scores sorted descending and the cumulative TP / FP counts at each rank."""
    scores = np.asarray(scores)
    labels = np.asarray(labels) > 0.5
    order = np.argsort(-scores)
    return scores[order], np.cumsum(labels[order]), np.cumsum(~labels[order])


def f1_score(precision: np.ndarray, recall: np.ndarray) -> np.ndarray:
    """``2 P R / (P + R)``, 0 where both are 0."""
    return 2 * precision * recall / np.maximum(precision + recall, 1e-12)


def pr_curve(
    scores: np.ndarray, labels: np.ndarray, n_positives: int | None = None
) -> dict[str, np.ndarray]:
    """Precision and recall at every distinct score, highest first: at ``threshold`` t the
    scores >= t are predicted positive (tied scores are taken together).

    Args:
        scores: ``(N,)`` higher = more likely positive.
        labels: ``(N,)`` positives are ``> 0.5`` (or True).
        n_positives: the recall denominator; None: the positive labels. Pass more when some
            positives are never scored (e.g. loops for which a detector proposed nothing).
    """
    ranked, tp, fp = _ranked(scores, labels)
    n = int(tp[-1]) if n_positives is None and len(tp) else int(n_positives or 0)
    # The last rank of each group of equal scores: a threshold takes all of them.
    last = np.r_[np.flatnonzero(np.diff(ranked) != 0), len(ranked) - 1] if len(ranked) else []
    last = np.asarray(last, dtype=np.int64)
    tp, fp = tp[last], fp[last]
    return {
        "threshold": ranked[last],
        "precision": tp / np.maximum(tp + fp, 1),
        "recall": tp / max(n, 1),
    }


def area_under(curve: dict[str, np.ndarray]) -> float:
    """Step-wise area under a :func:`pr_curve`: the sum of precision x recall increment."""
    r = np.r_[0.0, curve["recall"]]
    return float(np.sum(np.diff(r) * curve["precision"]))


def average_precision(
    scores: np.ndarray, labels: np.ndarray, n_positives: int | None = None
) -> float:
    """The average precision: :func:`area_under` the :func:`pr_curve`, which takes tied
    scores together. Without ties this is the mean, over the positives, of the precision at
    each positive's rank (times positives / ``n_positives``); 0 without positives. Arguments
    as for :func:`pr_curve`."""
    return area_under(pr_curve(scores, labels, n_positives))


def max_f1(curve: dict[str, np.ndarray]) -> tuple[float, float]:
    """(F1max, its threshold) over a :func:`pr_curve`; (0, inf) when the curve is empty."""
    p, r = curve["precision"], curve["recall"]
    if len(p) == 0:
        return 0.0, float("inf")
    f1 = f1_score(p, r)
    i = int(np.argmax(f1))
    return float(f1[i]), float(curve["threshold"][i])


def max_f1_threshold(scores: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """The cut of the ranking with the best F1 when ``score > threshold`` is predicted
    positive: every rank is a candidate cut, the threshold halfway between the last score
    taken and the next one. Returns ``{"threshold", "f1", "precision", "recall"}``.

    Args:
        scores: ``(N,)`` higher = more likely positive.
        labels: ``(N,)`` bool, True = positive.
    """
    ranked, tp, fp = _ranked(scores, labels)
    prec = tp / np.maximum(tp + fp, 1)
    rec = tp / max(int(tp[-1]), 1)
    f1 = f1_score(prec, rec)
    best = int(np.argmax(f1))
    thr = float(0.5 * (ranked[best] + ranked[min(best + 1, len(ranked) - 1)]))
    return {"threshold": thr, "f1": float(f1[best]), "precision": float(prec[best]),
            "recall": float(rec[best])}  # fmt: skip
