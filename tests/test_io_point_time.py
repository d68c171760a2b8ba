"""Per-point times from scan files (dlc.io.point_time, dataset=generic): the drivers' field
conventions decided without a header stamp, PCD / PLY folders against the KITTI layout of the
same scans, and the errors a user can cause."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from slam_fixtures import tiny_synthetic

from dlc.errors import DataError
from dlc.io import GenericFolderSequence, KittiSequence
from dlc.io.ply import write_ply
from dlc.io.point_time import PointTimeRule, detect_point_time

EPOCH_S = 1_700_000_000.0
SWEEP = np.linspace(0.0, 0.1, 1001)  # one 0.1 s sweep, seconds from its first point


@pytest.mark.parametrize(
    "values, unit, absolute",
    [
        ((SWEEP * 1e9).astype(np.uint32), "ns", False),  # Ouster t, Livox offset_time
        ((SWEEP - 0.1).astype(np.float32), "s", False),  # Velodyne time, before the stamp
        (EPOCH_S + SWEEP, "s", True),  # Hesai timestamp (float64 s, absolute)
        (EPOCH_S * 1e9 + SWEEP * 1e9, "ns", True),  # livox_ros_driver2 timestamp (float64 ns)
        ((EPOCH_S * 1e9 + SWEEP * 1e9).astype(np.int64), "ns", True),  # int64 ns, absolute
    ],
)
def test_file_time_fields_without_a_stamp(values, unit, absolute):
    rule = detect_point_time(values, "t", None, "scan.pcd", "first scan")
    assert (rule.unit, rule.absolute) == (unit, absolute)
    offsets = rule.offsets(values, None)
    expected = SWEEP - 0.1 if values.dtype == np.float32 else SWEEP
    np.testing.assert_allclose(offsets, expected, atol=1e-6)  # float64 epoch ns: ~0.2 us


def test_a_time_field_that_fits_no_rule_names_the_fix():
    """5 s in nanoseconds (or 5e9 s): no sweep is that long, whichever the unit."""
    with pytest.raises(DataError, match="time_field=none"):
        detect_point_time(np.linspace(0.0, 5e9, 100), "time", None, "scan.pcd", "first scan")


def test_the_stamped_rule_is_unchanged():
    """ROS messages: the header stamp decides the reference (absolute ns around it)."""
    stamp = 1_700_000_000_123_456_789
    values = stamp + (SWEEP * 1e9).round().astype(np.int64)
    rule = detect_point_time(values, "timestamp", stamp, "drive.bag", "/points")
    assert rule == PointTimeRule("timestamp", "ns", absolute=True)
    np.testing.assert_allclose(rule.offsets(values, stamp), SWEEP, atol=1e-9)


def write_pcd_with_time(path, points: np.ndarray, stamps_ns: np.ndarray) -> None:
    """A binary PCD as drivers export it: x y z float32, intensity float32, t uint32 ns."""
    rows = np.zeros(
        len(points), [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("t", "<u4")]
    )
    for i, name in enumerate(("x", "y", "z", "intensity")):
        rows[name] = points[:, i]
    rows["t"] = stamps_ns
    header = (
        "VERSION 0.7\nFIELDS x y z intensity t\nSIZE 4 4 4 4 4\nTYPE F F F F U\nCOUNT 1 1 1 1 1\n"
        f"WIDTH {len(rows)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(rows)}\nDATA binary\n"
    )
    path.write_bytes(header.encode() + rows.tobytes())


@pytest.fixture
def pcd_folder(tmp_path):
    """The tiny simulated sequence's first 6 scans as PCD files with their per-point times."""
    kitti = KittiSequence(tiny_synthetic(tmp_path), "00")
    folder = tmp_path / "pcd"
    folder.mkdir()
    frames = [kitti[i] for i in range(6)]
    for f in frames:
        write_pcd_with_time(folder / f"{f.index:06d}.pcd", f.points, np.round(f.timestamps * 1e9))
    return folder, kitti, frames


