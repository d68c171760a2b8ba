"""Simulator tests on tiny generated data: determinism, ghost geometry, clean/noisy agreement,
loop structure of the suites, IMU consistency, and the make_synthetic CLI end to end."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dlc.config_path import config_dir
from dlc.geometry.se3 import transform_points, yaw_of
from dlc.io import KittiSequence
from dlc.io.kitti import read_calib, read_imu, read_poses
from dlc.io.labels import CLEAN, GHOST, MIXED, OUTLIER, WEATHER, noise_label
from dlc.io.ply import read_mesh
from dlc.sim import (
    TR,
    base_config,
    build_trajectory,
    find_revisits,
    generate_sequence,
    load_option,
    local_map,
    sequence_config,
)  # fmt: skip
from dlc.sim import materials as mat
from dlc.sim import noise as nz
from dlc.sim.generate import frame_times
from dlc.sim.mesh import MeshBuilder
from dlc.sim.raycast import RayCaster
from dlc.sim.revisits import CROSSING, OPPOSITE, SAME
from dlc.sim.scan import simulate_scan
from dlc.sim.sensors import Sensor
from dlc.sim.worlds.base import StreetGrid
from dlc.sim.worlds.layout import OUTWARD, rect_sides, segment_frame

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


def _mesh_distance(vertices: np.ndarray, triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Unsigned distance (m) of ``points`` (N, 3) to a triangle mesh (Open3D, independent of the
    simulator's ray caster)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(vertices.astype(np.float32)),
                        o3d.core.Tensor(triangles.astype(np.uint32)))  # fmt: skip
    return scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


def test_clean_points_lie_on_the_mesh_through_the_written_poses(urban_moving):
    """Frame convention: clean points (motion-distorted, in the frame of the pose at the frame
    time) mapped by poses/XX.txt land on mesh.ply, which is written in the same world frame."""
    v, t, _ = read_mesh(urban_moving.path / "mesh.ply")
    last = len(urban_moving) - 1
    for k in (0, last):
        frame = urban_moving[k]
        world = transform_points(urban_moving.poses[k], frame.clean[:, :3].astype(np.float64))
        assert np.percentile(_mesh_distance(v, t, world), 99.9) < 5e-3
    # the check can fail: through the next frame's pose (0.1 s, about 1 m later) they miss
    wrong = transform_points(urban_moving.poses[1], urban_moving[0].clean[:, :3].astype(np.float64))
    assert np.percentile(_mesh_distance(v, t, wrong), 99.9) > 0.1
    speed = np.linalg.norm(urban_moving.poses[-1][:3, 3]) / urban_moving.times[-1]
    assert speed > 1.0  # the vehicle moves, so distortion is exercised


def test_suite_default_08_revisits_only_in_the_opposite_direction():
    cfg = sequence_config(base_config(), load_option("suite", "default")["sequences"]["08"])
    _, traj, sensor = build_trajectory(cfg)
    times = frame_times(cfg, sensor)
    rev = find_revisits(traj.poses(times), times)
    assert rev.frames(OPPOSITE) >= 30
    assert rev.frames(SAME) == 0


@pytest.mark.parametrize("name", ["80", "81", "82", "98"])
def test_demo_sequences_have_both_kinds_of_revisit(name):
    cfg = sequence_config(base_config(), load_option("suite", "demo")["sequences"][name])
    _, traj, sensor = build_trajectory(cfg)
    times = frame_times(cfg, sensor)
    rev = find_revisits(traj.poses(times), times)
    assert rev.events(SAME) >= 1 and rev.events(OPPOSITE) >= 1


def test_demo_98_is_80_in_snow():
    """The demo's noisy sequence: 80's world and drive (same entry) plus falling snow only."""
    entries = load_option("suite", "demo")["sequences"]
    snowy = dict(entries["98"])
    assert snowy.pop("noise") == {"weather": {"rate": 0.3, "range_scale_m": 6.0,
                                              "intensity": [0.0, 0.04]}}  # fmt: skip
    assert snowy == entries["80"]


def test_trajectory_respects_vehicle_limits_and_imu_matches_poses():
    cfg = sequence_config(base_config(), load_option("suite", "demo")["sequences"]["80"])
    world, traj, _ = build_trajectory(cfg)
    drive = world.drive
    imu = traj.imu(100.0, np.random.default_rng(0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    # speed by finite differences of the poses (not the trajectory's own speed profile)
    xyz = traj.poses(imu[:, 0])[:, :3, 3]
    speed = np.linalg.norm(np.diff(xyz, axis=0), axis=1) / 0.01
    assert speed.max() < drive["speed_mps"] * (1 + drive["speed_jitter"]) + 0.05
    assert speed.mean() > 0.5 * drive["speed_mps"]  # it does drive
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
    # VLP-16 datasheet: 16 beams from -15 to +15 degrees, 2 degrees apart
    vlp = Sensor(load_option("sensor", "vlp16"))
    assert np.rad2deg(vlp.elevations) == pytest.approx(np.arange(15.0, -15.1, -2.0))


def test_spinning_sweep_starts_behind_and_turns_clockwise():
    """Without jitter, step 0 fires at azimuth 180 deg and each step turns 360/columns deg
    clockwise (seen from above); beams of a step share its firing time."""
    sensor = Sensor({**load_option("sensor", "vlp16"), "columns": 8, "azimuth_jitter": False})
    sweep = sensor.sweep(0.0, None)
    az = np.rad2deg(np.arctan2(sweep.directions[:, 1], sweep.directions[:, 0]))
    step_az = az.reshape(8, 16)[:, 0]
    assert np.abs(step_az[0]) == pytest.approx(180.0)
    assert step_az[1:] == pytest.approx([135.0, 90.0, 45.0, 0.0, -45.0, -90.0, -135.0], abs=1e-9)
    assert sweep.times.reshape(8, 16) == pytest.approx(np.repeat(np.arange(8)[:, None] * 0.1 / 8,
                                                                 16, axis=1))  # fmt: skip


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


# --------------------------------------------------------------------------------------
# hand-computed geometry: a stub trajectory and planar walls, so every expectation is a formula


class _Straight:
    """Stub trajectory: world_T_lidar without rotation, at x = speed * t (m)."""

    def __init__(self, speed: float):
        self.speed = speed

    def poses(self, times) -> np.ndarray:
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        out = np.tile(np.eye(4), (len(times), 1, 1))
        out[:, 0, 3] = self.speed * times
        return out


#: 4 beams within +-10 deg, 90 steps of 4 deg (none at +-90 deg), no noise, no range limit issue
_SENSOR = {"name": "t", "type": "spinning", "rows": 4, "fov_up_deg": 10.0, "fov_down_deg": -10.0,
           "columns": 90, "min_range_m": 0.5, "max_range_m": 1000.0, "rate_hz": 10.0,
           "azimuth_jitter": False, "range_sigma_m": 0.0, "intensity_sigma": 0.0}  # fmt: skip


def _walls(*walls: tuple[float, int]) -> RayCaster:
    """Ray caster over huge walls ``x = const`` (material per wall)."""
    b = MeshBuilder(np.random.default_rng(0))
    for x, material in walls:
        b.wall((x, -1e4), (x, 1e4), -1e4, 1e4, material)
    return RayCaster(b.build(), nthreads=1)


def test_scan_of_a_wall_while_driving_towards_it():
    """Wall at x = 10 m, sensor driving +x at 10 m/s: every ray with a forward component hits it;
    in the scan frame (the pose at the frame time) the wall is at 10 - 10 * frame_time, each ray
    leaves from 10 * timestamp along x, and y follows from the shortened range."""
    caster = _walls((10.0, mat.GLASS))
    sensor = Sensor(_SENSOR)
    for frame_time in (0.0, 0.5):
        scan = simulate_scan(caster, _Straight(10.0), sensor, nz.merge_defaults({}), frame_time,
                             np.random.default_rng(0), bare=True)  # fmt: skip
        assert len(scan.points) == 4 * 45  # azimuths 88, 84, ..., -88 deg: 45 steps x 4 beams
        wall_x = 10.0 - 10.0 * frame_time
        assert scan.points[:, 0] == pytest.approx(wall_x, abs=1e-3)
        assert scan.origins[:, 0] == pytest.approx(10.0 * scan.timestamps, abs=1e-9)
        d = scan.points[:, :3] - scan.origins
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        y_expected = d[:, 1] / d[:, 0] * (wall_x - 10.0 * scan.timestamps)
        assert scan.points[:, 1] == pytest.approx(y_expected, abs=1e-3)
        assert np.all(scan.labels >> 16 == mat.GLASS) and np.all(noise_label(scan.labels) == CLEAN)


def test_mirror_ghost_lies_at_the_total_path_length():
    """Glass at x = 5 m (always reflecting), a wall at x = -5 m: a forward ray travels 5/dx to the
    glass and 10/dx back to the wall, so its ghost lies on the original ray at x = 15 m, while
    backward rays see the wall at x = -5 m; clean/ holds the glass point for each ghost."""
    caster = _walls((5.0, mat.GLASS), (-5.0, mat.DIFFUSE))
    noise = nz.merge_defaults({"glass": {"reflect_normal": 1.0, "reflect_grazing": 1.0},
                               "mixed": {"prob": 0.0}, "outlier": {"prob": 0.0},
                               "dropout": {"prob": 0.0, "low_intensity_prob": 0.0}})  # fmt: skip
    scan = simulate_scan(caster, _Straight(0.0), Sensor(_SENSOR), noise, 0.0,
                         np.random.default_rng(0))  # fmt: skip
    assert len(scan.points) == 4 * 90  # every ray returns
    lab, effect = noise_label(scan.labels), scan.labels >> 24
    fwd = scan.clean[: len(scan.points), 0] > 0
    assert np.all(lab[fwd] == GHOST) and np.all(effect[fwd] == nz.REFLECT)
    assert scan.points[fwd, 0] == pytest.approx(15.0, abs=5e-3)  # 2 mm offsets off the surfaces
    assert scan.clean[: len(scan.points)][fwd, 0] == pytest.approx(5.0, abs=1e-4)
    assert np.all(lab[~fwd] == CLEAN) and scan.points[~fwd, 0] == pytest.approx(-5.0, abs=1e-4)


def test_weather_particles_lie_in_front_of_the_surface_with_the_configured_statistics():
    """Walls 10 m in front and behind, every ray hits: with rate 0.3 and range scale 3 m, a ray
    returns a particle when one falls within the 10 m wall and the 8 m cap: P = 0.3 (1 -
    exp(-7.5 / 3)) per ray (0.5 m minimum range); particle ranges follow the truncated
    exponential, reflectance uniform in the configured band, clean/ keeps the wall behind; without
    a weather block the scan is the clear-weather one, bit for bit."""
    caster = _walls((10.0, mat.DIFFUSE), (-10.0, mat.DIFFUSE))
    sensor = Sensor({**_SENSOR, "rows": 64, "columns": 360})
    clear = {"mixed": {"prob": 0.0}, "outlier": {"prob": 0.0},
             "dropout": {"prob": 0.0, "low_intensity_prob": 0.0}}  # fmt: skip
    weather = {"rate": 0.3, "range_scale_m": 3.0, "max_range_m": 8.0, "intensity": [0.0, 0.02]}
    scans = [
        simulate_scan(
            caster, _Straight(0.0), sensor, nz.merge_defaults(cfg), 0.0, np.random.default_rng(5)
        )
        for cfg in (clear, {**clear, "weather": weather})
    ]
    no_weather = simulate_scan(caster, _Straight(0.0), sensor,
                               nz.merge_defaults({**clear, "weather": {**weather, "rate": 0.0}}),
                               0.0, np.random.default_rng(5))  # fmt: skip
    assert np.array_equal(scans[0].points, no_weather.points)
    plain, snowy = scans
    assert len(snowy.points) == len(plain.points)  # a particle replaces the ray's return
    lab = noise_label(snowy.labels)
    snow = lab == WEATHER
    assert np.all(lab[~snow] == CLEAN) and np.all(snowy.labels[snow] >> 24 == nz.WEATHER_FX)
    rays = len(snowy.points)
    r = np.linalg.norm(snowy.points[:, :3], axis=1)
    wall = np.linalg.norm(snowy.clean[:rays, :3], axis=1)
    expected = 0.3 * (1 - np.exp(-7.5 / 3.0))
    assert snow.mean() == pytest.approx(expected, abs=4 * np.sqrt(expected / rays))
    assert np.all((r[snow] >= 0.5) & (r[snow] <= 8.0) & (r[snow] < wall[snow]))
    # truncated exponential on [0.5, 8]: mean 0.5 + 3 - 7.5 e^-2.5 / (1 - e^-2.5)
    mean = 0.5 + 3.0 - 7.5 * np.exp(-2.5) / (1 - np.exp(-2.5))
    assert r[snow].mean() == pytest.approx(mean, abs=0.15)
    assert np.all((snowy.points[snow, 3] >= 0.0) & (snowy.points[snow, 3] <= 0.02))
    assert np.allclose(np.abs(snowy.clean[:rays][snow, 0]), 10.0, atol=1e-3)


def test_noise_helpers_by_hand():
    d = np.array([[1.0, -1.0, 0.0]]) / np.sqrt(2)
    assert nz.reflect(d, np.array([[0.0, 1.0, 0.0]])) == pytest.approx(
        np.array([[1.0, 1.0, 0.0]]) / np.sqrt(2)
    )
    glass = {"reflect_normal": 0.1, "reflect_grazing": 0.7}
    assert nz.glass_reflect_prob(np.array([1.0, -1.0, 0.0, 0.5]), glass) == pytest.approx(
        [0.1, 0.1, 0.7, 0.4]
    )
    # depth edges: 10 | 20 is an edge (both ways); 100 | 110 is not (10 m < 15 % of 100 m);
    # a neighbour without a hit (inf) is no partner
    r = np.array([10.0, 10.0, 20.0, 20.0, np.inf, 100.0, 110.0])
    nbrs = np.array([[4, 1], [0, 2], [1, 3], [2, 4], [3, 5], [4, 6], [5, 5]])
    partner = nz.depth_edge_partner(r, nbrs, threshold=1.0, relative=0.15)
    assert partner.tolist() == [-1, 2, 1, -1, -1, -1, -1]


def _planar_poses(xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    out = np.tile(np.eye(4), (len(xy), 1, 1))
    out[:, 0, 0] = out[:, 1, 1] = np.cos(yaw)
    out[:, 1, 0], out[:, 0, 1] = np.sin(yaw), -np.sin(yaw)
    out[:, :2, 3] = xy
    return out


def test_revisits_of_hand_made_routes():
    """1 m/s, one frame a second, revisits within 5 m of a frame more than 30 s older."""
    t = np.arange(201.0)
    # out along +x for 100 s and back: on the way back, position x = 200 - t meets the outbound
    # frame at time x, which is older by 200 - 2x > 30 s for x < 85 m
    x = np.where(t <= 100, t, 200 - t)
    rev = find_revisits(_planar_poses(np.c_[x, 0 * x], np.where(t <= 100, 0.0, np.pi)), t)
    assert np.all(rev.kind[:105] == 0) and np.all(rev.kind[120:] == OPPOSITE)
    assert rev.match[150] == 50 and rev.events(OPPOSITE) == 1 and rev.frames(SAME) == 0
    # two laps of a circle (100 s each): the second lap revisits the first in the same direction
    a = 2 * np.pi * t / 100
    rev = find_revisits(_planar_poses(20 * np.c_[np.cos(a), np.sin(a)], a + np.pi / 2), t)
    assert np.all(rev.kind[:90] == 0) and np.all(rev.kind[100:] == SAME)
    assert rev.match[150] == 50 and rev.frames(OPPOSITE) == 0
    # east 100 m, north 50, west 50, south 100: the south leg crosses the start at (50, 0)
    t = np.arange(301.0)
    legs = [t <= 100, t <= 150, t <= 200]
    x = np.select(legs, [t, 100 + 0 * t, 250 - t], 50 + 0 * t)
    y = np.select(legs, [0 * t, t - 100, 50 + 0 * t], 250 - t)
    yaw = np.select(legs, [0 * t, 0 * t + np.pi / 2, 0 * t + np.pi], 0 * t - np.pi / 2)
    rev = find_revisits(_planar_poses(np.c_[x, y], yaw), t)
    assert rev.kind[250] == CROSSING and rev.match[250] == 50
    assert rev.events(CROSSING) == 1 and rev.frames(SAME) == rev.frames(OPPOSITE) == 0


def test_street_grid_blocks_and_block_sides_by_hand():
    grid = StreetGrid(np.array([0.0, 10.0]), np.array([0.0, 20.0]), width=2.0)
    blocks = grid.block_bounds()  # streets at x = 0, 10 and y = 0, 20, plus one ring outside
    assert len(blocks) == 9 and [b[:4] for b in blocks if b[4]] == [(1.0, 1.0, 9.0, 19.0)]
    assert grid.extent() == (-9.0, -19.0, 19.0, 39.0)
    a, u, length, left = segment_frame((1.0, 2.0), (4.0, 6.0))
    assert length == 5.0 and u == pytest.approx([0.6, 0.8]) and left == pytest.approx([-0.8, 0.6])
    centre = np.array([5.0, 10.0])
    for side, (a, c) in rect_sides(1.0, 1.0, 9.0, 19.0).items():
        a, u, length, left = segment_frame(a, c)
        assert np.dot(centre - (a + u * length / 2), left) > 0  # counter-clockwise: inside left
        assert left == pytest.approx(-np.asarray(OUTWARD[side], float))


def test_make_synthetic_root_is_the_command_line_one_else_the_suite_one():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        assert compose("make_synthetic").root == "datasets/synthetic"
        assert compose("make_synthetic", ["suite=tiny"]).root == "datasets/synthetic_tiny"
        assert compose("make_synthetic", ["suite=tiny", "root=/x"]).root == "/x"


def test_no_two_suite_sequences_share_a_seed_or_a_name():
    """Test sets (sensors_test, sensors_check, noise_test) are independent of the training and
    validation suites only if no sequence of any suite reuses another's seed; a sequence name
    means one sequence whichever suite's root it is under. The one exception: within a suite,
    entries that differ only in their falling snow / rain (one world and drive at several
    weather rates: noise_test 110-112, demo 80 / 98) share it by design."""
    from omegaconf import OmegaConf

    def without_weather(entry) -> dict:
        out = OmegaConf.to_container(entry)
        noise = dict(out.pop("noise", None) or {})
        noise.pop("weather", None)
        return {**out, "noise": noise}

    seeds: dict[int, tuple[str, str, dict]] = {}
    names: dict[str, str] = {}
    for path in sorted((config_dir() / "suite").glob("*.yaml")):
        for name, entry in (OmegaConf.load(path).get("sequences") or {}).items():
            where = f"{path.stem}/{name}"
            if entry.seed in seeds:
                suite, first, world = seeds[entry.seed]
                assert suite == path.stem and world == without_weather(entry), (
                    f"{where} reuses the seed of {first} (only a weather variant of the same "
                    "suite may)"
                )
            assert str(name) not in names, f"{where} reuses the name of {names[str(name)]}"
            seeds.setdefault(entry.seed, (path.stem, where, without_weather(entry)))
            names[str(name)] = where
    assert len(seeds) > 20
    assert seeds[8110][1] == "noise_test/110" and seeds[80][1] == "demo/80"


def test_local_map_lies_on_the_mesh_in_the_last_sweep_frame():
    """Two clean sweeps (the minimum) merged into the frame of the second: mapped through its
    pose, every point lands on the scene mesh; sweep 0's points are in there too."""
    cfg = tiny_cfg("urban", columns=128)
    cfg["noise"] = {"enabled": False}
    cloud = local_map(cfg, 600, max_frames=10, threads=1)
    assert cloud.shape == (600, 3) and cloud.dtype == np.float64
    world, traj, sensor = build_trajectory({**cfg, "frames": 10})
    pose = traj.poses(np.array([1.0 / sensor.rate_hz]))[0]
    d = _mesh_distance(world.mesh.vertices, world.mesh.triangles, transform_points(pose, cloud))
    assert np.percentile(d, 99.9) < 5e-3
    # through the first sweep's pose instead, the ~1 m of motion shows
    d0 = _mesh_distance(world.mesh.vertices, world.mesh.triangles,
                        transform_points(traj.poses(np.array([0.0]))[0], cloud))  # fmt: skip
    assert np.percentile(d0, 99.9) > 0.1
