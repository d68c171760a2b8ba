"""Generate sequences and suites on disk (KITTI layout, see :mod:`dlc.sim`)."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import yaml
from hydra.utils import instantiate
from tqdm import tqdm

from dlc.errors import ConfigError
from dlc.geometry.se3 import inverse, transform_points
from dlc.io.kitti import (
    sequence_name,
    write_calib,
    write_imu,
    write_labels,
    write_point_timestamps,
    write_poses,
    write_scan,
    write_times,
)  # fmt: skip
from dlc.io.labels import NAMES, noise_label
from dlc.io.ply import write_mesh
from dlc.sim import noise as nz
from dlc.sim import plots
from dlc.sim.config import fingerprint, load_option, sequence_config, to_dict
from dlc.sim.raycast import RayCaster
from dlc.sim.revisits import CROSSING, OPPOSITE, SAME, Revisits, find_revisits
from dlc.sim.scan import Scan, simulate_scan
from dlc.sim.sensors import Sensor
from dlc.sim.trajectory import Trajectory, make_trajectory
from dlc.sim.worlds.base import World

#: KITTI-like cam0_T_lidar: camera axes (x right, y down, z forward) from the LiDAR's
#: (x forward, y left, z up), camera 8 cm below and 27 cm behind the LiDAR. Exactly orthonormal,
#: so pose files round-trip through write_poses/read_poses.
TR = np.array([[0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, -0.08], [1.0, 0.0, 0.0, -0.27],
               [0.0, 0.0, 0.0, 1.0]])  # fmt: skip

IMU_DEFAULTS = {"rate_hz": 100.0, "gyro_noise": 1.7e-4, "accel_noise": 2.0e-3, "gyro_bias": 2e-3,
                "accel_bias": 0.03, "gyro_bias_walk": 2e-5, "accel_bias_walk": 3e-3}  # fmt: skip
GPS_DEFAULTS = {"enabled": True, "rate_hz": 1.0, "sigma_xy_m": 0.5, "sigma_z_m": 1.0}


def build_world(cfg: dict) -> World:
    """Instantiate the scene config (``_target_`` = a world builder) with the sequence seed."""
    scene = dict(cfg["scene"])
    return instantiate(scene, seed=int(cfg["seed"]), _convert_="all")


def build_trajectory(cfg: dict, world: World | None = None) -> tuple[World, Trajectory, Sensor]:
    """World, trajectory (long enough for ``frames`` sweeps) and sensor of a sequence config;
    cheap (no ray casting), e.g. for checking loop structure."""
    world = world or build_world(cfg)
    sensor = Sensor(cfg["sensor"])
    seed, route = int(cfg["seed"]), cfg.get("route")
    if str(cfg["frames"]) == "route":  # as many frames as it takes to drive the route
        traj = make_trajectory(world.grid, world.drive, None, seed, route)
        cfg["frames"] = int((traj.duration - 1.0 - sensor.period) * sensor.rate_hz)
    else:
        duration = int(cfg["frames"]) / sensor.rate_hz + sensor.period
        traj = make_trajectory(world.grid, world.drive, duration, seed, route)
    return world, traj, sensor


def frame_times(cfg: dict, sensor: Sensor) -> np.ndarray:
    """Frame (sweep start) times, s; call after :func:`build_trajectory` (resolves ``route``)."""
    return np.arange(int(cfg["frames"])) / sensor.rate_hz


def is_complete(seq_dir: Path, cfg: dict | str | None = None) -> bool:
    """True when ``seq_dir/meta.yaml`` exists (written last), marks the sequence complete and,
    when ``cfg`` (a config or its :func:`fingerprint`) is given, came from the same config."""
    meta_path = seq_dir / "meta.yaml"
    if not meta_path.is_file():
        return False
    try:
        meta = yaml.safe_load(meta_path.read_text()) or {}
    except yaml.YAMLError:
        return False
    if not meta.get("complete"):
        return False
    if cfg is None:
        return True
    return meta.get("fingerprint") == (cfg if isinstance(cfg, str) else fingerprint(cfg))


def _label_fractions(counts: np.ndarray) -> dict:
    total = max(int(counts.sum()), 1)
    return {NAMES[k]: round(float(counts[k]) / total, 5) for k in sorted(NAMES)}


def resolve_config(cfg) -> dict:
    """Plain copy of a sequence config with the noise, IMU and GPS defaults filled in."""
    cfg = to_dict(cfg)
    cfg["noise"] = nz.merge_defaults(cfg.get("noise"))
    cfg["imu"] = {**IMU_DEFAULTS, **(cfg.get("imu") or {})}
    cfg["gps"] = {**GPS_DEFAULTS, **(cfg.get("gps") or {})}
    cfg.setdefault("motion_distortion", True)
    if str(cfg.get("frames")) != "route" and int(cfg.get("frames") or 0) < 1:
        raise ConfigError(f"frames must be >= 1 or 'route', got {cfg.get('frames')}")
    return cfg


def _fresh_partial(root: Path, name: str) -> Path:
    """An empty ``ROOT/.partial/XX`` with the per-frame folders (outside sequences/, so no reader
    ever sees a sequence being written)."""
    tmp = root / ".partial" / name
    shutil.rmtree(tmp, ignore_errors=True)
    for sub in ("velodyne", "labels", "clean", "timestamps"):
        (tmp / sub).mkdir(parents=True)
    return tmp


def _write_static(tmp: Path, cfg: dict, world: World, traj: Trajectory,
                  times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Write mesh.ply, calib.txt, times.txt, imu.txt and gps.txt; returns the world_T_lidar
    poses at ``times`` and the mesh vertices, both in the world frame (first LiDAR pose)."""
    poses_mesh = traj.poses(times)
    world_T_mesh = inverse(poses_mesh[0])  # world frame := first LiDAR pose (KITTI convention)
    poses = world_T_mesh[None] @ poses_mesh
    vertices = transform_points(world_T_mesh, world.mesh.vertices)
    write_mesh(tmp / "mesh.ply", vertices, world.mesh.triangles, world.mesh.materials)
    write_calib(tmp / "calib.txt", TR)
    write_times(tmp / "times.txt", times)
    rng_imu = np.random.default_rng([int(cfg["seed"]), 21])
    imu = traj.imu(**{k: v for k, v in cfg["imu"].items() if k != "rate_hz"},
                   rate_hz=cfg["imu"]["rate_hz"], rng=rng_imu)  # fmt: skip
    write_imu(tmp / "imu.txt", imu)
    if cfg["gps"]["enabled"]:
        _write_gps(tmp / "gps.txt", traj, world_T_mesh, cfg["gps"], int(cfg["seed"]))
    return poses, vertices


