"""dlc.pr against values worked out by hand."""

import numpy as np
import pytest

from dlc.pr import average_precision, max_f1_threshold


def test_average_precision_by_hand():
    # ranked: + - + -  -> precision at the positives 1/1 and 2/3: AP = (1 + 2/3) / 2
    scores = np.array([0.9, 0.8, 0.7, 0.1])
    labels = np.array([1, 0, 1, 0])
    assert average_precision(scores, labels) == pytest.approx((1 + 2 / 3) / 2)
    assert average_precision(scores[::-1], labels[::-1]) == pytest.approx((1 + 2 / 3) / 2)
    assert average_precision(scores, 1 - labels) == pytest.approx((1 / 2 + 2 / 4) / 2)
    assert average_precision(scores, np.zeros(4)) == 0.0


def test_max_f1_threshold_by_hand():
    # descending: 3(+) 2(+) 1(-) 0(+): taking two gives P 1, R 2/3, F1 0.8; all four P 3/4,
    # R 1, F1 6/7 (the best); one: F1 0.5; three: 2/3 * 2/3 -> 0.667
    scores = np.array([0.0, 1.0, 2.0, 3.0])
    labels = np.array([True, False, True, True])
    got = max_f1_threshold(scores, labels)
    assert got["f1"] == pytest.approx(6 / 7)
    assert got["precision"] == pytest.approx(0.75) and got["recall"] == 1.0
    assert got["threshold"] == 0.0  # the last score (no next one): itself
    best2 = max_f1_threshold(np.array([3.0, 2.0, 1.0, 0.0]), np.array([True, True, False, False]))
    assert best2["f1"] == 1.0 and best2["threshold"] == pytest.approx(1.5)  # halfway 2 and 1
