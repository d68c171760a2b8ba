"""GTSAM back ends on pose graphs with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from dlc.errors import ConfigError
from dlc.geometry.se3 import inverse, make_pose, rotz
from dlc.slam.backend import BatchPoseGraphBackend, ISAM2Backend, LoopConstraint

BACKENDS = [ISAM2Backend, BatchPoseGraphBackend]


def square(side_m=20.0, per_side=5):
    """Ground truth: a closed square driven counter-clockwise, keyframes every side/per_side."""
    poses, pose = [], np.eye(4)
    step = make_pose(np.eye(3), [side_m / per_side, 0, 0])
    turn = make_pose(rotz(np.pi / 2), [0, 0, 0])
    for side in range(4):
        for i in range(per_side):
            poses.append(pose)
            pose = pose @ step
            if i == per_side - 1 and side < 3:
                pose = pose @ turn
    return np.stack(poses)


def drifted_odometry(gt, yaw_bias=0.02, scale=1.03):
    rels = [inverse(a) @ b for a, b in zip(gt[:-1], gt[1:], strict=True)]
    noisy = [make_pose(rotz(yaw_bias) @ r[:3, :3], r[:3, 3] * scale) for r in rels]
    poses = [gt[0]]
    for r in noisy:
        poses.append(poses[-1] @ r)
    return np.stack(poses), noisy


def build(backend_cls, gt, loops, **kwargs):
    odom_poses, rels = drifted_odometry(gt)
    backend = backend_cls(odometry_sigmas=(0.02, 0.1), **kwargs)
    backend.add_keyframe(0, odom_poses[0])
    for k in range(1, len(gt)):
        backend.add_keyframe(k, odom_poses[k], odometry=(k - 1, rels[k - 1]))
    for q, c, rel in loops:
        backend.add_loop(LoopConstraint(q, c, rel))
    backend.finish()
    est = np.stack([backend.pose(k) for k in range(len(gt))])
    return est, odom_poses


def position_error(est, gt):
    return float(np.sqrt(np.mean(np.sum((est[:, :3, 3] - gt[:, :3, 3]) ** 2, axis=1))))


@pytest.mark.parametrize("backend_cls", BACKENDS)
def test_square_loop_closes(backend_cls):
    gt = square()
    last = len(gt) - 1
    # The loop: the last keyframe sees the first one; measured relative pose is exact.
    loop = (last, 0, inverse(gt[last]) @ gt[0])
    est, odom = build(backend_cls, gt, [loop])
    odom_err, est_err = position_error(odom, gt), position_error(est, gt)
    assert odom_err > 2.0  # the drift is real
    assert est_err < 0.25 * odom_err
    # the square is closed again: the last->first step matches the true one
    closure = inverse(est[last]) @ est[0]
    np.testing.assert_allclose(closure[:3, 3], loop[2][:3, 3], atol=0.15)


@pytest.mark.parametrize("backend_cls", BACKENDS)
def test_no_loops_keeps_odometry(backend_cls):
    gt = square()
    est, odom = build(backend_cls, gt, [])
    np.testing.assert_allclose(est[:, :3, 3], odom[:, :3, 3], atol=1e-6)


@pytest.mark.parametrize("backend_cls", BACKENDS)
def test_robust_kernel_limits_a_false_loop(backend_cls):
    gt = square()
    last = len(gt) - 1
    good = (last, 0, inverse(gt[last]) @ gt[0])
    # A confident but wrong loop between keyframes 4 and 12 claiming they coincide.
    bad = (12, 4, make_pose(np.eye(3), [0.0, 0.0, 0.0]))
    ref, _ = build(backend_cls, gt, [good])
    robust, _ = build(backend_cls, gt, [good, bad], robust_kernel="cauchy")
    plain, _ = build(backend_cls, gt, [good, bad], robust_kernel="none")
    e_ref, e_robust, e_plain = (position_error(x, gt) for x in (ref, robust, plain))
    assert e_plain > 3 * e_robust  # without a kernel the false loop drags the map
    assert e_robust < e_ref + 1.0


def test_gps_factors_pull_toward_positions():
    gt = square()
    odom_poses, rels = drifted_odometry(gt)
    backend = ISAM2Backend(odometry_sigmas=(0.02, 0.1), gps_sigma_m=0.1)
    backend.add_keyframe(0, odom_poses[0])
    for k in range(1, len(gt)):
        backend.add_keyframe(k, odom_poses[k], odometry=(k - 1, rels[k - 1]))
        if k % 5 == 0:
            backend.add_gps(k, gt[k, :3, 3])
    est = np.stack([backend.pose(k) for k in range(len(gt))])
    assert position_error(est, gt) < 0.3 * position_error(odom_poses, gt)


def test_every_keyframe_a_loop_candidate():
    gt = square(per_side=3)
    loops = [(k, k - 2, inverse(gt[k]) @ gt[k - 2]) for k in range(2, len(gt))]
    est, odom = build(ISAM2Backend, gt, loops)
    assert position_error(est, gt) < position_error(odom, gt)


def test_bad_config_and_bad_keys():
    with pytest.raises(ConfigError, match="robust_kernel='bogus' is unknown"):
        ISAM2Backend(robust_kernel="bogus")
    backend = ISAM2Backend()
    backend.add_keyframe(0, np.eye(4))
    with pytest.raises(ValueError, match="not in the graph"):
        backend.add_loop(LoopConstraint(0, 7, np.eye(4)))
    with pytest.raises(ValueError, match="no odometry factor"):
        backend.add_keyframe(1, np.eye(4))