def test_a_pcd_folder_carries_the_per_point_times(pcd_folder):
    folder, _, frames = pcd_folder
    seq = GenericFolderSequence(folder, intensity_scale=1)
    assert seq.meta["point_time"] == {"field": "t", "unit": "ns", "reference": "relative"}
    for a, b in zip(seq, frames, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_allclose(a.timestamps, b.timestamps, atol=1e-9)
    assert GenericFolderSequence(folder, intensity_scale=1, time_field="none")[0].timestamps is None


def test_a_pcd_folder_deskews_as_the_kitti_layout_does(pcd_folder):
    """With deskewing on, the PCD folder and the KITTI layout of the same scans give the same
    KISS-ICP poses: the per-point times reach the odometry."""
    from dlc.slam.odometry import KissOdometry

    folder, _, frames = pcd_folder

    def odometry(seq):
        kiss = KissOdometry(max_num_threads=1, deskew=True)
        return np.stack([kiss.register(f, f.points).pose for f in seq])

    generic = GenericFolderSequence(folder, intensity_scale=1)
    np.testing.assert_allclose(odometry(generic), odometry(frames), rtol=0, atol=1e-6)
    undeskewed = KissOdometry(max_num_threads=1, deskew=False)
    plain = np.stack([undeskewed.register(f, f.points).pose for f in frames])
    assert not np.allclose(plain, odometry(frames), atol=1e-6)  # the times do change the poses


def test_a_ply_folder_with_absolute_times_counts_from_the_first_point(tmp_path):
    rng = np.random.default_rng(0)
    folder = tmp_path / "ply"
    folder.mkdir()
    for i in range(2):
        xyz = rng.uniform(-20, 20, (500, 3)).astype(np.float32)
        stamps = EPOCH_S + 0.1 * i + np.sort(rng.uniform(0, 0.1, 500))
        write_ply(folder / f"scan{i}.ply", {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                            "timestamp": stamps})  # fmt: skip
    seq = GenericFolderSequence(folder)
    assert seq.meta["point_time"]["reference"] == "absolute"
    for frame in seq:
        assert frame.timestamps.min() == 0.0 and 0.09 < frame.timestamps.max() <= 0.1


def test_dropped_rows_take_their_times_along(pcd_folder, tmp_path):
    """Organised clouds mark missing returns with NaN: by default their rows are dropped with
    their times, one warning for the whole folder; nonfinite=raise stops instead."""
    folder, _, frames = pcd_folder
    for f in frames[:2]:
        points = f.points.copy()
        points[::7, 0] = np.nan
        write_pcd_with_time(folder / f"{f.index:06d}.pcd", points, np.round(f.timestamps * 1e9))
    seq = GenericFolderSequence(folder, intensity_scale=1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        read = [seq[0], seq[1]]
    assert len([w for w in caught if "NaN/inf" in str(w.message)]) == 1
    for frame, original in zip(read, frames, strict=False):
        keep = np.arange(len(original.points)) % 7 != 0
        np.testing.assert_array_equal(frame.points, original.points[keep])
        np.testing.assert_allclose(frame.timestamps, original.timestamps[keep], atol=1e-9)
    with pytest.raises(DataError, match="nonfinite=drop"):
        GenericFolderSequence(folder, intensity_scale=1, nonfinite="raise")[0]


def test_a_missing_time_field_is_named(pcd_folder):
    folder, _, _ = pcd_folder
    with pytest.raises(DataError, match=r"no per-point field 'stamp' \(fields: \[.*'t'"):
        GenericFolderSequence(folder, time_field="stamp")


def test_a_compressed_pcd_keeps_its_time_field(tmp_path):
    """binary_compressed (read through Open3D): the custom ``t`` attribute survives."""
    import open3d as o3d

    folder = tmp_path / "lzf"
    folder.mkdir()
    rng = np.random.default_rng(1)
    cloud = o3d.t.geometry.PointCloud()
    cloud.point.positions = o3d.core.Tensor(rng.uniform(-20, 20, (400, 3)).astype(np.float32))
    cloud.point.intensity = o3d.core.Tensor(rng.uniform(0, 1, (400, 1)).astype(np.float32))
    stamps_ns = np.sort(rng.integers(0, 100_000_000, 400)).astype(np.uint32)
    cloud.point["t"] = o3d.core.Tensor(stamps_ns.reshape(-1, 1))
    o3d.t.io.write_point_cloud(str(folder / "000000.pcd"), cloud, compressed=True)
    assert b"binary_compressed" in (folder / "000000.pcd").read_bytes()[:400]
    frame = GenericFolderSequence(folder, intensity_scale=1)[0]
    np.testing.assert_allclose(frame.timestamps, stamps_ns * 1e-9, atol=1e-12)
