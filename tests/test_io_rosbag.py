"""dataset=rosbag: tiny ROS 1, ROS 2 sqlite3 and ROS 2 MCAP bags written with rosbags' writers
read back as the scans they hold, and as the same scans in KITTI layout."""

from __future__ import annotations

import pickle
import sqlite3
import warnings
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from dlc.config_path import config_dir
from dlc.errors import ConfigError, DataError
from dlc.geometry.se3 import make_pose
from dlc.io import KittiSequence, RosbagSequence, write_scan
from dlc.io.kitti import (
    read_scan,
    read_times,
    write_calib,
    write_point_timestamps,
    write_pose_matrix_file,
    write_poses,
    write_times,
)

STORES = {"ros1": get_typestore(Stores.ROS1_NOETIC), "ros2": get_typestore(Stores.ROS2_HUMBLE)}
PC2 = "sensor_msgs/msg/PointCloud2"
KINDS = ("ros1", "sqlite3", "mcap")
START_NS = 1_700_000_000 * 10**9 + 123_456_789
PERIOD_NS = 100_000_000
#: numpy type -> sensor_msgs/PointField datatype
DATATYPE = {"i1": 1, "u1": 2, "i2": 3, "u2": 4, "i4": 5, "u4": 6, "f4": 7, "f8": 8}


def make_scans(n: int = 5, m: int = 200, seed: int = 0):
    """``n`` scans of ``m`` points: float32 xyz (some rows NaN), intensity 0-255, and per-point
    times as integer ns after the frame stamp (sorted, within one 0.1 s sweep)."""
    rng = np.random.default_rng(seed)
    scans, offsets_ns = [], []
    for _ in range(n):
        points = np.zeros((m, 4), dtype=np.float32)
        points[:, :3] = rng.normal(0.0, 10.0, (m, 3))
        points[:, 3] = rng.integers(0, 256, m)
        points[0, 3] = 255.0
        points[rng.choice(m, 7, replace=False), rng.integers(0, 3)] = np.nan
        scans.append(points)
        offsets_ns.append(np.sort(rng.integers(0, PERIOD_NS, m)).astype(np.uint32))
    return scans, offsets_ns


def cloud_msg(
    kind: str, stamp_ns: int, columns: dict, *, height=1, bigendian=False, pad=0, row_pad=0
):
    """A PointCloud2 of ``columns`` (name -> 1-D array, packed in order, ``pad`` bytes after each
    point and ``row_pad`` after each row) for the typestore of ``kind``."""
    store = STORES["ros1" if kind == "ros1" else "ros2"]
    types = store.types
    endian = ">" if bigendian else "<"
    names = list(columns)
    offsets = np.cumsum([0] + [columns[n].dtype.itemsize for n in names])
    step = int(offsets[-1]) + pad
    dtype = np.dtype(
        {
            "names": names,
            "formats": [columns[n].dtype.newbyteorder(endian) for n in names],
            "offsets": [int(o) for o in offsets[:-1]],
            "itemsize": step,
        }
    )
    n = len(columns[names[0]])
    cloud = np.zeros(n, dtype=dtype)
    for name in names:
        cloud[name] = columns[name]
    width = n // height
    rows = cloud.view(np.uint8).reshape(height, width * step)
    data = np.concatenate([rows, np.full((height, row_pad), 0xAB, np.uint8)], axis=1).ravel()
    fields = [
        types["sensor_msgs/msg/PointField"](
            name=name, offset=int(o), datatype=DATATYPE[columns[name].dtype.str[1:]], count=1
        )
        for name, o in zip(names, offsets[:-1], strict=False)
    ]
    return types[PC2](header=ros_header(kind, stamp_ns, "lidar"), height=height, width=width,
                      fields=fields, is_bigendian=bigendian, point_step=step,
                      row_step=width * step + row_pad, data=data, is_dense=False)  # fmt: skip


