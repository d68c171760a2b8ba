"""Tiny map-quality data shared by tests/test_map_quality.py and tests/test_make_tables.py:
a plane mesh, a map of points on and above it, a trajectory that is not coplanar."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from dlc.io.ply import write_mesh, write_ply

#: world points: 6 on the plane z = 0, 2 at 0.2 m above it (structure), 4 at 1 m (noise)
ON = [[x, y, 0.0] for x in (-10.0, 0.0, 10.0) for y in (-5.0, 5.0)]
NEAR = [[3.0, 4.0, 0.2], [-7.0, 2.0, 0.2]]
ABOVE = [[1.0, 1.0, 1.0], [-4.0, 8.0, 1.0], [12.0, -6.0, 1.0], [0.0, -15.0, 1.0]]
#: by hand, at the 0.3 m threshold: points, noise share (4 of 12 beyond it), mean distance
#: (2 * 0.2 m + 4 * 1 m) / 12, median distance (0 + 0.2 m) / 2
EXPECTED = (12, 4 / 12, 4.4 / 12, 0.1)


def rigid(rotvec_deg: list[float], translation_m: list[float]) -> np.ndarray:
    """``(4, 4)`` transform from a rotation vector (degrees) and a translation (metres)."""
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(rotvec_deg, degrees=True).as_matrix()
    out[:3, 3] = translation_m
    return out


def trajectory() -> np.ndarray:
    """Ground-truth world_T_lidar ``(5, 4, 4)``: identity, then translated along x, y and z
    (not coplanar, so the alignment is unique) and turning 9 deg per pose."""
    steps = [[0, 0, 0], [5, 0, 0], [10, 0, 0], [10, 5, 0.5], [10, 10, 1.0]]
    return np.stack([rigid([0.0, 0.0, 9.0 * i], t) for i, t in enumerate(steps)])


def write_plane(sequence_dir: Path, half_size_m: float = 50.0) -> None:
    """``mesh.ply``: the square ``|x|, |y| <= half_size_m`` of the plane z = 0, two triangles."""
    h = half_size_m
    vertices = np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    sequence_dir.mkdir(parents=True, exist_ok=True)
    write_mesh(sequence_dir / "mesh.ply", vertices, np.array([[0, 1, 2], [0, 2, 3]]), np.zeros(2))


def write_map(run_dir: Path, points: np.ndarray) -> None:
    """``run_dir/map.ply`` with ``points`` ``(N, 3)`` (metres) and zero intensity."""
    run_dir.mkdir(parents=True, exist_ok=True)
    p = np.asarray(points, np.float32)
    zeros = np.zeros(len(p), np.float32)
    write_ply(run_dir / "map.ply", {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2], "intensity": zeros})
