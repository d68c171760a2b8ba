"""Odometry metrics: KITTI segment errors on a known drift, ATE/RPE equal to evo's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dlc.eval.odometry import (
    ate_rmse,
    kitti_metrics,
    kitti_segment_errors,
    path_length,
    rpe,
    trajectory_metrics,
    umeyama_alignment,
)
from dlc.geometry.se3 import exp_so3, make_pose, rotz


def straight_line(n: int, step_m: float) -> np.ndarray:
    """Poses driving along x at ``step_m`` per frame."""
    return np.stack([make_pose(np.eye(3), [i * step_m, 0.0, 0.0]) for i in range(n)])


def random_walk(n: int, seed: int) -> np.ndarray:
    """A smooth-ish random 3-D trajectory (world_T_sensor)."""
    rng = np.random.default_rng(seed)
    poses = [np.eye(4)]
    for _ in range(n - 1):
        step = make_pose(
            exp_so3(rng.normal(0, 0.02, 3)), [1.0 + rng.normal(0, 0.1), *rng.normal(0, 0.05, 2)]
        )
        poses.append(poses[-1] @ step)
    return np.stack(poses)


def test_scale_drift_gives_exact_translation_error():
    # Estimate travels 1 % farther per frame than the truth along a straight line. A segment of
    # length L ends at the first frame strictly beyond L, i.e. after L + 1 m of travel, so its
    # translational error is 0.01 * (L + 1) / L per metre; the rotation error is zero.
    gt = straight_line(1200, 1.0)
    est = straight_line(1200, 1.01)
    errors = kitti_segment_errors(est, gt)
    for e in errors:
        assert e.t_err == pytest.approx(0.01 * (e.length_m + 1) / e.length_m, rel=1e-9)
    t_err, r_err = kitti_metrics(est, gt)
    expected = 100 * np.mean([0.01 * (e.length_m + 1) / e.length_m for e in errors])
    assert t_err == pytest.approx(expected, rel=1e-9)
    assert 1.0 < t_err < 1.01
    assert r_err == pytest.approx(0.0, abs=1e-9)


def test_constant_yaw_drift_gives_known_rotation_error():
    # A yaw drift of d rad per frame at 1 m per frame: a segment of length L ends after L + 1
    # frames of travel (first frame strictly beyond L), so its rotation error is d*(L+1) rad.
    n, d = 1000, 1e-4
    gt = straight_line(n, 1.0)
    est = np.stack([make_pose(rotz(d * i), gt[i, :3, 3]) for i in range(n)])
    errors = kitti_segment_errors(est, gt)
    for e in errors:
        assert e.r_err == pytest.approx(d * (e.length_m + 1) / e.length_m, rel=1e-6)
    _, r_err = kitti_metrics(est, gt)
    expected = np.mean([d * (e.length_m + 1) / e.length_m for e in errors])
    assert r_err == pytest.approx(math.degrees(expected) * 100, rel=1e-6)
    # deg/100 m: 1e-4 rad per metre is 0.573 deg/100 m (the devkit's deg/m times 100).
    assert r_err == pytest.approx(0.573, abs=0.01)


def test_segment_protocol_counts_starts_and_lengths():
    gt = straight_line(301, 1.0)  # 300 m
    errors = kitti_segment_errors(gt, gt)
    # starts every 10 frames; 100 m fits while dist[first] + 100 < 300, 200 m while < 100.
    by_len = {length: [e.first for e in errors if e.length_m == length] for length in (100, 200)}
    assert by_len[100] == list(range(0, 200, 10))
    assert by_len[200] == list(range(0, 100, 10))
    assert not [e for e in errors if e.length_m >= 300]
    assert kitti_metrics(straight_line(50, 1.0), straight_line(50, 1.0)) == (None, None)


def test_ate_is_invariant_to_a_rigid_offset_and_umeyama_recovers_it():
    gt = random_walk(200, 1)
    offset = make_pose(exp_so3([0.1, -0.2, 0.7]), [5.0, -3.0, 1.0])
    est = offset @ gt
    assert ate_rmse(est, gt) < 1e-9
    assert ate_rmse(est, gt, align=False) > 1.0
    t = umeyama_alignment(est[:, :3, 3], gt[:, :3, 3])
    assert np.allclose(t, np.linalg.inv(offset), atol=1e-9)
    assert path_length(gt) > 190


def _evo_metrics(est: np.ndarray, gt: np.ndarray) -> tuple[float, float, float]:
    from evo.core import metrics
    from evo.core.trajectory import PosePath3D

    ref = PosePath3D(poses_se3=list(gt))
    aligned = PosePath3D(poses_se3=list(est))
    aligned.align(ref, correct_scale=False)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, aligned))
    out = [ape.get_statistic(metrics.StatisticsType.rmse)]
    for relation in (
        metrics.PoseRelation.translation_part,
        metrics.PoseRelation.rotation_angle_deg,
    ):
        rpe_metric = metrics.RPE(relation, delta=1, delta_unit=metrics.Unit.frames, all_pairs=False)
        rpe_metric.process_data((PosePath3D(poses_se3=list(gt)), PosePath3D(poses_se3=list(est))))
        out.append(rpe_metric.get_statistic(metrics.StatisticsType.rmse))
    return tuple(out)


@pytest.mark.parametrize("seed", [0, 3])
def test_ate_and_rpe_equal_evo(seed):
    pytest.importorskip("evo")
    gt = random_walk(300, seed)
    rng = np.random.default_rng(seed + 10)
    # A drifting, noisy estimate with an arbitrary world frame.
    est = [np.eye(4)]
    for i in range(1, len(gt)):
        rel = np.linalg.inv(gt[i - 1]) @ gt[i]
        noise = make_pose(exp_so3(rng.normal(0, 0.003, 3)), rng.normal(0, 0.02, 3))
        est.append(est[-1] @ rel @ noise)
    est = make_pose(rotz(0.4), [2.0, 1.0, 0.0]) @ np.stack(est)
    ate_evo, rpe_t_evo, rpe_r_evo = _evo_metrics(est, gt)
    rpe_t, rpe_r = rpe(est, gt)
    assert ate_rmse(est, gt) == pytest.approx(ate_evo, rel=1e-6)
    assert rpe_t == pytest.approx(rpe_t_evo, rel=1e-6)
    assert rpe_r == pytest.approx(rpe_r_evo, rel=1e-6)
    assert ate_evo > 0.05  # the comparison is not between zeros


def test_trajectory_metrics_keys_and_short_path_nulls():
    gt = straight_line(20, 0.5)
    m = trajectory_metrics(gt, gt)
    assert set(m) >= {
        "path_length_m",
        "ate_rmse_m",
        "rpe_trans_m",
        "t_err_pct",
        "r_err_deg_per_100m",
    }
    assert m["t_err_pct"] is None and m["r_err_deg_per_100m"] is None
    assert m["ate_rmse_m"] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError):
        ate_rmse(gt[:5], gt)