def ros_header(kind: str, stamp_ns: int, frame_id: str):
    """A ``std_msgs/Header`` for the typestore of ``kind`` (ROS 1 headers have ``seq``)."""
    types = STORES["ros1" if kind == "ros1" else "ros2"].types
    sec, nsec = divmod(stamp_ns, 10**9)
    stamp = types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
    extra = {"seq": 0} if kind == "ros1" else {}
    return types["std_msgs/msg/Header"](**extra, stamp=stamp, frame_id=frame_id)


def imu_msg(kind: str, stamp_ns: int):
    types = STORES["ros1" if kind == "ros1" else "ros2"].types
    vec, quat = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Quaternion"]
    zeros = np.zeros(9)
    return types["sensor_msgs/msg/Imu"](
        header=ros_header(kind, stamp_ns, "imu"),
        orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=zeros,
        angular_velocity=vec(x=0.0, y=0.0, z=0.0),
        angular_velocity_covariance=zeros,
        linear_acceleration=vec(x=0.0, y=0.0, z=9.81),
        linear_acceleration_covariance=zeros,
    )


def write_bag(folder: Path, kind: str, messages: list) -> Path:
    """Write ``(topic, msgtype, log_ns, msg)`` messages as a bag of ``kind``; returns its path."""
    if kind == "ros1":
        path, store = folder / "scans.bag", STORES["ros1"]
        writer, serialize = Writer1(path), store.serialize_ros1
    else:
        path, store = folder / f"scans_{kind}", STORES["ros2"]
        plugin = StoragePlugin.SQLITE3 if kind == "sqlite3" else StoragePlugin.MCAP
        writer, serialize = Writer2(path, version=9, storage_plugin=plugin), store.serialize_cdr
    with writer:
        connections = {}
        for topic, msgtype, log_ns, msg in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], log_ns, serialize(msg, msgtype))
    return path


def scan_columns(points: np.ndarray, time_field: str | None = None, times=None) -> dict:
    columns = {axis: points[:, k] for k, axis in enumerate("xyz")}
    columns["intensity"] = points[:, 3]
    if time_field is not None:
        columns[time_field] = times
    return columns


def scan_bag(folder: Path, kind: str, scans, offsets_ns, topic: str = "/points") -> Path:
    """The scans as PointCloud2 messages, 0.1 s apart from START_NS, with an Ouster-style ``t``
    (uint32 ns after the header stamp)."""
    messages = []
    for i, (points, offsets) in enumerate(zip(scans, offsets_ns, strict=True)):
        stamp = START_NS + i * PERIOD_NS
        msg = cloud_msg(kind, stamp, scan_columns(points, "t", offsets))
        messages.append((topic, PC2, stamp + 5_000_000, msg))
    return write_bag(folder, kind, messages)


def expected_frame(points: np.ndarray, offsets_ns: np.ndarray, scale: float = 255.0):
    keep = np.isfinite(points).all(axis=1)
    out = points[keep].copy()
    out[:, 3] = np.clip(out[:, 3] / scale, 0.0, 1.0)
    return out, offsets_ns[keep].astype(np.float64) * 1e-9


@pytest.mark.parametrize("kind", KINDS)
def test_frames_equal_the_scans_nan_rows_dropped_with_their_times(tmp_path, kind):
    scans, offsets_ns = make_scans()
    seq = RosbagSequence(scan_bag(tmp_path, kind, scans, offsets_ns))
    assert len(seq) == 5 and seq.topic == "/points" and seq.poses is None
    np.testing.assert_allclose(seq.times, np.arange(5) * 0.1, atol=1e-12)
    assert seq.meta["start_time_ns"] == START_NS
    assert seq.meta["intensity_scale"] == 255.0
    assert seq.meta["storage"] == {"ros1": "rosbag1"}.get(kind, kind)
    assert seq.meta["point_time"] == {"field": "t", "unit": "ns", "reference": "relative"}
    assert seq.frame_path(2) == seq.path
    for i, frame in enumerate(seq):
        points, stamps = expected_frame(scans[i], offsets_ns[i])
        assert frame.index == i and frame.time == seq.times[i]
        assert frame.points.dtype == np.float32 and len(frame.points) == 193
        np.testing.assert_array_equal(frame.points, points)
        np.testing.assert_array_equal(frame.timestamps, stamps)


