"""KITTI-layout readers/writers: round trips, bad input, and the real KITTI sample."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from dlc.errors import ConfigError, DataError
from dlc.geometry.se3 import cam_to_lidar, inverse, lidar_to_cam, make_pose
from dlc.io import KittiSequence
from dlc.io import kitti as K

RNG = np.random.default_rng(0)
KITTI_TR = np.array(
    [
        [4.276802385584e-04, -9.999672484946e-01, -8.084491683471e-03, -1.198459927713e-02],
        [-7.210626507497e-03, 8.081198471645e-03, -9.999413164504e-01, -5.403984729748e-02],
        [9.999738645903e-01, 4.859485810390e-04, -7.206933692422e-03, -2.921968648686e-01],
        [0, 0, 0, 1],
    ]
)


def random_poses(n: int, rng=RNG) -> np.ndarray:
    rots = Rotation.random(n, random_state=int(rng.integers(1 << 31))).as_matrix()
    return np.stack([make_pose(r, rng.normal(scale=50, size=3)) for r in rots])


def write_sequence(root, name="00", frames=5, poses=True, labels=True, tr=KITTI_TR):
    seq = root / "sequences" / name
    scans = [
        np.c_[RNG.normal(size=(100 + i, 3)), RNG.uniform(0, 1, 100 + i)].astype(np.float32)
        for i in range(frames)
    ]  # intensities in [0, 1], as KITTI stores them
    for i, scan in enumerate(scans):
        K.write_scan(seq / "velodyne" / f"{i:06d}.bin", scan)
        if labels:
            K.write_labels(seq / "labels" / f"{i:06d}.label", np.arange(len(scan)) % 4)
    K.write_calib(seq / "calib.txt", tr)
    K.write_times(seq / "times.txt", np.arange(frames) * 0.1)
    gt = random_poses(frames)
    if poses:
        K.write_poses(root / "poses" / f"{name}.txt", gt, tr)
    return scans, gt


def test_scan_labels_times_imu_roundtrip(tmp_path):
    scan = RNG.normal(size=(321, 4)).astype(np.float32)
    K.write_scan(tmp_path / "a.bin", scan)
    assert np.array_equal(K.read_scan(tmp_path / "a.bin"), scan)
    labels = RNG.integers(0, 2**32 - 1, size=321, dtype=np.uint32)
    K.write_labels(tmp_path / "a.label", labels)
    assert np.array_equal(K.read_labels(tmp_path / "a.label", 321), labels)
    times = np.cumsum(RNG.uniform(0.09, 0.11, size=50))
    K.write_times(tmp_path / "times.txt", times)
    np.testing.assert_allclose(K.read_times(tmp_path / "times.txt"), times, rtol=1e-9)
    stamps = RNG.uniform(0, 0.1, size=321)
    K.write_point_timestamps(tmp_path / "t.bin", stamps)
    assert np.array_equal(K.read_point_timestamps(tmp_path / "t.bin", 321), stamps)
    imu = RNG.normal(size=(40, 7))
    K.write_imu(tmp_path / "imu.txt", imu)
    np.testing.assert_allclose(K.read_imu(tmp_path / "imu.txt"), imu, rtol=1e-9)


def test_calib_roundtrip(tmp_path):
    P2 = RNG.normal(size=(3, 4))
    K.write_calib(tmp_path / "calib.txt", KITTI_TR, {"P2": P2})
    calib = K.read_calib(tmp_path / "calib.txt")
    np.testing.assert_allclose(calib["Tr"], KITTI_TR, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(calib["P2"], P2, rtol=1e-12)
    assert set(calib) == {"P0", "P1", "P2", "P3", "Tr"}


def test_pose_file_roundtrip_is_exact_to_float_precision(tmp_path):
    poses = random_poses(20)
    K.write_poses(tmp_path / "00.txt", poses, KITTI_TR)
    back = K.read_poses(tmp_path / "00.txt", KITTI_TR)
    np.testing.assert_allclose(back, poses, rtol=0, atol=1e-12)
    # Without conversion the file round-trips float64 values bit for bit.
    K.write_pose_matrix_file(tmp_path / "raw.txt", poses)
    assert np.array_equal(K.read_pose_matrix_file(tmp_path / "raw.txt"), poses)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_cam_lidar_conversion_inverts(seed):
    rng = np.random.default_rng(seed)
    poses = random_poses(3, rng)
    tr = random_poses(1, rng)[0]
    np.testing.assert_allclose(lidar_to_cam(cam_to_lidar(poses, tr), tr), poses, atol=1e-9)
    # Relative motions are conjugated by Tr: (Tr^-1 A Tr)^-1 (Tr^-1 B Tr) = Tr^-1 A^-1 B Tr.
    lidar = cam_to_lidar(poses, tr)
    rel = inverse(lidar[0]) @ lidar[1]
    np.testing.assert_allclose(rel, inverse(tr) @ inverse(poses[0]) @ poses[1] @ tr, atol=1e-8)


def test_sequence_lazy_indexing(tmp_path):
    scans, gt = write_sequence(tmp_path, frames=4)
    seq = KittiSequence(tmp_path, 0)
    assert len(seq) == 4 and seq.name == "00"
    np.testing.assert_allclose(seq.poses, gt, atol=1e-7)
    frame = seq[2]
    assert np.array_equal(frame.points, scans[2])
    assert frame.labels.dtype == np.uint32 and len(frame.labels) == len(scans[2])
    assert frame.time == pytest.approx(0.2)
    assert np.array_equal(seq[-1].points, scans[3])
    with pytest.raises(IndexError):
        seq[4]


def test_sequence_without_poses(tmp_path):
    write_sequence(tmp_path, frames=2, poses=False)
    assert KittiSequence(tmp_path, "00").poses is None


# --- bad input: every case raises one DataError naming the file ---------------------------


def test_bin_size_not_multiple_of_16(tmp_path):
    (tmp_path / "bad.bin").write_bytes(b"\0" * 20)
    with pytest.raises(DataError, match="not a multiple of 16") as err:
        K.read_scan(tmp_path / "bad.bin")
    assert err.value.path == tmp_path / "bad.bin"


def test_nan_rows_raise_or_drop(tmp_path):
    scan = RNG.normal(size=(10, 4)).astype(np.float32)
    scan[3, 1] = np.nan
    scan[7, 0] = np.inf
    K.write_scan(tmp_path / "nan.bin", scan)
    with pytest.raises(DataError, match="2 rows contain NaN/inf"):
        K.read_scan(tmp_path / "nan.bin")
    with pytest.warns(UserWarning, match="dropped 2 rows"):
        kept = K.read_scan(tmp_path / "nan.bin", nonfinite="drop")
    assert len(kept) == 8 and np.isfinite(kept).all()


def test_nan_drop_keeps_labels_aligned(tmp_path):
    write_sequence(tmp_path, frames=1)
    path = tmp_path / "sequences/00/velodyne/000000.bin"
    scan = K.read_scan(path)
    scan[5] = np.nan
    K.write_scan(path, scan)
    seq = KittiSequence(tmp_path, "00", nonfinite="drop")
    with pytest.warns(UserWarning):
        frame = seq[0]
    assert len(frame.points) == len(frame.labels) == len(scan) - 1
    assert frame.labels[5] == 6 % 4  # row 6 moved up into slot 5


def test_empty_scan(tmp_path):
    K.write_scan(tmp_path / "empty.bin", np.zeros((0, 4), np.float32))
    with pytest.raises(DataError, match="empty"):
        K.read_scan(tmp_path / "empty.bin")
    assert len(K.read_scan(tmp_path / "empty.bin", allow_empty=True)) == 0


def test_pose_count_differs(tmp_path):
    write_sequence(tmp_path, frames=3)
    K.write_poses(tmp_path / "poses/00.txt", random_poses(2), KITTI_TR)
    with pytest.raises(DataError, match="pose file has 2 entries but there are 3 scans"):
        KittiSequence(tmp_path, "00")


def test_time_count_differs(tmp_path):
    write_sequence(tmp_path, frames=3)
    K.write_times(tmp_path / "sequences/00/times.txt", [0.0, 0.1, 0.2, 0.3])
    with pytest.raises(DataError, match=r"times.txt has 4 entries"):
        KittiSequence(tmp_path, "00")


def test_label_count_differs(tmp_path):
    write_sequence(tmp_path, frames=1)
    K.write_labels(tmp_path / "sequences/00/labels/000000.label", np.zeros(3, np.uint32))
    with pytest.raises(DataError, match="has 3 labels but the scan has 100 points"):
        KittiSequence(tmp_path, "00")[0]


@pytest.mark.parametrize(
    "text, message",
    [
        ("P0: 1 2 3\nTr: " + " ".join(["0"] * 12), "P0 has 3 numbers"),
        ("P0: " + " ".join(["1"] * 12), "no 'Tr:' line"),
        ("Tr: a b c d e f g h i j k l", "not a list of numbers"),
        ("Tr " + " ".join(["1"] * 12), "expected 'KEY: 12 numbers'"),
        ("Tr: " + " ".join(["2"] * 12), "not orthonormal"),
    ],
)
def test_malformed_calib(tmp_path, text, message):
    (tmp_path / "calib.txt").write_text(text + "\n")
    with pytest.raises(DataError, match=message):
        K.read_calib(tmp_path / "calib.txt")


def test_malformed_pose_line(tmp_path):
    (tmp_path / "p.txt").write_text("1 0 0 0 0 1 0 0 0 0 1\n")
    with pytest.raises(DataError, match="line 1: 11 numbers"):
        K.read_pose_matrix_file(tmp_path / "p.txt")


def test_missing_sequence_folder(tmp_path):
    write_sequence(tmp_path, name="03", frames=1)
    with pytest.raises(DataError, match="sequence folder does not exist; sequences found: 03"):
        KittiSequence(tmp_path, "00")
    with pytest.raises(DataError, match="set dataset.root"):
        KittiSequence(tmp_path / "nowhere", "00")


def test_sequence_without_scans(tmp_path):
    (tmp_path / "sequences/00/velodyne").mkdir(parents=True)
    with pytest.raises(DataError, match="no .bin scans"):
        KittiSequence(tmp_path, "00")


# --- real KITTI (../shared/data) -------------------------------------------------------------


def test_real_kitti_first16(shared_data):
    root = shared_data / "kitti00_first16"
    seq = KittiSequence(root, "00")
    assert len(seq) == 16 and seq.poses.shape == (16, 4, 4)
    frame = seq[0]
    assert frame.points.dtype == np.float32 and frame.points.shape[1] == 4
    assert len(frame.points) > 100_000
    assert 0.0 <= frame.points[:, 3].min() and frame.points[:, 3].max() <= 1.0
    # Conversion against the raw file, computed by hand: T_lidar = Tr^-1 T_cam Tr.
    raw = np.loadtxt(root / "poses/00.txt").reshape(-1, 3, 4)
    calib_line = next(
        ln for ln in (root / "sequences/00/calib.txt").read_text().splitlines() if ln[:3] == "Tr:"
    )
    tr = np.vstack([np.array(calib_line.split()[1:], float).reshape(3, 4), [0, 0, 0, 1]])
    t_cam = np.vstack([raw[5], [0, 0, 0, 1]])
    np.testing.assert_allclose(seq.poses[5], np.linalg.inv(tr) @ t_cam @ tr, atol=1e-9)
    # In the LiDAR frame the car drives along +x (forward), ~0.86 m per frame, z stays level.
    step = inverse(seq.poses[0]) @ seq.poses[1]
    assert step[0, 3] == pytest.approx(0.86, abs=0.03)
    assert abs(step[1, 3]) < 0.1 and abs(step[2, 3]) < 0.1
    np.testing.assert_allclose(seq.poses[0], np.eye(4), atol=1e-6)
    assert seq.times[1] == pytest.approx(0.1037359)


def test_real_kitti_pose_file_roundtrip(shared_data, tmp_path):
    root = shared_data / "kitti00_first16"
    seq = KittiSequence(root, "00")
    K.write_poses(tmp_path / "00.txt", seq.poses, seq.tr)
    np.testing.assert_allclose(
        np.loadtxt(tmp_path / "00.txt"), np.loadtxt(root / "poses/00.txt"), rtol=0, atol=1e-12
    )


def test_unpadded_scan_names_are_read_in_natural_order(tmp_path):
    seq = tmp_path / "sequences" / "00"
    scans = [np.full((10, 4), i, np.float32) for i in range(12)]
    for i, scan in enumerate(scans):
        K.write_scan(seq / "velodyne" / f"{i}.bin", scan)  # 0.bin .. 11.bin, not zero-padded
    K.write_calib(seq / "calib.txt", KITTI_TR)
    K.write_times(seq / "times.txt", np.arange(12) * 0.1)
    with pytest.warns(UserWarning, match="not zero-padded"):
        s = KittiSequence(tmp_path, "00")
    assert [p.name for p in s.scan_paths][:3] == ["0.bin", "1.bin", "2.bin"]
    assert [float(s[i].points[0, 0]) for i in range(12)] == list(range(12))


@pytest.mark.parametrize(
    ("scale", "flip"), [(1.5, False), (1.0, True)], ids=["scaled rotation", "reflection"]
)
def test_pose_file_with_a_non_rigid_rotation_names_the_line(tmp_path, scale, flip):
    poses = random_poses(4)
    poses[2, :3, :3] *= scale
    if flip:
        poses[2, :3, 0] *= -1.0  # det = -1: a reflection
    path = tmp_path / "poses.txt"
    # a blank line first: the message must name the file's own line number (4 = third pose)
    path.write_text("\n" + "".join(" ".join(f"{v:.9e}" for v in p[:3].ravel()) + "\n"
                                   for p in poses))  # fmt: skip
    with pytest.raises(DataError, match=r"line 4: the rotation block is not a rotation") as err:
        K.read_pose_matrix_file(path)
    assert str(path) in str(err.value)


# --- the intensity contract (dlc.io.intensity): [0, 1] out of every reader ----------------------


def write_intensity_sequence(root, intensities: list[np.ndarray], clean: bool = False) -> None:
    """One KITTI-layout sequence whose scan ``i`` has the intensities ``intensities[i]``
    (x = the point's index, so rows can be matched), optional ``clean/`` copies."""
    seq = root / "sequences" / "00"
    for i, values in enumerate(intensities):
        pts = np.c_[np.arange(len(values)), np.zeros((len(values), 2)), values].astype(np.float32)
        K.write_scan(seq / "velodyne" / f"{i:06d}.bin", pts)
        if clean:
            K.write_scan(seq / "clean" / f"{i:06d}.bin", pts)
    K.write_times(seq / "times.txt", np.arange(len(intensities)) * 0.1)


def test_raw_0_255_intensities_come_out_in_0_1(tmp_path, recwarn):
    values = [np.array([0, 17, 255, 128], np.float32), np.array([3, 250], np.float32)]
    write_intensity_sequence(tmp_path, values, clean=True)
    seq = KittiSequence(tmp_path, "00")
    assert seq.meta["intensity_scale"] == 255.0  # inferred from the first scan, recorded
    frame = seq[0]
    np.testing.assert_allclose(frame.points[:, 3], values[0] / 255, rtol=1e-6)
    np.testing.assert_allclose(frame.clean[:, 3], values[0] / 255, rtol=1e-6)
    np.testing.assert_array_equal(frame.points[:, 0], np.arange(4))  # geometry untouched
    assert seq.intensity.clipped == 0 and not recwarn.list
    ouster = KittiSequence(tmp_path, "00", intensity_scale=65535)
    np.testing.assert_allclose(ouster[1].points[:, 3], values[1] / 65535, rtol=1e-6)
    raw = KittiSequence(tmp_path, "00", intensity_scale="raw")
    assert raw.meta["intensity_scale"] == "raw"
    np.testing.assert_array_equal(raw[0].points[:, 3], values[0])  # the file's values
    with pytest.raises(ConfigError, match="intensity_scale='bright'"):
        KittiSequence(tmp_path, "00", intensity_scale="bright")
    with pytest.raises(ConfigError, match="positive"):
        KittiSequence(tmp_path, "00", intensity_scale=0)


def test_unit_intensities_pass_bit_for_bit(tmp_path):
    """KITTI / the simulator (0-1): auto and 1 hand the file's scans through unchanged."""
    values = [np.linspace(0, 1, 7, dtype=np.float32), np.array([0.25, 1.0], np.float32)]
    write_intensity_sequence(tmp_path, values)
    for setting in ("auto", 1):
        seq = KittiSequence(tmp_path, "00", intensity_scale=setting)
        assert seq.meta["intensity_scale"] == 1.0
        assert seq[0].points.tobytes() == K.read_scan(seq.scan_paths[0]).tobytes()


def test_out_of_range_values_are_clipped_counted_and_warned_once(tmp_path):
    """A first scan in 0-1 sets scale 1; later values above 1 (or below 0) are clipped to
    [0, 1], counted, and only the first scan with any warns."""
    values = [np.array([0.2, 0.9], np.float32), np.array([0.5, 7.0, -1.0], np.float32),
              np.array([30.0, 0.1], np.float32)]  # fmt: skip
    write_intensity_sequence(tmp_path, values)
    seq = KittiSequence(tmp_path, "00")
    assert seq.meta["intensity_scale"] == 1.0
    with pytest.warns(UserWarning, match=r"2 of 3 intensities lie outside \[0, 1\].*"
                      r"sensor\.intensity_scale=255") as caught:  # fmt: skip
        np.testing.assert_array_equal(seq[1].points[:, 3], np.float32([0.5, 1.0, 0.0]))
        np.testing.assert_array_equal(seq[2].points[:, 3], np.float32([1.0, 0.1]))
    assert len([w for w in caught if "outside" in str(w.message)]) == 1
    assert seq.intensity.clipped == 3


def test_scale_inferred_past_an_unreadable_or_dark_first_scan(tmp_path):
    """auto skips a first scan that cannot be read (the run reports it later) or has no
    positive intensity; building the sequence does not fail on it."""
    values = [np.zeros(3, np.float32), np.zeros(3, np.float32), np.array([9, 200], np.float32)]
    write_intensity_sequence(tmp_path, values)
    first = tmp_path / "sequences/00/velodyne/000000.bin"
    first.write_bytes(first.read_bytes()[:-6])  # truncated: not a multiple of 16 bytes
    seq = KittiSequence(tmp_path, "00")
    assert seq.meta["intensity_scale"] == 255.0
    with pytest.raises(DataError, match="not a multiple of 16"):
        seq[0]
