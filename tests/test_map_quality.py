"""dlc.eval.map_quality on a plane mesh: noise share and distances against values by hand."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from map_fixtures import ABOVE, EXPECTED, NEAR, ON, rigid, trajectory, write_map, write_plane

from dlc.errors import DataError
from dlc.eval.map_quality import NOISE_DISTANCE_M, map_quality
from dlc.geometry.se3 import transform_points
from dlc.io.kitti import write_pose_matrix_file, write_poses


def sequence(path, poses, tr=None) -> SimpleNamespace:
    """What map_quality reads of a sequence: its folder, ground truth (world_T_lidar), Tr."""
    return SimpleNamespace(path=path, poses=poses, tr=tr)


@pytest.mark.parametrize(
    "est_T_world",
    [np.eye(4), rigid([10.0, -5.0, 30.0], [5.0, -3.0, 2.0])],
    ids=["identity", "rotated-translated"],
)
def test_noise_share_and_distances_by_hand(tmp_path, est_T_world):
    """The run's frame is the world moved by ``est_T_world``: its map and poses move with it
    and the alignment to ground truth undoes it (with identity the map is already in place)."""
    gt = trajectory()
    write_map(tmp_path / "run", transform_points(est_T_world, np.array(ON + NEAR + ABOVE)))
    write_pose_matrix_file(tmp_path / "run" / "poses_kitti.txt", est_T_world[None] @ gt)
    write_plane(tmp_path)
    q = map_quality(tmp_path / "run", sequence(tmp_path, gt))
    assert NOISE_DISTANCE_M == 0.3  # EXPECTED counts the 0.2 m points as structure
    assert q.points == EXPECTED[0]
    assert q.noise_share == pytest.approx(EXPECTED[1])
    assert q.mean_distance_m == pytest.approx(EXPECTED[2], abs=1e-4)
    assert q.median_distance_m == pytest.approx(EXPECTED[3], abs=1e-4)


def test_every_point_off_the_mesh_and_the_threshold(tmp_path):
    """A map 2 m above the plane with poses equal to ground truth (no alignment to undo):
    every point is noise at the default threshold and none at 2.5 m."""
    gt = trajectory()
    write_map(tmp_path / "run", np.array(ON) + [0.0, 0.0, 2.0])
    write_pose_matrix_file(tmp_path / "run" / "poses_kitti.txt", gt)
    write_plane(tmp_path)
    q = map_quality(tmp_path / "run", sequence(tmp_path, gt))
    assert q.noise_share == 1.0 and q.mean_distance_m == pytest.approx(2.0, abs=1e-4)
    seq = sequence(tmp_path, gt)
    assert map_quality(tmp_path / "run", seq, noise_distance_m=2.5).noise_share == 0.0


def test_missing_mesh_names_the_file(tmp_path):
    write_map(tmp_path / "run", np.array(ON))
    write_pose_matrix_file(tmp_path / "run" / "poses_kitti.txt", trajectory())
    with pytest.raises(DataError, match="mesh.ply"):
        map_quality(tmp_path / "run", sequence(tmp_path, trajectory()))


def test_kitti_layout_run_is_read_back_through_tr(tmp_path):
    """A KITTI-layout run writes poses_kitti.txt in the camera frame (via Tr) while its map and
    the mesh are in the LiDAR frame: read back through Tr, the alignment is the identity and the
    figures are those of a run written in the LiDAR frame."""
    gt = trajectory()
    tr = rigid([90.0, -90.0, 0.0], [0.27, 0.0, -0.08])  # a camera-to-LiDAR-like rotation
    write_map(tmp_path / "run", np.array(ON + NEAR + ABOVE))
    write_poses(tmp_path / "run" / "poses_kitti.txt", gt, tr)
    write_plane(tmp_path)
    q = map_quality(tmp_path / "run", sequence(tmp_path, gt, tr))
    assert q.points == EXPECTED[0] and q.noise_share == pytest.approx(EXPECTED[1])
    assert q.mean_distance_m == pytest.approx(EXPECTED[2], abs=1e-4)
