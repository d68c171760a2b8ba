"""Precision/recall over ranked scores: the one average precision and the one max-F1 sweep."""

from __future__ import annotations

import numpy as np


def average_precision(scores: np.ndarray, labels: np.ndarray) -> float:
    """Ranking average precision: the mean, over the positives, of the precision at each
    positive's rank (scores sorted descending, ties in input order). 0 without positives.

    Args:
        scores: ``(N,)`` higher = more likely positive.
        labels: ``(N,)`` positives are ``> 0.5``.
    """
    labels = np.asarray(labels) > 0.5
    if labels.sum() == 0:
        return 0.0
    order = np.argsort(-np.asarray(scores), kind="stable")
    tp = np.cumsum(labels[order])
    precision = tp / np.arange(1, len(order) + 1)
    return float((precision * labels[order]).sum() / labels.sum())


def max_f1_threshold(scores: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """The score threshold with the best F1 when ``score > threshold`` is predicted positive:
    halfway between the last score taken and the next one. Returns ``{"threshold", "f1",
    "precision", "recall"}``.

    Args:
        scores: ``(N,)`` higher = more likely positive.
        labels: ``(N,)`` bool, True = positive.
    """
    order = np.argsort(-scores)
    tp = np.cumsum(labels[order])
    fp = np.cumsum(~labels[order])
    prec = tp / np.maximum(tp + fp, 1)
    rec = tp / max(labels.sum(), 1)
    f1 = 2 * prec * rec / np.maximum(prec + rec, 1e-12)
    best = int(np.argmax(f1))
    ranked = scores[order]
    thr = float(0.5 * (ranked[best] + ranked[min(best + 1, len(scores) - 1)]))
    return {"threshold": thr, "f1": float(f1[best]), "precision": float(prec[best]),
            "recall": float(rec[best])}  # fmt: skip