def uint32_ns(rel, stamp):
    return (rel * 1e9).round().astype(np.uint32)


CONVENTIONS = {
    # driver: field, unit, reference, sweep (s after the stamp), values from (rel s, stamp ns)
    "ouster": ("t", "ns", "relative", (0.0, 0.1), uint32_ns),
    "velodyne": ("time", "s", "relative", (0.0, 0.1), lambda r, s: r.astype(np.float32)),
    "velodyne stamp at sweep end": (
        "time",
        "s",
        "relative",
        (-0.1, 0.0),
        lambda r, s: r.astype(np.float32),
    ),
    "hesai": ("timestamp", "s", "absolute", (0.0, 0.1), lambda r, s: s * 1e-9 + r),
    "livox": ("offset_time", "ns", "relative", (0.0, 0.1), uint32_ns),
    "livox_ros_driver2": ("timestamp", "ns", "absolute", (0.0, 0.1), lambda r, s: s + r * 1e9),
}


@pytest.mark.parametrize("driver", list(CONVENTIONS))
def test_per_point_time_conventions_become_seconds_after_the_header_stamp(tmp_path, driver):
    field, unit, reference, sweep, values_of = CONVENTIONS[driver]
    scans, _ = make_scans(n=3)
    rng = np.random.default_rng(1)
    messages, truth = [], []
    for i, points in enumerate(scans):
        stamp = START_NS + i * PERIOD_NS
        rel = np.sort(rng.uniform(*sweep, len(points)))
        columns = scan_columns(points, field, values_of(rel, stamp))
        messages.append(("/points", PC2, stamp, cloud_msg("ros1", stamp, columns)))
        truth.append(rel[np.isfinite(points).all(axis=1)])
    seq = RosbagSequence(write_bag(tmp_path, "ros1", messages))
    assert seq.meta["point_time"] == {"field": field, "unit": unit, "reference": reference}
    for frame, expected in zip(seq, truth, strict=True):
        assert frame.timestamps.dtype == np.float64
        np.testing.assert_allclose(frame.timestamps, expected, atol=1e-6)


def test_a_time_field_that_fits_no_rule_names_the_field(tmp_path):
    points = make_scans(n=1)[0][0]
    micros = START_NS * 1e-3 + np.linspace(0.0, 1e5, len(points))  # absolute microseconds
    msg = cloud_msg("ros1", START_NS, scan_columns(points, "timestamp", micros))
    bag = write_bag(tmp_path, "ros1", [("/points", PC2, START_NS, msg)])
    with pytest.raises(DataError, match="'timestamp'.*time_field=none"):
        RosbagSequence(bag)
    assert RosbagSequence(bag, time_field="none")[0].timestamps is None


def test_cloud_layouts_big_endian_padded_organised_any_datatype(tmp_path):
    points = make_scans(n=1, m=200)[0][0]
    columns = {
        "intensity": points[:, 3].astype(np.uint16) * 257,  # 16-bit, Ouster-like
        "x": points[:, 0].astype(np.float64),
        "y": points[:, 1].astype(np.float64),
        "z": points[:, 2].astype(np.float64),
        "ring": np.arange(200, dtype=np.uint8),
    }
    msg = cloud_msg("sqlite3", START_NS, columns, height=2, bigendian=True, pad=3, row_pad=5)
    seq = RosbagSequence(write_bag(tmp_path, "sqlite3", [("/os/points", PC2, START_NS, msg)]))
    assert seq.meta["intensity_scale"] == 65535.0 and seq.meta["point_time"] is None
    frame = seq[0]
    expected, _ = expected_frame(points, np.zeros(200), scale=255.0)
    np.testing.assert_allclose(frame.points, expected, rtol=1e-6, atol=1e-6)
    assert frame.timestamps is None
    with pytest.raises(DataError, match="NaN"):
        RosbagSequence(seq.path, nonfinite="raise")[0]