def simulate_frame(caster: RayCaster, traj: Trajectory, sensor: Sensor, cfg: dict, k: int,
                   t: float) -> Scan:  # fmt: skip
    """Frame ``k`` (sweep start ``t``, s) of a resolved sequence config, with its own generator
    ``(seed, 7, k)``: the scan that velodyne/NNNNNN.bin of the sequence holds."""
    rng = np.random.default_rng([int(cfg["seed"]), 7, k])
    return simulate_scan(caster, traj, sensor, cfg["noise"], t, rng,
                         distortion=bool(cfg["motion_distortion"]))  # fmt: skip


def _write_frames(tmp: Path, cfg: dict, name: str, world: World, traj: Trajectory,
                  sensor: Sensor, times: np.ndarray, progress: bool,
                  threads: int) -> tuple[np.ndarray, list[int]]:  # fmt: skip
    """Simulate and write every frame (and scan_labels.png of the middle one); returns the
    noise-label counts (dlc.io.labels.NAMES order) and the points per frame."""
    caster = RayCaster(world.mesh, nthreads=threads)
    counts = np.zeros(len(NAMES), np.int64)
    n_points = []
    mid = len(times) // 2
    bar = tqdm(total=len(times), desc=f"{name} {world.name}/{sensor.name}", unit="frame",
               disable=not progress, leave=False)  # fmt: skip
    for k, t in enumerate(times):
        scan = simulate_frame(caster, traj, sensor, cfg, k, float(t))
        stem = f"{k:06d}"
        write_scan(tmp / "velodyne" / f"{stem}.bin", scan.points)
        write_labels(tmp / "labels" / f"{stem}.label", scan.labels)
        write_scan(tmp / "clean" / f"{stem}.bin", scan.clean)
        write_point_timestamps(tmp / "timestamps" / f"{stem}.bin", scan.timestamps)
        counts += np.bincount(noise_label(scan.labels), minlength=len(NAMES))[: len(NAMES)]
        n_points.append(len(scan.points))
        if k == mid:
            plots.scan_labels(tmp / "scan_labels.png", scan.points, scan.labels,
                              f"{name} frame {k} ({world.name}, {sensor.name})")  # fmt: skip
        bar.update()
    bar.close()
    return counts, n_points


