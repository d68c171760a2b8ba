"""Odometry harness: thin over KISS-ICP, frame-time poses, IMU prior, keyframes, local maps."""

from __future__ import annotations

import numpy as np
import pytest
from slam_fixtures import tiny_synthetic

from dlc.errors import ConfigError
from dlc.geometry.se3 import (
    interpolate_pose,
    inverse,
    make_pose,
    relative,
    rotation_angle,
    rotz,
    se3_exp,
    se3_log,
    transform_points,
)
from dlc.geometry.voxel import voxel_downsample_indices
from dlc.io import KittiSequence
from dlc.io.frame import Frame
from dlc.keyframes import KeyframeBuilder
from dlc.slam.imu import GyroIntegrator
from dlc.slam.odometry import (
    KissOdometry,
    correct_scan,
    kiss_config,
    normalised_stamps,
    resolve_scan_correction,
    sweep_to_frame_time,
)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> KittiSequence:
    return KittiSequence(tiny_synthetic(tmp_path_factory.getbasetemp()), "00")


def test_se3_exp_log_round_trip_and_interpolation():
    rng = np.random.default_rng(0)
    for _ in range(20):
        twist = np.concatenate([rng.normal(0, 2, 3), rng.normal(0, 0.8, 3)])
        assert np.allclose(se3_log(se3_exp(twist)), twist, atol=1e-9)
    a = make_pose(rotz(0.3), [1.0, 2.0, 0.0])
    b = make_pose(rotz(0.9), [3.0, -1.0, 0.5])
    assert np.allclose(interpolate_pose(a, b, 0.0), a)
    assert np.allclose(interpolate_pose(a, b, 1.0), b)
    mid = interpolate_pose(a, b, 0.5)
    assert np.isclose(np.arctan2(mid[1, 0], mid[0, 0]), 0.6)


def test_timestamps_normalised_and_pose_moved_to_frame_time():
    stamps, fraction = normalised_stamps(np.array([0.0, 0.025, 0.1]))
    assert np.allclose(stamps, [0.0, 0.25, 1.0]) and fraction == pytest.approx(1.0)
    # a sweep that starts after the frame time: the reference (last point) is 1.5 sweeps later
    _, fraction = normalised_stamps(np.array([0.05, 0.1, 0.15]))
    assert fraction == pytest.approx(1.5)
    assert normalised_stamps(None)[1] == 0.0 and len(normalised_stamps(np.zeros(5))[0]) == 0
    delta = make_pose(rotz(0.02), [1.0, 0.0, 0.0])
    end = make_pose(rotz(0.5), [10.0, 3.0, 0.0])
    assert np.allclose(sweep_to_frame_time(end, delta, 1.0), end @ inverse(delta))
    assert np.allclose(sweep_to_frame_time(end, delta, 0.0), end)


def test_gyro_integration_matches_constant_rate():
    t = np.arange(0.0, 1.0, 0.01)
    imu = np.zeros((len(t), 7))
    imu[:, 0] = t
    imu[:, 3] = 0.4  # rad/s about z
    imu[50:, 3] = -0.2
    gyro = GyroIntegrator(imu)
    rot = gyro.rotation(0.105, 0.3337)
    assert np.allclose(rot, rotz(0.4 * (0.3337 - 0.105)), atol=1e-12)
    rot = gyro.rotation(0.45, 0.55)  # across the rate change at 0.5 s
    assert np.allclose(rot, rotz(0.4 * 0.05 - 0.2 * 0.05), atol=1e-12)
    assert np.allclose(gyro.rotation(0.55, 0.45), rot.T)
    assert gyro.covers(0.1, 0.9) and not gyro.covers(0.5, 1.5)


def test_kitti_correction_only_on_request_and_tied_to_real_kitti():
    pts = np.array([[10.0, 0.0, 0.0, 0.5], [0.0, -20.0, 1.0, 0.1]], dtype=np.float32)
    assert correct_scan(pts, "none") is pts
    fixed = correct_scan(pts, "kitti_hdl64")
    # rotates each point about the horizontal axis normal to its azimuth by 0.205 deg
    elev = np.degrees(np.arctan2(fixed[:, 2], np.linalg.norm(fixed[:, :2], axis=1)))
    elev0 = np.degrees(np.arctan2(pts[:, 2], np.linalg.norm(pts[:, :2], axis=1)))
    assert np.allclose(np.abs(elev - elev0), 0.205, atol=1e-3)
    assert np.allclose(np.linalg.norm(fixed[:, :3], axis=1), np.linalg.norm(pts[:, :3], axis=1))
    assert np.array_equal(fixed[:, 3], pts[:, 3])
    with pytest.raises(ConfigError):
        correct_scan(pts, "vlp16_fix")

    class Seq:
        meta: dict = {}

    real, simulated = Seq(), Seq()
    simulated.meta = {"generator": "dlc.sim", "sensor": "hdl64"}
    assert resolve_scan_correction("auto", "kitti", real, "hdl64") == "kitti_hdl64"
    assert resolve_scan_correction("auto", "kitti", simulated, "hdl64") == "none"
    assert resolve_scan_correction("auto", "synthetic", simulated, "hdl64") == "none"
    assert resolve_scan_correction("auto", "generic", real, "hdl64") == "none"
    assert resolve_scan_correction("none", "kitti", real, "hdl64") == "none"


def test_config_maps_to_kiss_icp():
    cfg = kiss_config(max_range_m=80.0, voxel_size_m=None, deskew=False, max_num_threads=1)
    assert cfg.mapping.voxel_size == pytest.approx(0.8)
    assert cfg.data.max_range == 80.0 and cfg.data.deskew is False
    assert cfg.registration.max_num_threads == 1
    with pytest.raises(ConfigError):
        kiss_config(max_range_m=1.0, min_range_m=5.0)


