"""PLY / PCD / generic folder / Paris-rue-Madame readers."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from dlc.errors import DataError
from dlc.io import GenericFolderSequence, ParisRueMadame
from dlc.io import kitti as K
from dlc.io.paris import write_paris_ply
from dlc.io.pcd import read_pcd_points, write_pcd
from dlc.io.ply import read_mesh, read_ply, read_ply_points, write_mesh, write_ply

RNG = np.random.default_rng(1)


@pytest.mark.parametrize("binary", [True, False])
def test_ply_roundtrip_named_columns(tmp_path, binary):
    cols = {
        "x": RNG.normal(size=50).astype(np.float32),
        "y": RNG.normal(size=50).astype(np.float64),
        "label": RNG.integers(0, 1000, 50).astype(np.int32),
        "flag": RNG.integers(0, 255, 50).astype(np.uint8),
    }
    write_ply(tmp_path / "a.ply", cols, binary=binary)
    back = read_ply(tmp_path / "a.ply")["vertex"]
    for key, values in cols.items():
        assert back[key].dtype == values.dtype
        np.testing.assert_array_equal(back[key], values)


@pytest.mark.parametrize("binary", [True, False])
def test_mesh_roundtrip_and_open3d_reads_it(tmp_path, binary):
    box = o3d.geometry.TriangleMesh.create_box(2.0, 3.0, 4.0)
    vertices, triangles = np.asarray(box.vertices), np.asarray(box.triangles)
    materials = np.arange(len(triangles)) % 4
    path = tmp_path / "mesh.ply"
    if binary:
        write_mesh(path, vertices, triangles, materials)
    else:
        write_ply(
            path,
            {"x": vertices[:, 0], "y": vertices[:, 1], "z": vertices[:, 2]},
            {"vertex_indices": triangles.astype(np.int32), "material": materials.astype(np.uint8)},
            binary=False,
        )
    v, t, m = read_mesh(path)
    np.testing.assert_array_equal(v, vertices)
    np.testing.assert_array_equal(t, triangles)
    np.testing.assert_array_equal(m, materials)
    mesh = o3d.io.read_triangle_mesh(str(path))
    assert len(mesh.triangles) == len(triangles)
    np.testing.assert_allclose(mesh.get_surface_area(), box.get_surface_area())


def test_open3d_written_ply_and_pcd_are_read(tmp_path):
    xyz = RNG.normal(size=(30, 3))
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    o3d.io.write_point_cloud(str(tmp_path / "c.ply"), cloud)
    o3d.io.write_point_cloud(str(tmp_path / "c.pcd"), cloud)
    np.testing.assert_allclose(read_ply_points(tmp_path / "c.ply")[:, :3], xyz, atol=1e-6)
    np.testing.assert_allclose(read_pcd_points(tmp_path / "c.pcd")[:, :3], xyz, atol=1e-6)
    compressed = o3d.t.geometry.PointCloud(o3d.core.Tensor(xyz.astype(np.float32)))
    compressed.point.intensity = o3d.core.Tensor(np.arange(30, dtype=np.float32)[:, None])
    o3d.t.io.write_point_cloud(str(tmp_path / "z.pcd"), compressed, compressed=True)
    back = read_pcd_points(tmp_path / "z.pcd")
    np.testing.assert_allclose(back[:, :3], xyz, atol=1e-6)
    np.testing.assert_allclose(back[:, 3], np.arange(30))


def test_pcd_roundtrip_with_intensity(tmp_path):
    scan = RNG.normal(size=(40, 4)).astype(np.float32)
    write_pcd(tmp_path / "s.pcd", scan)
    np.testing.assert_array_equal(read_pcd_points(tmp_path / "s.pcd"), scan)


def test_bad_ply_and_pcd(tmp_path):
    (tmp_path / "x.ply").write_text("hello\n")
    with pytest.raises(DataError, match="not a PLY file"):
        read_ply(tmp_path / "x.ply")
    write_ply(tmp_path / "t.ply", {"x": np.zeros(100, np.float32)})
    data = (tmp_path / "t.ply").read_bytes()
    (tmp_path / "t.ply").write_bytes(data[:-40])
    with pytest.raises(DataError, match="truncated"):
        read_ply(tmp_path / "t.ply")
    write_ply(tmp_path / "noz.ply", {"x": np.zeros(3), "y": np.zeros(3)})
    with pytest.raises(DataError, match="no 'z' property"):
        read_ply_points(tmp_path / "noz.ply")
    (tmp_path / "b.pcd").write_text("VERSION 0.7\nFIELDS x y\n")
    with pytest.raises(DataError, match="no DATA line"):
        read_pcd_points(tmp_path / "b.pcd")


def test_generic_folder_natural_sort_mixed_types(tmp_path):
    """Natural order over .bin / .pcd / .ply; their 0-255 intensities divided by the inferred
    255 (dlc.io.intensity) whatever the file type."""
    scans = [
        np.c_[RNG.normal(size=(20 + i, 3)), RNG.integers(0, 256, 20 + i)].astype(np.float32)
        for i in range(12)
    ]
    for i, scan in enumerate(scans):
        name = f"scan{i}"
        if i % 3 == 0:
            K.write_scan(tmp_path / f"{name}.bin", scan)
        elif i % 3 == 1:
            write_pcd(tmp_path / f"{name}.pcd", scan)
        else:
            write_ply(
                tmp_path / f"{name}.ply",
                {"x": scan[:, 0], "y": scan[:, 1], "z": scan[:, 2], "intensity": scan[:, 3]},
            )
    (tmp_path / "notes.txt").write_text("ignored")
    poses = np.tile(np.eye(4), (12, 1, 1))
    poses[:, 0, 3] = np.arange(12)
    K.write_pose_matrix_file(tmp_path / "poses.kitti", poses)
    seq = GenericFolderSequence(tmp_path, poses=tmp_path / "poses.kitti")
    assert len(seq) == 12
    assert [p.name for p in seq.scan_paths[:3]] == ["scan0.bin", "scan1.pcd", "scan2.ply"]
    assert seq.scan_paths[10].name == "scan10.pcd"  # natural order, not scan1, scan10, scan11
    assert seq.meta["intensity_scale"] == 255.0
    for i in (0, 1, 2, 10):
        np.testing.assert_array_equal(seq[i].points[:, :3], scans[i][:, :3])
        np.testing.assert_allclose(seq[i].points[:, 3], scans[i][:, 3] / 255, rtol=1e-6)
    np.testing.assert_array_equal(seq.poses, poses)
    assert seq[3].time == pytest.approx(0.3)


def test_generic_folder_tum_poses_and_errors(tmp_path):
    for i in range(3):
        K.write_scan(tmp_path / f"{i}.bin", RNG.normal(size=(5, 4)).astype(np.float32))
    (tmp_path / "gt.tum").write_text("".join(f"{10 + 0.5 * i} {i} 0 0 0 0 0 1\n" for i in range(3)))
    seq = GenericFolderSequence(tmp_path, poses=tmp_path / "gt.tum")
    np.testing.assert_allclose(seq.poses[:, 0, 3], [0, 1, 2])
    np.testing.assert_allclose(seq.times, [0, 0.5, 1.0])
    (tmp_path / "short.tum").write_text("0 0 0 0 0 0 0 1\n")
    with pytest.raises(DataError, match="pose file has 1 entries but there are 3 scans"):
        GenericFolderSequence(tmp_path, poses=tmp_path / "short.tum")
    with pytest.raises(DataError, match="scan folder does not exist"):
        GenericFolderSequence(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match="no scans"):
        GenericFolderSequence(tmp_path / "empty")


def test_paris_rue_madame_tiles(tmp_path):
    # A small cloud in exactly the dataset's layout: float32 x y z reflectance, int32 label class.
    n = 20_000
    xyz = np.column_stack(
        [RNG.uniform(0, 60, n) + 100.0, RNG.uniform(0, 20, n) - 50.0, RNG.uniform(0, 5, n)]
    )
    refl = RNG.uniform(0, 1, n)
    label = RNG.integers(0, 50, n)
    cls = RNG.integers(0, 20, n)
    path = tmp_path / "GT_Madame1_2.ply"
    write_paris_ply(path, xyz, refl, label, cls)
    header = path.read_bytes()[:400].decode("ascii", "replace")
    for line in (
        "property float x",
        "property float reflectance",
        "property int label",
        "property int class",
        "format binary_little_endian 1.0",
    ):
        assert line in header
    cloud = ParisRueMadame(path, chunk_points=3000)
    assert len(cloud) == n
    patches = list(cloud.tiles(tile_size_m=20.0, min_points=100))
    assert len(patches) == 3
    assert sum(len(p.points) for p in patches) == n
    for p in patches:
        assert np.abs(p.points[:, :2]).max() <= 10.0 + 1e-3  # centred on its tile
        assert p.label.dtype == np.int32 and len(p.cls) == len(p.points)
    # Together the patches are exactly the file's points (with their labels), each once.
    world = np.concatenate([p.points[:, :3].astype(np.float64) + p.origin for p in patches])
    labels = np.concatenate([p.label for p in patches])
    order_a = np.lexsort(world.T[::-1])
    xyz32 = xyz.astype(np.float32).astype(np.float64)
    order_b = np.lexsort(xyz32.T[::-1])
    np.testing.assert_allclose(world[order_a], xyz32[order_b], atol=1e-4)
    np.testing.assert_array_equal(labels[order_a], label[order_b])
    bad = tmp_path / "bad.ply"
    write_ply(bad, {"x": np.zeros(3, np.float32)})
    with pytest.raises(DataError, match="not a Paris-rue-Madame PLY"):
        ParisRueMadame(bad)
