"""Simulator tests on tiny generated data: determinism, ghost geometry, clean/noisy agreement,
loop structure of the suites, IMU consistency, and the make_synthetic CLI end to end."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dlc.geometry.se3 import transform_points, yaw_of
from dlc.io import KittiSequence
from dlc.io.kitti import read_calib, read_imu, read_poses
from dlc.io.labels import CLEAN, GHOST, MIXED, OUTLIER, noise_label
from dlc.io.ply import read_mesh
from dlc.sim import (
    TR,
    base_config,
    build_trajectory,
    find_revisits,
    generate_sequence,
    load_option,
    sequence_config,
)  # fmt: skip
from dlc.sim import materials as mat
from dlc.sim import noise as nz
from dlc.sim.generate import frame_times
from dlc.sim.revisits import OPPOSITE, SAME
from dlc.sim.sensors import Sensor

REPO = Path(__file__).resolve().parents[1]


def tiny_cfg(scene: str = "corridor", frames: int = 3, columns: int = 128, **over) -> dict:
    """A tiny sequence config from the ``tiny`` suite entry of ``scene``."""
    suite = load_option("suite", "tiny")
    entry = next(e for e in suite["sequences"].values() if e["scene"] == scene)
    cfg = sequence_config(base_config(), {**entry, "frames": frames})
    cfg["sensor"]["columns"] = columns
    cfg.update(over)
    return cfg


@pytest.fixture(scope="module")
def corridor_static(tmp_path_factory) -> KittiSequence:
    """Corridor (lots of glass) without motion distortion: every ray starts at the origin."""
    root = tmp_path_factory.mktemp("static")
    generate_sequence(tiny_cfg(motion_distortion=False), root, "97", progress=False)
    return KittiSequence(root, "97")


@pytest.fixture(scope="module")
def urban_moving(tmp_path_factory) -> KittiSequence:
    root = tmp_path_factory.mktemp("moving")
    generate_sequence(tiny_cfg("urban", frames=4), root, "95", progress=False)
    return KittiSequence(root, "95")


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def test_same_seed_gives_byte_identical_files(tmp_path):
    cfg = tiny_cfg("urban", frames=2, columns=64)
    generate_sequence(cfg, tmp_path / "a", "95", progress=False)
    generate_sequence(cfg, tmp_path / "b", "95", progress=False)
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert a.keys() == b.keys()
    assert "sequences/95/overview.png" in a and "sequences/95/mesh.ply" in a
    assert [k for k in a if a[k] != b[k]] == []
    # a complete sequence with the same config is skipped; a killed run's leftovers are replaced
    assert generate_sequence(cfg, tmp_path / "a", "95", progress=False)["skipped"]
    (tmp_path / "a" / ".partial" / "96" / "velodyne").mkdir(parents=True)
    generate_sequence({**cfg, "frames": 1}, tmp_path / "a", "96", progress=False)
    assert len(KittiSequence(tmp_path / "a", "96")) == 1
    assert not (tmp_path / "a" / ".partial").exists()
    cfg2 = {**cfg, "seed": cfg["seed"] + 1}
    generate_sequence(cfg2, tmp_path / "c", "95", progress=False)
    c = _files(tmp_path / "c")
    assert c["sequences/95/velodyne/000000.bin"] != a["sequences/95/velodyne/000000.bin"]


def test_ghosts_lie_behind_the_glass_that_produced_them(corridor_static):
    n_ghosts = 0
    for frame in corridor_static:
        lab = noise_label(frame.labels)
        ghost = lab == GHOST
        n = len(frame.points)
        clean = frame.clean[:n]
        material = (frame.labels >> 16) & 0xFF
        assert np.all(material[ghost] == mat.GLASS)  # the first surface was glass
        r_noisy = np.linalg.norm(frame.points[ghost, :3], axis=1)
        r_glass = np.linalg.norm(clean[ghost, :3], axis=1)
        assert np.all(r_noisy > r_glass)  # farther along the ray than the glass hit
        cos = np.sum(frame.points[ghost, :3] * clean[ghost, :3], axis=1) / (r_noisy * r_glass)
        assert np.all(cos > 1 - 1e-6)  # on the original ray
        effect = frame.labels >> 24
        assert set(np.unique(effect[ghost])) <= {nz.REFLECT, nz.TRANSMIT}
        n_ghosts += int(ghost.sum())
        # outliers in front of the surface, mixed pixels off it
        out = lab == OUTLIER
        assert np.all(
            np.linalg.norm(frame.points[out, :3], axis=1)
            < np.linalg.norm(clean[out, :3], axis=1) + 1e-3
        )
    assert n_ghosts > 50


def test_clean_and_noisy_agree_where_label_is_clean(urban_moving):
    sigma = urban_moving.meta["sensor_config"]["range_sigma_m"]
    sigma += urban_moving.meta["noise"]["foliage_extra_sigma_m"]
    seen = {k: 0 for k in (CLEAN, GHOST, OUTLIER, MIXED)}
    for frame in urban_moving:
        n = len(frame.points)
        assert len(frame.clean) >= n and len(frame.labels) == n == len(frame.timestamps)
        lab = noise_label(frame.labels)
        for k in seen:
            seen[k] += int(np.sum(lab == k))
        d = np.linalg.norm(frame.points[:, :3] - frame.clean[:n, :3], axis=1)
        ok = lab == CLEAN
        assert np.all(d[ok] < 6 * sigma + 1e-3)
        # the noisy rows that are noise really differ (not a trivially passing test)
        assert np.median(d[lab == GHOST]) > 0.5
        assert np.all((frame.timestamps >= 0) & (frame.timestamps < 0.1))
    assert all(v > 0 for v in seen.values()), seen


def test_clean_points_lie_on_the_mesh_through_the_written_poses(urban_moving):
    """Frame convention: clean points (motion-distorted, in the frame of the pose at the frame
    time) mapped by poses/XX.txt land on mesh.ply, which is written in the same world frame."""
    import open3d as o3d

    v, t, _ = read_mesh(urban_moving.path / "mesh.ply")
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(t.astype(np.uint32)))
    for k in (0, len(urban_moving) - 1):
        frame = urban_moving[k]
        world = transform_points(urban_moving.poses[k], frame.clean[:, :3].astype(np.float64))
        d = scene.compute_distance(o3d.core.Tensor(world.astype(np.float32))).numpy()
        assert np.percentile(d, 99.9) < 5e-3
        # without the per-ray poses (i.e. ignoring the sweep's motion) points would be off
    speed = np.linalg.norm(urban_moving.poses[-1][:3, 3]) / urban_moving.times[-1]
    assert speed > 1.0  # the vehicle moves, so distortion is exercised


def test_suite_default_08_revisits_only_in_the_opposite_direction():
    cfg = sequence_config(base_config(), load_option("suite", "default")["sequences"]["08"])
    _, traj, sensor = build_trajectory(cfg)
    times = frame_times(cfg, sensor)
    rev = find_revisits(traj.poses(times), times)
    assert rev.frames(OPPOSITE) >= 30
    assert rev.frames(SAME) == 0


@pytest.mark.parametrize("name", ["80", "81", "82"])
def test_demo_sequences_have_both_kinds_of_revisit(name):
    cfg = sequence_config(base_config(), load_option("suite", "demo")["sequences"][name])
    _, traj, sensor = build_trajectory(cfg)
    times = frame_times(cfg, sensor)
    rev = find_revisits(traj.poses(times), times)
    assert rev.events(SAME) >= 1 and rev.events(OPPOSITE) >= 1


def test_trajectory_respects_vehicle_limits_and_imu_matches_poses():
    cfg = sequence_config(base_config(), load_option("suite", "demo")["sequences"]["80"])
    world, traj, _ = build_trajectory(cfg)
    drive = world.drive
    assert traj.speed.max() < drive["speed_mps"] * (1 + drive["speed_jitter"]) + 0.05
    imu = traj.imu(100.0, np.random.default_rng(0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert np.all(np.diff(imu[:, 0]) == pytest.approx(0.01))
    assert np.abs(imu[:, 3]).max() < np.deg2rad(drive["max_yaw_rate_dps"]) * 1.1
    assert np.abs(imu[:, 1:3]).max() < 0.1  # small roll/pitch rates
    assert np.mean(imu[:, 6]) == pytest.approx(9.81, abs=0.05)  # gravity on z
    # integrating the gyro reproduces the heading change of the poses
    poses = traj.poses(imu[:, 0])
    dyaw = np.cumsum(imu[:-1, 3] * 0.01)
    true = np.unwrap(yaw_of(poses))[1:] - yaw_of(poses[0])
    assert np.abs(dyaw - true).max() < 0.02


def test_sensor_patterns():
    hdl = Sensor(load_option("sensor", "hdl64"))
    assert hdl.rows == 64 and np.rad2deg(hdl.elevations[[0, -1]]) == pytest.approx([2.0, -24.8])
    sw = hdl.sweep(0.0, np.random.default_rng(0))
    el = np.rad2deg(np.arcsin(sw.directions[:, 2]))
    assert el.max() == pytest.approx(2.0) and el.min() == pytest.approx(-24.8)
    livox = Sensor(load_option("sensor", "livox_avia"))
    a, b = livox.sweep(0.0, None), livox.sweep(0.1, None)
    az = np.rad2deg(np.arctan2(a.directions[:, 1], a.directions[:, 0]))
    el = np.rad2deg(np.arcsin(a.directions[:, 2]))
    assert np.abs(az).max() <= 35.2 + 1e-6 and np.abs(el).max() <= 38.6 + 1e-6
    assert np.abs(az).max() > 30 and np.abs(el).max() > 33  # fills the field of view
    assert not np.allclose(a.directions, b.directions)  # non-repetitive
    for cfg in (load_option("sensor", n) for n in ("hdl64", "vlp16", "livox_avia")):
        for key in ("name", "type", "rows", "beams", "fov_up_deg", "fov_down_deg", "columns",
                    "min_range_m", "max_range_m", "rate_hz"):  # fmt: skip
            assert key in cfg


def test_cli_override_end_to_end(tmp_path):
    root = tmp_path / "synth90"
    cmd = [sys.executable, str(REPO / "scripts/make_synthetic.py"), "scene=urban", "sensor=hdl64",
           "frames=3", "seed=7", "sequence=90", f"root={root}", "sensor.columns=64",
           "scene.blocks_x=1", "scene.blocks_y=1", f"out_dir={tmp_path / 'run'}",
           "progress=false"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "revisits" in out.stdout
    seq = KittiSequence(root, "90")
    assert len(seq) == 3 and seq.meta["frames"] == 3 and seq.meta["seed"] == 7
    assert seq.meta["scene"] == "urban" and seq.meta["sensor"] == "hdl64"
    assert np.allclose(seq.poses[0], np.eye(4))
    assert np.allclose(read_calib(seq.path / "calib.txt")["Tr"], TR)
    assert np.allclose(read_poses(root / "poses" / "90.txt", TR), seq.poses, atol=1e-12)
    assert seq.times == pytest.approx([0.0, 0.1, 0.2])
    frame = seq[2]
    assert frame.labels is not None and frame.clean is not None and frame.timestamps is not None
    imu = read_imu(seq.path / "imu.txt")
    assert 1.0 / np.median(np.diff(imu[:, 0])) >= 100.0 - 1e-6
    for name in ("mesh.ply", "overview.png", "scan_labels.png", "gps.txt"):
        assert (seq.path / name).is_file()
