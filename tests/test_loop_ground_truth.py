"""Loop ground truth: overlap on a hand-made pair, distance loops, yaw and direction, cache,
range-image projection and sensor inference."""

import numpy as np
import pytest

from dlc.errors import ConfigError, DataError
from dlc.eval.loop_ground_truth import cached_ground_truth, distance_ground_truth
from dlc.geometry.se3 import inverse, make_pose, rotz, transform_points
from dlc.loop.overlap import overlap, relative_yaw
from dlc.loop.range_image import RangeProjection

PROJ = RangeProjection(rows=16, cols=90, fov_up_deg=10.0, fov_down_deg=-10.0, max_range=50.0)


def _one_point_per_pixel(proj: RangeProjection, rng: np.random.Generator) -> np.ndarray:
    v, u = np.meshgrid(np.arange(proj.rows), np.arange(proj.cols), indexing="ij")
    el = np.radians(proj.fov_up_deg - (v + 0.5) / proj.rows * (proj.fov_up_deg - proj.fov_down_deg))
    az = -np.pi + (u + 0.5) / proj.cols * 2 * np.pi
    r = rng.uniform(5.0, 30.0, el.shape)
    xyz = np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)], -1)
    return xyz.reshape(-1, 3)


def test_overlap_of_hand_made_pair_is_known():
    rng = np.random.default_rng(0)
    query = _one_point_per_pixel(PROJ, rng)
    n = len(query)
    assert (PROJ.project(query)["index"] >= 0).sum() == n  # every pixel holds one point
    q_T_c = make_pose(rotz(0.3), np.array([2.0, -1.0, 0.2]))
    seen = query.copy()
    bad = rng.permutation(n)[: int(0.25 * n)]  # 25 % of pixels: the candidate sees 3 m farther
    seen[bad] *= 1.0 + 3.0 / np.linalg.norm(seen[bad], axis=1, keepdims=True)
    missing = rng.permutation(np.setdiff1d(np.arange(n), bad))[: int(0.15 * n)]  # 15 % unseen
    seen = np.delete(seen, missing, axis=0)
    cand = transform_points(inverse(q_T_c), seen)  # the candidate's own frame
    expected = (n - len(bad) - len(missing)) / n
    assert overlap(query, cand, q_T_c, PROJ) == pytest.approx(expected)
    assert overlap(query, cand, np.eye(4), PROJ) < 0.2  # wrong relative pose: low overlap
    assert overlap(query, query, np.eye(4), PROJ) == pytest.approx(1.0)


def test_distance_ground_truth_time_gap_yaw_direction(tmp_path):
    # A loop driven twice: out along x, back (opposite direction), then out again (same).
    xs = np.concatenate([np.arange(0, 40.0), np.arange(40.0, 0, -1), np.arange(0, 40.0)])
    yaws = np.concatenate([np.zeros(40), np.full(40, np.pi), np.zeros(40)])
    poses = np.stack(
        [
            make_pose(rotz(y), np.array([x, 0.5 * (40 <= i < 80), 0]))
            for i, (x, y) in enumerate(zip(xs, yaws, strict=False))
        ]
    )
    times = np.arange(len(poses)) * 1.0  # 1 s per keyframe
    ids = np.arange(len(poses))
    gt = distance_ground_truth(ids, poses, times, max_distance=4.0, min_time_gap=30.0)
    assert not gt.has_loop[:31].any()  # nothing is older than 30 s yet
    q = 100  # third pass at x = 20
    assert gt.has_loop[q] and all(times[gt.positives[q]] < times[q] - 30)
    assert gt.direction(q) == "same"
    assert gt.direction(60) == "opposite"  # second pass at x = 20, heading back
    assert abs(relative_yaw(poses[60], poses[20])) == pytest.approx(np.pi)
    path = tmp_path / "gt.npz"
    built = cached_ground_truth(path, lambda: gt)
    again = cached_ground_truth(path, lambda: pytest.fail("cache not used"))
    assert all(np.array_equal(a, b) for a, b in zip(built.positives, again.positives, strict=False))


def test_projection_from_config_inference_and_errors():
    proj = RangeProjection.from_config(
        {"beams": 16, "fov_up_deg": 15.0, "fov_down_deg": -15.0, "max_range": 100}, cols=360
    )
    assert proj.shape == (16, 360)
    rng = np.random.default_rng(1)
    # A 16-ring scan, +-15 deg.
    el = np.radians(np.repeat(np.linspace(-15, 15, 16), 900))
    az = np.tile(np.linspace(-np.pi, np.pi, 900, endpoint=False), 16)
    r = rng.uniform(5, 40, el.shape)
    pts = np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)], 1)
    auto = RangeProjection.infer(pts)
    assert auto.rows == 16 and auto.fov_up_deg > 15.0 > 14.0 and auto.fov_down_deg < -15.0
    proj.check_fits(pts)
    narrow = RangeProjection(rows=64, cols=360, fov_up_deg=2.0, fov_down_deg=-2.0)
    with pytest.raises(DataError, match="sensor projection"):
        narrow.check_fits(pts)
    with pytest.raises(ConfigError):
        RangeProjection.from_config({"max_range": 80})


def test_sensor_auto_on_a_real_kitti_scan(shared_data):
    from dlc.io import KittiSequence

    scan = KittiSequence(shared_data / "kitti00_first16", "00")[0].points
    proj = RangeProjection.infer(scan)
    assert proj.rows == 64  # HDL-64E
    assert abs(proj.fov_up_deg - 2.0) < 1.5 and abs(proj.fov_down_deg + 24.8) < 1.5


def test_cache_writes_go_through_a_file_of_their_own_process(tmp_path, monkeypatch):
    """Two processes filling one cache entry at once each write their own temporary file,
    so neither renames away the other's (an evaluation run beside another used to fail)."""
    import os
    from pathlib import Path

    from dlc.cache import save_npz_atomic

    seen = []
    real_savez = np.savez
    monkeypatch.setattr(np, "savez", lambda f, **a: (seen.append(Path(f).name), real_savez(f, **a)))
    save_npz_atomic(tmp_path / "gt.npz", a=np.arange(3))
    assert seen == [f".gt.{os.getpid()}.tmp.npz"]
    assert np.load(tmp_path / "gt.npz")["a"].tolist() == [0, 1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gt.npz"]