def test_intensity_scale_setting(tmp_path):
    scans, offsets = make_scans(n=2)
    bag = scan_bag(tmp_path, "ros1", scans, offsets)
    seq = RosbagSequence(bag, intensity_scale=65535)
    assert seq.meta["intensity_scale"] == 65535.0
    np.testing.assert_array_equal(seq[1].points, expected_frame(scans[1], offsets[1], 65535.0)[0])
    with pytest.raises(ConfigError, match="intensity_scale"):
        RosbagSequence(bag, intensity_scale="bright")


def test_topic_is_picked_when_the_bag_has_one_cloud_topic_and_listed_otherwise(tmp_path):
    scans, offsets = make_scans(n=2)
    clouds = [
        cloud_msg("mcap", START_NS + i * PERIOD_NS, scan_columns(s)) for i, s in enumerate(scans)
    ]
    one = [("/imu", "sensor_msgs/msg/Imu", START_NS, imu_msg("mcap", START_NS))]
    one += [("/lidar/points", PC2, START_NS + i * PERIOD_NS, m) for i, m in enumerate(clouds)]
    (tmp_path / "one").mkdir()
    seq = RosbagSequence(write_bag(tmp_path / "one", "mcap", one))
    assert seq.topic == "/lidar/points" and len(seq) == 2
    with pytest.raises(
        DataError, match=r"'/imu' is sensor_msgs/msg/Imu, not sensor_msgs/PointCloud2"
    ):
        RosbagSequence(seq.path, topic="/imu")
    with pytest.raises(DataError, match=r"no topic '/nope' \(PointCloud2 topics: /lidar/points\)"):
        RosbagSequence(seq.path, topic="/nope")

    two = [
        (t, PC2, START_NS + i * PERIOD_NS, m)
        for t in ("/front", "/rear")
        for i, m in enumerate(clouds)
    ]
    (tmp_path / "two").mkdir()
    bag = write_bag(tmp_path / "two", "mcap", two)
    with pytest.raises(
        DataError, match="2 PointCloud2 topics: /front, /rear; choose one with dataset.topic"
    ):
        RosbagSequence(bag)
    assert RosbagSequence(bag, topic="rear").topic == "/rear"

    (tmp_path / "none").mkdir()
    only_imu = write_bag(tmp_path / "none", "mcap", one[:1])
    with pytest.raises(
        DataError,
        match=r"no sensor_msgs/PointCloud2 topic \(topics: /imu \(sensor_msgs/msg/Imu\)\)",
    ):
        RosbagSequence(only_imu)


@pytest.mark.parametrize("kind", KINDS)
def test_a_broken_bag_stops_with_one_line_naming_it(tmp_path, kind):
    scans, offsets = make_scans(n=3)
    bag = scan_bag(tmp_path, kind, scans, offsets)
    store = (
        bag if kind == "ros1" else next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))
    )
    data = store.read_bytes()
    store.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError) as err:
        RosbagSequence(bag)
    assert str(err.value).startswith(str(bag)) and "\n" not in str(err.value)
    assert "truncated or corrupt" in str(err.value) and "reindex" in str(err.value)


def test_paths_that_are_not_bags(tmp_path):
    with pytest.raises(DataError, match="ROS bag does not exist"):
        RosbagSequence(tmp_path / "missing.bag")
    with pytest.raises(DataError, match="no metadata.yaml"):
        RosbagSequence(tmp_path)
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(DataError, match="not a ROS bag"):
        RosbagSequence(tmp_path / "notes.txt")
    (tmp_path / "orphan.mcap").write_bytes(b"")
    with pytest.raises(DataError, match="ros2 bag reindex"):
        RosbagSequence(tmp_path / "orphan.mcap")


def test_the_path_of_a_storage_file_opens_its_bag_folder(tmp_path):
    scans, offsets = make_scans(n=2)
    bag = scan_bag(tmp_path, "sqlite3", scans, offsets)
    seq = RosbagSequence(next(bag.glob("*.db3")))
    assert seq.path == bag and len(seq) == 2


def test_a_ros2_bag_without_type_definitions_uses_the_ros2_types(tmp_path):
    """Humble's sqlite3 bags store no message definitions: the ROS 2 typestore decodes them."""
    scans, offsets = make_scans(n=2)
    bag = scan_bag(tmp_path, "sqlite3", scans, offsets)
    with sqlite3.connect(next(bag.glob("*.db3"))) as db:
        db.execute("DELETE FROM message_definitions")
    seq = RosbagSequence(bag)
    np.testing.assert_array_equal(seq[1].points, expected_frame(scans[1], offsets[1])[0])


