"""Local maps from the simulator: consecutive sweeps of a sequence merged into one cloud."""

from __future__ import annotations

import numpy as np

from dlc.geometry.se3 import inverse, transform_points
from dlc.sim.config import to_dict
from dlc.sim.generate import build_trajectory, frame_times, resolve_config, simulate_frame
from dlc.sim.raycast import RayCaster


def local_map(cfg, n_points: int, max_frames: int, threads: int = 2) -> np.ndarray:
    """``float64 (<= n_points, 3)`` local map (m) in the LiDAR frame of its last sweep.

    The noisy sweeps 0, 1, ... of the sequence config ``cfg`` (``scene``, ``sensor``, ``noise``,
    ``seed``, as for :func:`~dlc.sim.generate.generate_sequence`; the scans its velodyne/ files
    would hold) are mapped through the trajectory's world_T_lidar poses into the frame of the
    last one, taking sweeps until they hold ``n_points`` (at least two, at most ``max_frames``),
    then thinned to ``n_points`` by a permutation seeded with ``(seed, 41)``.
    """
    cfg = resolve_config({**to_dict(cfg), "frames": int(max_frames)})
    world, traj, sensor = build_trajectory(cfg)
    times = frame_times(cfg, sensor)
    caster = RayCaster(world.mesh, nthreads=threads)
    scans: list[np.ndarray] = []
    total = 0
    for k, t in enumerate(times):
        if total >= n_points and k >= 2:
            break
        scan = simulate_frame(caster, traj, sensor, cfg, k, float(t))
        scans.append(scan.points[:, :3].astype(np.float64))
        total += len(scan.points)
    poses = traj.poses(times[: len(scans)])
    last_T_world = inverse(poses[-1])
    cloud = np.concatenate([transform_points(last_T_world @ pose, pts)
                            for pose, pts in zip(poses, scans, strict=True)])  # fmt: skip
    rng = np.random.default_rng([int(cfg["seed"]), 41])
    return cloud[rng.permutation(len(cloud))[:n_points]]