def _stats(poses: np.ndarray, times: np.ndarray, sensor: Sensor, rev: Revisits,
           counts: np.ndarray, n_points: list[int]) -> dict:  # fmt: skip
    """The ``stats`` of meta.yaml: sizes, label fractions, path length (m), revisits."""
    path_len = float(np.sum(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)))
    kinds = {"same": SAME, "opposite": OPPOSITE, "crossing": CROSSING}
    return {
        "frames": len(times),
        "points_per_frame": round(float(np.mean(n_points)), 1),
        "label_fractions": _label_fractions(counts),
        "path_length_m": round(path_len, 1),
        "duration_s": round(float(times[-1] + sensor.period), 2),
        "revisit_frames": {key: rev.frames(kind) for key, kind in kinds.items()},
        "revisit_events": {key: rev.events(kind) for key, kind in kinds.items()},
    }


#: meta.yaml ``conventions``: how to read the files of a sequence.
CONVENTIONS = {
    "points": "sensor frame at the frame time (scan start); per-point timestamps in "
    "timestamps/ are seconds after it",
    "clean": "row i < len(velodyne) is the noise-free first-surface return of the same ray "
    "as velodyne row i; later rows are rays that hit but were dropped",
    "labels": "bits 0-15 noise label (0 clean, 1 ghost, 2 outlier, 3 mixed, 4 weather), "
    "bits 16-23 material of the first surface, bits 24-31 effect (dlc.sim.noise.EFFECTS)",
    "poses": "poses/XX.txt via dlc.io.kitti.write_poses with Tr of calib.txt; world = "
    "first LiDAR pose; mesh.ply in the same world frame",
}


def _meta(cfg: dict, name: str, world: World, traj: Trajectory, sensor: Sensor, fp: str,
          stats: dict) -> dict:  # fmt: skip
    """meta.yaml of a complete sequence (key order is the file's)."""
    return {
        "complete": True,
        "generator": "dlc.sim",
        "sequence": name,
        "scene": world.name,
        "sensor": sensor.name,
        "seed": int(cfg["seed"]),
        "frames": stats["frames"],
        "route": [list(map(int, n)) for n in traj.route],
        "motion_distortion": bool(cfg["motion_distortion"]),
        "points_motion_compensated": True,
        "conventions": CONVENTIONS,
        "materials": {"0": "diffuse", "1": "glass", "2": "foliage", "3": "ground"},
        "scene_config": cfg["scene"],
        "sensor_config": cfg["sensor"],
        "noise": cfg["noise"],
        "imu": cfg["imu"],
        "gps": cfg["gps"],
        "fingerprint": fp,
        "stats": stats,
    }


