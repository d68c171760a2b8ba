"""Scan Context: rotation invariance, yaw from the column shift, retrieval, bad input."""

import numpy as np
import pytest

from dlc.geometry.se3 import make_pose, rotz
from dlc.keyframes import Keyframe
from dlc.loop.scancontext import ScanContextDetector, sc_distance, scan_context


def _scan(rng: np.random.Generator, n: int = 4000) -> np.ndarray:
    # Points placed well inside their Scan Context bins so a rotation by whole sectors moves
    # every point to exactly the bin k sectors on.
    ring = rng.integers(0, 20, n)
    sector = rng.integers(0, 60, n)
    r = (ring + rng.uniform(0.2, 0.8, n)) * 4.0
    az = -np.pi + (sector + rng.uniform(0.2, 0.8, n)) * (2 * np.pi / 60)
    z = rng.uniform(-1.5, 5.0, n)
    return np.stack([r * np.cos(az), r * np.sin(az), z, rng.uniform(0, 1, n)], 1).astype(np.float32)


def _rotate(points: np.ndarray, yaw: float) -> np.ndarray:
    out = points.copy()
    out[:, :3] = points[:, :3] @ rotz(yaw).T
    return out


@pytest.mark.parametrize("k", [0, 1, 7, 30, 59])
def test_rotated_by_k_sectors_gives_distance_zero_and_yaw(k):
    pts = _scan(np.random.default_rng(k))
    cand = scan_context(pts)
    query = scan_context(_rotate(pts, np.radians(6.0 * k)))
    assert np.array_equal(query, np.roll(cand, k, axis=1))
    dist, shift = sc_distance(query, cand[None])
    assert dist[0] == pytest.approx(0.0, abs=1e-9)
    assert shift[0] == k


def test_detector_finds_rotated_revisit_and_yaw():
    rng = np.random.default_rng(3)
    det = ScanContextDetector(min_time_gap_s=0.0, min_travelled_m=0.0)  # every entry searchable
    scans = [_scan(rng) for _ in range(8)]
    for i, s in enumerate(scans):
        det.add(Keyframe.of_cloud(i, np.eye(4), s))
    yaw = np.radians(6.0 * 13)
    best = det.query(Keyframe.of_cloud(100, np.eye(4), _rotate(scans[3], yaw)))[0]
    assert best.candidate_id == 3
    assert best.score == pytest.approx(1.0)
    assert best.yaw == pytest.approx(yaw)
    # Opposite direction: 180 deg wraps to -pi.
    best = det.query(Keyframe.of_cloud(101, np.eye(4), _rotate(scans[2], np.pi)))[0]
    assert best.candidate_id == 2 and abs(abs(best.yaw) - np.pi) < 1e-9


def _at_x(x: float) -> np.ndarray:
    return make_pose(np.eye(3), [x, 0.0, 0.0])


def test_bad_input_exclusion_and_tiny_keyframes():
    rng = np.random.default_rng(0)
    det = ScanContextDetector(min_time_gap_s=10.0, min_travelled_m=5.0)
    first = _scan(rng)
    assert det.query(Keyframe.of_cloud(0, _at_x(0.0), first, time=0.0)) == []  # empty database
    det.add(Keyframe.of_cloud(0, _at_x(0.0), first, time=0.0))
    # 6 m on but only 5 s later: keyframe 0 is not old enough yet
    assert det.query(Keyframe.of_cloud(1, _at_x(6.0), first, time=5.0)) == []
    det.add(Keyframe.of_cloud(1, _at_x(6.0), first[:5], time=12.0))  # too few points: no descriptor
    assert det.query(Keyframe.of_cloud(2, _at_x(12.0), first[:5], time=24.0)) == []
    det.add(Keyframe.of_cloud(2, _at_x(12.0), first, time=24.0))
    out = det.query(Keyframe.of_cloud(3, _at_x(13.0), first, time=30.0), k=3)
    # searchable: 0 and 1 (keyframe 2 is 1 m and 6 s back); the tiny keyframe 1 is never proposed
    assert [c.candidate_id for c in out] == [0]
