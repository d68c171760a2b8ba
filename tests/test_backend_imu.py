"""IMU preintegration factors in the GTSAM back ends, on an analytic trajectory."""

import numpy as np
import pytest

from dlc.geometry.se3 import inverse, make_pose, rotation_angle, rotz
from dlc.slam.backend import BatchPoseGraphBackend, ImuSegment, ISAM2Backend

YAW_RATE = 0.2  # rad/s


def truth(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose, world velocity and world acceleration of a car speeding up along a curve."""
    p = np.array([5.0 * t + 0.5 * t**2, 0.3 * t**2, 0.05 * t**2])
    v = np.array([5.0 + t, 0.6 * t, 0.1 * t])
    a = np.array([1.0, 0.6, 0.1])
    return make_pose(rotz(YAW_RATE * t), p), v, a


def imu_samples(t_end: float, rate_hz: float = 100.0) -> np.ndarray:
    """Noise-free ``(M, 7)`` samples: body rates and specific force (gravity +9.81 on z up)."""
    rows = []
    for t in np.arange(0.0, t_end + 1e-9, 1.0 / rate_hz):
        pose, _, acc = truth(t)
        force = pose[:3, :3].T @ (acc + [0.0, 0.0, 9.81])
        rows.append([t, 0.0, 0.0, YAW_RATE, *force])
    return np.array(rows)


def run(backend_cls, use_imu: bool, corruption: np.ndarray, velocity_prior: float = 30.0):
    """Keyframes every 0.5 s with exact odometry except step 2, multiplied by ``corruption``.
    Returns the last keyframe's translation and rotation errors (m, rad) and the back end."""
    kwargs = {"imu": {"velocity_prior": velocity_prior}} if use_imu else {}
    backend = backend_cls(**kwargs)
    imu = imu_samples(2.0)
    times = [0.0, 0.5, 1.0, 1.5, 2.0]
    poses = [truth(t)[0] for t in times]
    backend.add_keyframe(0, poses[0], imu=ImuSegment(None, 0.0, 0.0, truth(0.0)[1]))
    estimate = poses[0]
    for k in range(1, len(times)):
        rel = inverse(poses[k - 1]) @ poses[k]
        if k == 2:
            rel = rel @ corruption
        estimate = estimate @ rel
        segment = ImuSegment(imu, times[k - 1], times[k], np.zeros(3))
        backend.add_keyframe(k, estimate, odometry=(k - 1, rel), sigmas=(0.05, 0.5), imu=segment)
    backend.finish()
    delta = inverse(poses[-1]) @ backend.pose(len(times) - 1)
    return np.linalg.norm(delta[:3, 3]), rotation_angle(delta[:3, :3]), backend


@pytest.mark.parametrize("backend_cls", [ISAM2Backend, BatchPoseGraphBackend])
def test_gyro_preintegration_corrects_a_bad_odometry_rotation(backend_cls):
    bad_turn = make_pose(rotz(0.1), np.zeros(3))
    _, rot_without, _ = run(backend_cls, False, bad_turn)
    _, rot_with, _ = run(backend_cls, True, bad_turn)
    assert rot_without == pytest.approx(0.1, abs=0.01)
    assert rot_with < 0.01


@pytest.mark.parametrize("backend_cls", [ISAM2Backend, BatchPoseGraphBackend])
def test_known_start_velocity_lets_the_imu_correct_translation(backend_cls):
    """With the first velocity known (tight prior), a 1 m odometry error is pulled back and
    the velocities follow the truth; with an unknown start speed it cannot be (a constant
    velocity offset is unobservable from an IMU)."""
    jump = make_pose(np.eye(3), [1.0, 0.0, 0.0])
    t_without, _, _ = run(backend_cls, False, jump)
    t_with, _, backend = run(backend_cls, True, jump, velocity_prior=0.01)
    assert t_without == pytest.approx(1.0, abs=0.05)
    assert t_with < 0.1
    assert np.allclose(backend.velocity(4), truth(2.0)[1], atol=0.1)


def test_imu_factor_gravity_sign_matters():
    """The same data with gravity assumed pointing up cannot be explained: the error grows."""
    *_, good = run(ISAM2Backend, True, np.eye(4))
    bad = ISAM2Backend(imu={"gravity_direction": [0.0, 0.0, -1.0]})
    imu = imu_samples(1.0)
    bad.add_keyframe(0, truth(0.0)[0], imu=ImuSegment(None, 0.0, 0.0, truth(0.0)[1]))
    bad.add_keyframe(1, truth(1.0)[0], odometry=(0, inverse(truth(0.0)[0]) @ truth(1.0)[0]),
                     sigmas=(0.05, 0.5), imu=ImuSegment(imu, 0.0, 1.0, truth(1.0)[1]))  # fmt: skip
    assert bad.error() > 100 * max(good.error(), 1e-6)