def _publish(tmp: Path, root: Path, seq_dir: Path, name: str, poses: np.ndarray,
             meta: dict) -> None:  # fmt: skip
    """Write meta.yaml (last) and poses/XX.txt, then move the sequence into place."""
    (tmp / "meta.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    (root / "poses").mkdir(parents=True, exist_ok=True)
    write_poses(root / "poses" / f"{name}.txt", poses, TR)
    if seq_dir.exists():
        shutil.rmtree(seq_dir)
    seq_dir.parent.mkdir(parents=True, exist_ok=True)
    os.replace(tmp, seq_dir)
    if not any(tmp.parent.iterdir()):
        tmp.parent.rmdir()


def generate_sequence(cfg, root: str | Path, sequence: str | int, overwrite: bool = False,
                      progress: bool = True, threads: int = 2) -> dict:  # fmt: skip
    """Generate one sequence into ``root`` and return its summary (the ``stats`` of meta.yaml).

    ``cfg``: mapping with ``scene`` (scene option incl. ``_target_``), ``sensor``, ``noise``,
    ``frames``, ``seed``, optional ``route``, ``motion_distortion``, ``imu``, ``gps``. The sequence
    is written to ``ROOT/.partial/XX`` and moved to ``sequences/XX`` when done; an existing
    complete sequence with the same config is skipped unless ``overwrite``.
    """
    cfg = resolve_config(cfg)
    root = Path(root)
    name = sequence_name(sequence)
    seq_dir = root / "sequences" / name
    fp = fingerprint(cfg)  # before build_trajectory resolves frames: route
    if not overwrite and is_complete(seq_dir, fp):
        meta = yaml.safe_load((seq_dir / "meta.yaml").read_text())
        return {**meta["stats"], "sequence": name, "skipped": True}
    t_start = time.perf_counter()
    tmp = _fresh_partial(root, name)
    world, traj, sensor = build_trajectory(cfg)
    times = frame_times(cfg, sensor)
    poses, vertices = _write_static(tmp, cfg, world, traj, times)
    counts, n_points = _write_frames(tmp, cfg, name, world, traj, sensor, times, progress, threads)
    rev = find_revisits(poses, times)
    stats = _stats(poses, times, sensor, rev, counts, n_points)
    title = f"{name}: {world.name}, {sensor.name}, seed {cfg['seed']}"
    plots.overview(tmp / "overview.png", vertices, world.mesh.triangles, world.mesh.materials,
                   poses, rev, title)  # fmt: skip
    _publish(tmp, root, seq_dir, name, poses, _meta(cfg, name, world, traj, sensor, fp, stats))
    return {**stats, "sequence": name, "scene": world.name, "sensor": sensor.name,
            "seconds": round(time.perf_counter() - t_start, 1), "skipped": False}  # fmt: skip


def _write_gps(path: Path, traj: Trajectory, world_T_mesh: np.ndarray, gcfg: dict,
               seed: int) -> None:  # fmt: skip
    """``gps.txt``: ``t x y z`` (s, m, world frame of the poses) with Gaussian noise."""
    rng = np.random.default_rng([seed, 31])
    t = np.arange(0.0, traj.duration - 1.0, 1.0 / gcfg["rate_hz"])
    xyz = transform_points(world_T_mesh, traj.poses(t)[:, :3, 3])
    sig = np.array([gcfg["sigma_xy_m"], gcfg["sigma_xy_m"], gcfg["sigma_z_m"]])
    xyz = xyz + rng.normal(0, 1, xyz.shape) * sig
    body = "".join(
        f"{a:.6f} {b:.4f} {c:.4f} {d:.4f}\n" for a, (b, c, d) in zip(t, xyz, strict=True)
    )
    path.write_text("# t[s] x y z [m], noisy GPS in the world frame of poses/XX.txt\n" + body)


def generate_suite(suite, base, root: str | Path | None = None, overwrite: bool = False,
                   progress: bool = True, threads: int = 2, only=None) -> list[dict]:  # fmt: skip
    """Generate every sequence of a suite (a ``configs/suite`` name or mapping with
    ``sequences: {XX: entry}``) over the ``base`` config; returns the summaries in order."""
    suite = load_option("suite", suite) if isinstance(suite, str) else to_dict(suite)
    base = to_dict(base)
    root = Path(root or suite.get("root") or "datasets/synthetic")
    out = []
    entries = suite["sequences"]
    for name, entry in sorted(entries.items()):
        if only is not None and sequence_name(name) not in {sequence_name(o) for o in only}:
            continue
        cfg = sequence_config(base, entry or {})
        out.append(generate_sequence(cfg, root, name, overwrite, progress, threads))
    return out