def test_harness_equals_bare_kiss_icp(tiny):
    """Same input, same settings: the wrapper's KISS-ICP poses equal a bare loop's."""
    from kiss_icp.kiss_icp import KissICP

    odom = KissOdometry(max_num_threads=1, pose_reference="sweep_end")
    bare = KissICP(kiss_config(max_num_threads=1))
    for i in range(8):
        frame = tiny[i]
        ours = odom.register(frame)
        bare.register_frame(
            frame.points[:, :3].astype(np.float64), normalised_stamps(frame.timestamps)[0]
        )
        # Equal to round-off, not bit for bit: KISS-ICP caps its TBB threads once per process
        # (the first registration created wins), so after another test made a multi-threaded
        # KissICP, "1 thread" still reduces in parallel (differences ~1e-15 m).
        np.testing.assert_allclose(ours.pose, bare.last_pose, rtol=0, atol=1e-9)
        assert ours.keep is not None and ours.keep.sum() == len(ours.deskewed)


def test_odometry_follows_ground_truth_and_imu_prior_is_the_gyro(tiny):
    n = 16
    gt = tiny.poses[:n]
    for imu in (False, True):
        odom = KissOdometry(imu=imu, deskew=False, max_num_threads=1)
        odom.set_imu(tiny.imu)
        priors = []
        register_frame = odom.kiss.register_frame

        def spy(points, stamps, _register=register_frame, _odom=odom, _priors=priors):
            _priors.append(_odom.kiss.last_delta.copy())  # what KISS-ICP predicts/deskews with
            return _register(points, stamps)

        odom.kiss.register_frame = spy
        poses = np.stack([odom.register(tiny[i]).pose for i in range(n)])
        err = np.linalg.norm(poses[:, :3, 3] - gt[:, :3, 3], axis=1)
        assert err.max() < 0.2, (imu, err.max())
        if imu:
            # from frame 2 on, the rotation prior is the integrated gyro: the true relative
            # rotation up to gyro noise and bias (2e-3 rad/s sigma -> < 0.05 deg per 0.1 s)
            for i in range(2, n):
                true_rel = relative(gt[i - 1], gt[i])[:3, :3]
                gap = np.degrees(rotation_angle(priors[i][:3, :3].T @ true_rel))
                assert gap < 0.05, (i, gap)


def test_too_few_points_coast_on_constant_velocity(tiny):
    odom = KissOdometry(max_num_threads=1, deskew=False)
    for i in range(4):
        odom.register(tiny[i])
    before = odom.kiss.last_pose.copy()
    delta = odom.kiss.last_delta.copy()
    few = Frame(index=4, time=float(tiny.times[4]), points=tiny[4].points[:10])
    result = odom.register(few)
    assert result.degenerate
    assert np.allclose(result.pose, before @ delta)
    empty = Frame(index=5, time=float(tiny.times[5]), points=np.zeros((0, 4), np.float32))
    assert odom.register(empty).degenerate
    # the next real scan registers again, close to the ground truth
    result = odom.register(tiny[6])
    assert not result.degenerate
    assert np.linalg.norm(result.pose[:3, 3] - tiny.poses[6][:3, 3]) < 0.3


def test_voxel_downsample_one_point_per_voxel():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-5, 5, (5000, 3))
    idx = voxel_downsample_indices(pts, 1.0)
    keys = np.floor(pts / 1.0).astype(int)
    assert len(idx) == len(np.unique(keys, axis=0)) == len(np.unique(keys[idx], axis=0))
    assert np.all(np.diff(idx) > 0)


def test_keyframes_by_distance_and_rotation_with_local_maps_in_keyframe_frame():
    """Exact geometry: world points seen from known poses; each local map, mapped back to the
    world with its keyframe pose, must be a subset of the world points (to float32 precision)."""
    rng = np.random.default_rng(2)
    world = rng.uniform(-20, 20, (3000, 3))
    labels = rng.integers(0, 4, len(world)).astype(np.uint32)
    builder = KeyframeBuilder(distance_m=2.0, rotation_deg=10.0, local_map=True, voxel_size_m=0.5)
    poses = [make_pose(rotz(0.0), [0.5 * i, 0.0, 0.0]) for i in range(10)]
    poses += [make_pose(rotz(np.radians(6.0 * k)), [4.5, 0.0, 0.0]) for k in range(1, 5)]
    taken = []
    for i, pose in enumerate(poses):
        sweep_pose = pose @ make_pose(np.eye(3), [0.05, 0.0, 0.0])  # a different scan frame
        local = transform_points(inverse(sweep_pose), world)
        kf = builder.add(i, 0.1 * i, pose, sweep_pose, local, np.full(len(world), 0.3), labels)
        if kf is not None:
            taken.append(i)
            assert kf.local_map.dtype == np.float32 and kf.local_map.shape[1] == 4
            back = transform_points(kf.pose, kf.local_map[:, :3].astype(np.float64))
            d = np.linalg.norm(back[:, None, :] - world[None, :100], axis=2)
            nearest = np.abs(back[:, None, :] - world[None]).max(axis=2).min(axis=1)
            assert nearest.max() < 1e-4 and d.shape[0] == len(back)
            assert np.allclose(kf.local_map[:, 3], 0.3)
            assert kf.local_map_labels is not None and len(kf.local_map_labels) == len(kf.local_map)
            assert kf.scan is not None and kf.source_frames[-1] == i
    # distance: every 2 m (frames 0, 4, 8); rotation: 12 deg after frame 9 (frame 11), 24 (13)
    assert taken == [0, 4, 8, 11, 13]
    assert builder.keyframes[1].source_frames == [1, 2, 3, 4]
