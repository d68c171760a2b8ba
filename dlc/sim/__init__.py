"""Synthetic noisy-LiDAR worlds (``scripts/make_synthetic.py``, ``python -m``-free API here).

What a generated sequence contains (KITTI layout, written through :mod:`dlc.io.kitti`)::

    ROOT/sequences/XX/velodyne/NNNNNN.bin    noisy scan, float32 (N, 4) x y z intensity
    ROOT/sequences/XX/labels/NNNNNN.label    uint32 (N,): bits 0-15 noise label
                                             (0 clean, 1 ghost, 2 outlier, 3 mixed; dlc.io.labels),
                                             bits 16-23 material of the first surface on the ray
                                             (dlc.sim.materials), bits 24-31 the effect
                                             (dlc.sim.noise.EFFECTS: reflection, transmission, ...)
    ROOT/sequences/XX/clean/NNNNNN.bin       noise-free returns, float32 (M, 4), M >= N (below)
    ROOT/sequences/XX/timestamps/NNNNNN.bin  float64 (N,), s after the frame time (0 .. 0.1)
    ROOT/sequences/XX/calib.txt              Tr = dlc.sim.generate.TR (KITTI-like, orthonormal)
    ROOT/sequences/XX/times.txt              frame times, 10 Hz from 0
    ROOT/sequences/XX/imu.txt                t wx wy wz ax ay az, LiDAR frame, >= 100 Hz,
                                             white noise + bias (+ random walk), gravity included
    ROOT/sequences/XX/gps.txt                t x y z, noisy, world frame (1 Hz)
    ROOT/sequences/XX/mesh.ply               the scene, world frame, uint8 material per face
    ROOT/sequences/XX/overview.png           top-down mesh, trajectory, revisits
    ROOT/sequences/XX/scan_labels.png        the middle frame coloured by noise label
    ROOT/sequences/XX/meta.yaml              scene, sensor, seed, noise parameters, stats
                                             (``complete: true``, config fingerprint)
    ROOT/poses/XX.txt                        ground truth via write_poses(…, Tr) (camera frame)

Conventions:

- **Frames.** The world frame is the LiDAR frame at frame 0 (so ``poses[0]`` is the identity,
  like KITTI); the mesh is written in it. Frame ``k`` is the sweep that *starts* at
  ``times[k]``; its pose is the LiDAR pose at that time. With ``motion_distortion`` (default)
  every ray is cast from the pose at its own time ``times[k] + timestamps[i]`` (what the sensor
  sees depends on its motion during the sweep), and the point is then expressed in the frame of
  the pose at ``times[k]``: the scans are **motion-compensated**, as from a driver that deskews
  with a good trajectory (``meta.yaml: points_motion_compensated: true``; the odometry's
  ``deskew=auto`` therefore does not deskew them again). Mapping any point through
  ``poses[k]`` lands on the mesh. Without it, all rays leave from ``poses[k]``.
- **clean/ vs velodyne/.** Row ``i < N`` of ``clean/NNNNNN.bin`` is the noise-free
  first-surface return (the true point where the ray met the first surface, noise-free
  intensity) of the *same ray* that produced row ``i`` of the noisy scan. Hence where
  ``label == 0`` the two rows differ only by range noise along the ray; for a ghost (label 1)
  the clean row is the glass point and the noisy one lies farther along the ray; for an
  outlier (2) the noisy point lies in front of the clean one; for a mixed pixel (3) it lies
  between the clean range and the neighbouring ray's range. Rows ``N..M-1`` of clean/ are the
  rays that hit a surface but returned nothing in the noisy scan (dropout, absorbed glass
  echoes), so clean/ holds every first-surface hit of the sweep.
- **Atomic-ish writes.** A sequence is built in ``ROOT/.partial/XX`` (meta.yaml last) and
  moved to ``sequences/XX`` when complete; a killed run leaves only ``.partial`` (cleared on
  the next run). Complete sequences with the same config fingerprint are skipped unless
  ``overwrite=true``; a changed config regenerates them.
- **Determinism.** Everything is drawn from ``numpy`` generators seeded by ``(seed, purpose,
  frame)``: the same config gives byte-identical files (PNGs included).

Python API: :func:`generate_sequence`, :func:`generate_suite`, :func:`base_config`,
:func:`build_trajectory` (world + trajectory without ray casting), :func:`local_map` (sweeps
merged into one cloud, e.g. for benchmarks).
"""

from dlc.sim.config import base_config, load_option, sequence_config
from dlc.sim.generate import (
    TR,
    build_trajectory,
    build_world,
    generate_sequence,
    generate_suite,
    is_complete,
)  # fmt: skip
from dlc.sim.local_maps import local_map
from dlc.sim.revisits import find_revisits

__all__ = [
    "TR",
    "base_config",
    "build_trajectory",
    "build_world",
    "find_revisits",
    "generate_sequence",
    "generate_suite",
    "is_complete",
    "load_option",
    "local_map",
    "sequence_config",
]