def trajectory(n: int) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    yaw = Rotation.from_euler("z", np.linspace(0.0, 0.4, n)[:, None]).as_matrix()
    return np.stack([make_pose(r, [0.8 * i, 0.1 * i, 0.0]) for i, r in enumerate(yaw)])


def test_tum_ground_truth_matched_by_nearest_time(tmp_path):
    from scipy.spatial.transform import Rotation

    scans, offsets = make_scans()
    bag = scan_bag(tmp_path, "sqlite3", scans, offsets)
    poses = trajectory(11)  # at 20 Hz: every other pose belongs to a frame
    stamps = START_NS * 1e-9 + np.arange(11) * 0.05 + 0.003
    quat = Rotation.from_matrix(poses[:, :3, :3]).as_quat()
    rows = np.column_stack([stamps, poses[:, :3, 3], quat])[::-1]  # any order
    tum = tmp_path / "gt.txt"
    np.savetxt(tum, rows, fmt="%.9f", header="t x y z qx qy qz qw")
    seq = RosbagSequence(bag, poses=tum)
    np.testing.assert_allclose(seq.poses, poses[::2][:5], atol=1e-9)

    relative = tmp_path / "relative.tum"
    np.savetxt(relative, np.column_stack([stamps - stamps[0], rows[::-1, 1:]]), fmt="%.9f")
    np.testing.assert_allclose(RosbagSequence(bag, poses=relative).poses, poses[::2][:5], atol=1e-9)

    with pytest.raises(DataError, match="no pose within dataset.poses_max_dt_s=0.001 s of frame 0"):
        RosbagSequence(bag, poses=tum, poses_max_dt_s=0.001)
    short = tmp_path / "short.txt"
    write_pose_matrix_file(short, poses[:3])
    with pytest.raises(DataError, match="pose file has 3 entries but there are 5 frames"):
        RosbagSequence(bag, poses=short)


def test_messages_sharing_a_log_time_and_out_of_order_stamps(tmp_path):
    scans, offsets = make_scans(n=3)
    stamps = [START_NS + 2 * PERIOD_NS, START_NS, START_NS + PERIOD_NS]
    messages = [
        ("/points", PC2, START_NS + 10**9, cloud_msg("ros1", s, scan_columns(p, "t", o)))
        for s, p, o in zip(stamps, scans, offsets, strict=True)
    ]
    seq = RosbagSequence(write_bag(tmp_path, "ros1", messages))
    np.testing.assert_allclose(seq.times, [0.0, 0.1, 0.2], atol=1e-12)
    for i, source in enumerate([1, 2, 0]):  # frames in header-stamp order
        np.testing.assert_array_equal(
            seq[i].points, expected_frame(scans[source], offsets[source])[0]
        )


def test_streams_random_access_pickles_and_reopens(tmp_path):
    scans, offsets = make_scans(n=5, m=2000)
    bag = scan_bag(tmp_path, "mcap", scans, offsets)
    seq = RosbagSequence(bag)
    blob = pickle.dumps(seq)
    assert len(blob) < 8_000 < sum(p.stat().st_size for p in bag.iterdir())  # index, not clouds
    copy = pickle.loads(blob)
    np.testing.assert_array_equal(copy[3].points, seq[3].points)
    np.testing.assert_array_equal(seq[-1].points, seq[4].points)
    seq.close()
    np.testing.assert_array_equal(seq[1].points, expected_frame(scans[1], offsets[1])[0])
    with pytest.raises(IndexError):
        seq[5]


def test_hydra_config_builds_the_sequence(tmp_path):
    scans, offsets = make_scans(n=2)
    bag = scan_bag(tmp_path, "ros1", scans, offsets)
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        cfg = compose("run_slam", ["dataset=rosbag", f"dataset.path={bag}"])
    seq = instantiate(cfg.dataset)
    assert isinstance(seq, RosbagSequence) and len(seq) == 2 and seq.topic == "/points"
    assert cfg.sensor.name == "auto"  # a bag is the user's own sensor: inferred from the scans


