"""Quality of a SLAM run's map (``map.ply``) against the simulator's mesh (``mesh.ply``).

The map (world_T_lidar of the run) is moved into the mesh's world frame (the first LiDAR pose of
the ground truth) by the SE(3) Umeyama alignment of the run's LiDAR positions
(``poses_kitti.txt``, read back through the sequence's ``Tr``) to the ground truth's, the
alignment ATE uses; every map point
then gets its distance to the nearest triangle (Open3D's ``RaycastingScene``). A point farther
than ``noise_distance_m`` from every surface is noise: a reflection ghost behind a glass pane,
a snowflake or raindrop in the air, an outlier. (A return transmitted through glass lies on the
surface behind it and counts as structure, which it is.) Needs no labels, so it scores any map
of a simulated sequence, whichever denoiser made it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from dlc.errors import DataError
from dlc.eval.denoise_metrics import MeshDistance
from dlc.eval.odometry import umeyama_alignment
from dlc.geometry.se3 import transform_points
from dlc.io.frame import Sequence
from dlc.io.kitti import read_pose_matrix_file, read_poses
from dlc.io.ply import read_mesh, read_ply_points

#: metres from the mesh beyond which a map point is noise: several times the simulated range
#: noise (1-3 cm) plus the map's 0.2 m voxels and a few centimetres of residual drift
NOISE_DISTANCE_M = 0.3


@dataclass(frozen=True)
class MapQuality:
    """``noise_share``: fraction of map points farther than the threshold from the mesh;
    ``mean_distance_m`` / ``median_distance_m``: of all map points to the mesh (metres)."""

    points: int
    noise_share: float
    mean_distance_m: float
    median_distance_m: float

    def to_dict(self) -> dict:
        return asdict(self)


def map_quality(run_dir: str | Path, sequence: Sequence,
                noise_distance_m: float = NOISE_DISTANCE_M) -> MapQuality:  # fmt: skip
    """The :class:`MapQuality` of ``run_dir/map.ply`` against the simulated ``sequence``'s
    ``mesh.ply`` (its folder), aligned with its ground-truth poses (world_T_lidar)."""
    run_dir, sequence_dir = Path(run_dir), Path(sequence.path)
    for path in (run_dir / "map.ply", run_dir / "poses_kitti.txt", sequence_dir / "mesh.ply"):
        if not path.is_file():
            raise DataError(path, "missing: map quality needs a run's map and poses and the "
                            "simulator's mesh")  # fmt: skip
    if sequence.poses is None:
        raise DataError(sequence_dir, "no ground-truth poses to align the map with")
    tr = getattr(sequence, "tr", None)
    est_path = run_dir / "poses_kitti.txt"  # the convention of the ground truth's file
    est = read_pose_matrix_file(est_path) if tr is None else read_poses(est_path, tr)
    n = min(len(est), len(sequence.poses))
    if n == 0:
        raise DataError(est_path, "no poses to align the map with")
    align = umeyama_alignment(est[:n, :3, 3], np.asarray(sequence.poses)[:n, :3, 3])
    points = transform_points(align, read_ply_points(run_dir / "map.ply"))[:, :3]
    vertices, triangles, _ = read_mesh(sequence_dir / "mesh.ply")
    dist = MeshDistance(vertices, triangles)(points)
    if len(dist) == 0:
        return MapQuality(0, float("nan"), float("nan"), float("nan"))
    return MapQuality(
        points=int(len(dist)),
        noise_share=float(np.mean(dist > noise_distance_m)),
        mean_distance_m=float(np.mean(dist)),
        median_distance_m=float(np.median(dist)),
    )