def kitti_layout(root: Path, scans, offsets_ns, poses: np.ndarray) -> None:
    """The scans in KITTI layout: reflectance in 0-1 (the bag's 0-255 over 255), per-point
    times, times.txt, an identity Tr, camera-frame poses (= LiDAR frame with that Tr)."""
    seq_dir = root / "sequences" / "00"
    for i, (points, offsets) in enumerate(zip(scans, offsets_ns, strict=True)):
        kitti = points.copy()
        kitti[:, 3] = kitti[:, 3] / 255.0
        write_scan(seq_dir / "velodyne" / f"{i:06d}.bin", kitti)
        write_point_timestamps(seq_dir / "timestamps" / f"{i:06d}.bin", offsets * 1e-9)
    write_times(seq_dir / "times.txt", np.arange(len(scans)) * PERIOD_NS * 1e-9)
    write_calib(seq_dir / "calib.txt", np.eye(4))
    write_poses(root / "poses" / "00.txt", poses, np.eye(4))


@pytest.mark.parametrize("kind", KINDS)
def test_a_bag_reads_as_the_same_scans_in_kitti_layout(tmp_path, kind):
    scans, offsets = make_scans()
    poses = trajectory(5)
    kitti_layout(tmp_path / "kitti", scans, offsets, poses)
    gt = tmp_path / "gt_lidar.txt"
    write_pose_matrix_file(gt, poses)
    bag = RosbagSequence(scan_bag(tmp_path, kind, scans, offsets), poses=gt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # KITTI's counted NaN-row warnings
        kitti = KittiSequence(tmp_path / "kitti", "00", nonfinite="drop")
        kitti_frames = list(kitti)
    assert len(bag) == len(kitti)
    np.testing.assert_allclose(bag.times, kitti.times, atol=1e-9)
    np.testing.assert_allclose(bag.poses, kitti.poses, atol=1e-12)
    for a, b in zip(bag, kitti_frames, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.timestamps, b.timestamps)


def test_real_kitti_scans_as_a_ros2_bag_give_the_same_odometry(shared_data, tmp_path):
    """The first 16 frames of KITTI 00 written to a ROS 2 bag: the same frames as the KITTI
    layout, and the same KISS-ICP poses (one thread, no deskew: KITTI scans are compensated)."""
    try:
        from dlc.slam.odometry import KissOdometry
    except ImportError as err:  # dlc.slam may be mid-reorganisation
        pytest.skip(f"dlc.slam.odometry.KissOdometry not importable: {err}")
    root = shared_data / "kitti00_first16"
    velodyne = sorted((root / "sequences" / "00" / "velodyne").glob("*.bin"))
    times = read_times(root / "sequences" / "00" / "times.txt")
    messages = []
    for path, t in zip(velodyne, times, strict=False):
        stamp = START_NS + round(t * 1e9)
        msg = cloud_msg("sqlite3", stamp, scan_columns(read_scan(path)))
        messages.append(("/velodyne_points", PC2, stamp, msg))
    bag = RosbagSequence(write_bag(tmp_path, "sqlite3", messages))
    kitti = KittiSequence(root, "00")
    assert bag.meta["intensity_scale"] == 1.0
    np.testing.assert_allclose(bag.times, kitti.times - kitti.times[0], atol=1e-9)

    def odometry(seq):
        kiss = KissOdometry(max_num_threads=1, deskew=False)
        return np.stack([kiss.register(f, f.points).pose for f in seq])

    for a, b in zip(bag, kitti, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
    poses = odometry(bag)
    assert np.linalg.norm(poses[-1][:3, 3]) > 8.0  # the car drives ~11 m in these 16 frames
    # to round-off: KISS-ICP's TBB thread cap is process-wide, so after a multi-threaded
    # instance earlier in the session "one thread" no longer fixes the summation order
    np.testing.assert_allclose(poses, odometry(kitti), rtol=0, atol=1e-9)
