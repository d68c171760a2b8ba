"""pipeline=full end to end on a tiny generated sequence with one known loop."""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from dlc.denoise.base import Denoiser
from dlc.eval.odometry import ate_rmse
from dlc.eval.run import score_run
from dlc.eval.slam_loops import loop_closure_counts
from dlc.geometry.se3 import inverse, make_pose, relative, rotation_angle, rotz
from dlc.io import KittiSequence
from dlc.io.kitti import read_poses
from dlc.keyframes import Keyframe
from dlc.loop.base import LoopCandidate
from dlc.slam.backend import ISAM2Backend
from dlc.slam.frontend import OdometryResult
from dlc.slam.keyframe_slam import KeyframeSlam
from dlc.slam.odometry import KissOdometry
from dlc.slam.outputs import read_loops
from dlc.slam.pipeline import build_pipeline
from dlc.slam.stage import RunState

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
YAW_DRIFT_RAD = np.deg2rad(0.15)  # per frame: ~40 deg after one lap, a loop must fix it


@pytest.fixture(scope="module")
def loop_root(tmp_path_factory) -> Path:
    """One lap around a 15-18 m block and a side again (VLP-16, 180 columns): the end
    revisits the start in the same direction ~23 s (~120 m) later."""
    from dlc.sim import base_config, generate_sequence

    cfg = base_config(
        scene="urban",
        sensor="vlp16",
        frames="route",
        seed=11,
        route=[[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]],
    )
    cfg["scene"].update({"blocks_x": 1, "blocks_y": 1, "block_size_m": [15.0, 18.0]})
    cfg["sensor"]["columns"] = 180
    root = tmp_path_factory.getbasetemp() / "loop_synthetic"
    generate_sequence(cfg, root, "00", progress=False)
    return root


class DriftingOdometry(KissOdometry):
    """KISS-ICP with a constant yaw error added to every frame-to-frame motion (a biased
    gyro): gives the back end drift to remove, on the real registration results."""

    def __init__(self, yaw_per_frame: float, kick: tuple[int, float] | None = None, **kwargs):
        super().__init__(**kwargs)
        self.yaw_per_frame = yaw_per_frame
        self.kick = kick  # (frame index, rad): one extra yaw error, like a bad registration
        self._last_true = self._last_drifted = None

    def register(self, frame, points=None) -> OdometryResult:
        result = super().register(frame, points)
        if self._last_true is None:
            drifted = result.pose
        else:
            step = inverse(self._last_true) @ result.pose
            yaw = self.yaw_per_frame
            if self.kick is not None and frame.index == self.kick[0]:
                yaw += self.kick[1]
            drifted = self._last_drifted @ make_pose(rotz(yaw), [0, 0, 0]) @ step
        correction = drifted @ inverse(result.pose)
        self._last_true, self._last_drifted = result.pose, drifted
        result.pose, result.sweep_pose = drifted, correction @ result.sweep_pose
        return result


def full_config(out_dir: Path, *overrides: str, loop: str = "scancontext"):
    loop_overrides = [f"loop={loop}"]
    if loop == "scancontext":  # the lap takes ~23 s: candidates 20 s old (the default is 30 s)
        loop_overrides.append("loop.min_time_gap_s=20")
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        return compose(
            "run_slam",
            overrides=[
                "dataset=synthetic",
                "pipeline=full",
                "sensor=vlp16",
                f"out_dir={out_dir}",
                "odometry.max_num_threads=2",
                *loop_overrides,
                *overrides,
            ],
        )


def run_full(root: Path, out_dir: Path, *overrides: str, loop: str = "scancontext",
             wrap_detector=None, stop_after=None, yaw_drift: float = YAW_DRIFT_RAD,
             kick: tuple[int, float] | None = None):  # fmt: skip
    """Run the full pipeline with drifting odometry; returns (sequence, odometry poses,
    metrics). ``wrap_detector(detector) -> detector`` wraps the configured detector."""
    cfg = full_config(out_dir, f"dataset.root={root}", *overrides, loop=loop)
    seq = KittiSequence(root, "00")
    pipe = build_pipeline(cfg, seq, "synthetic")
    pipe.front_end = DriftingOdometry(yaw_drift, kick, deskew=False, max_num_threads=2)
    if wrap_detector is not None:
        closer = pipe.stages[0].loop_closer
        inner = closer.factory
        closer.factory = lambda sensor: wrap_detector(inner(sensor=sensor))
    run = pipe.start(seq, out_dir, progress=False)
    frames = len(seq) if stop_after is None else stop_after
    for i in range(frames):
        run.step(i)
    odometry = np.stack(run.state.poses)
    if stop_after is None:
        run.finish()
    else:
        run.status = "interrupted"
    return seq, odometry, score_run(run.close(), seq, out_dir, plots=False)


def heading_error_deg(est: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per frame, the rotation angle (degrees) between the estimated and true orientation."""
    return np.degrees(
        [float(rotation_angle(relative(g, e)[:3, :3])) for e, g in zip(est, gt, strict=True)]
    )


def test_loop_found_accepted_and_ate_lower(loop_root, tmp_path):
    out = tmp_path / "full"
    seq, odometry, metrics = run_full(loop_root, out)
    odom_ate = ate_rmse(odometry, seq.poses)
    assert metrics["status"] == "ok" and metrics["loops"] > 0
    accepted = [r for r in read_loops(out / "loops.csv") if r.accepted]
    assert accepted, "no loop accepted"
    # every accepted loop is a true one (ground-truth keyframe distance within 4 m)
    assert all(r.gt_distance_m < 4.0 for r in accepted)
    # the lap takes ~23 s: revisits counted with a 20 s gap (the default 30 s is for real runs)
    counts = loop_closure_counts(out, seq.poses, seq.times, min_time_gap=20.0)
    assert counts["revisits"] > 0 and counts["success"] > 0 and counts["false"] == 0
    assert odom_ate > 1.0  # the injected drift is real
    assert metrics["ate_rmse_m"] < 0.3 * odom_ate
    for name in ("poses_kitti.txt", "loops.csv", "keyframe_timing.csv", "timing.csv", "map.ply"):
        assert (out / name).is_file(), name
    with open(out / "timing.csv") as f:
        assert "slam" in next(csv.DictReader(f))


class FalseLoopDetector:
    """Wraps the real detector and adds a confident wrong candidate: the keyframe 40
    keyframes back (another place) with score 1.0."""

    name = "false-loop"

    def __init__(self, inner):
        self.inner = inner

    def query(self, kf, within=None):
        found = list(self.inner.query(kf, within=within))
        if kf.id >= 45:
            found.append(LoopCandidate(kf.id - 40, 1.0, 0.0))
        return found

    def add(self, kf):
        self.inner.add(kf)


@pytest.fixture(scope="module")
def reference(loop_root, tmp_path_factory) -> dict:
    """Metrics of the full run without injected loops."""
    return run_full(loop_root, tmp_path_factory.mktemp("reference"))[2]


@pytest.mark.parametrize("gate", ["on", "off"])
def test_false_loop_does_not_wreck_the_map(loop_root, tmp_path, gate, reference):
    # gate off: only verification (and the robust kernel) stand between it and the graph
    overrides = [] if gate == "on" else ["pipeline.stages.0.loop_closer.drift_ratio=null"]
    out = tmp_path / "false"
    _, _, metrics = run_full(loop_root, out, *overrides, wrap_detector=FalseLoopDetector)
    injected = [r for r in read_loops(out / "loops.csv") if r.score == 1.0]
    assert injected and not any(r.accepted for r in injected)
    assert metrics["ate_rmse_m"] <= 1.1 * reference["ate_rmse_m"]


def test_killed_half_way_keeps_odometry_poses_and_loops(loop_root, tmp_path):
    out = tmp_path / "killed"
    _, odometry, metrics = run_full(loop_root, out, stop_after=60)
    assert metrics["status"] == "interrupted"
    written = np.loadtxt(out / "poses_kitti.txt").reshape(-1, 3, 4)
    assert len(written) == 60
    assert (out / "loops.csv").read_text().startswith("query,candidate")
    assert json.loads((out / "metrics.json").read_text())["frames_done"] == 60


def test_gps_factors_remove_the_drift_without_loops(loop_root, tmp_path):
    """No loop detector: the simulator's 1 Hz GPS (0.5 m noise) alone undoes most of the
    injected yaw drift."""
    out = tmp_path / "gps"
    seq, odometry, metrics = run_full(loop_root, out, "pipeline.stages.0.gps=true", loop="none")
    odom_ate = ate_rmse(odometry, seq.poses)
    assert odom_ate > 1.0 and metrics["status"] == "ok"
    assert metrics["ate_rmse_m"] < 0.5 * odom_ate


def test_imu_factors_repair_a_bad_registration(loop_root, tmp_path):
    """One registration turned 12 deg wrong (no loops): every later odometry pose carries the
    12 deg heading error, but the gyro preintegration sees the true turn, so the optimised
    trajectory must lose most of it. The simulator's gyro (bias sigma 2e-3 rad/s, white noise
    1.7e-4 rad/s/sqrt(Hz)) accounts for at most ~3 deg over the ~27 s lap, so the final heading
    error stays below half the kick. (A constant yaw-rate drift would look like a gyro bias:
    IMU factors cannot tell those apart.)"""
    kick_deg = 12.0
    seq, odometry, metrics = run_full(
        loop_root, tmp_path / "imu", "backend.imu={}", loop="none", yaw_drift=0.0,
        kick=(40, np.deg2rad(kick_deg)),
    )  # fmt: skip
    assert metrics["status"] == "ok"
    after = slice(41, None)
    odometry_error = heading_error_deg(odometry[after], seq.poses[after])
    assert np.median(odometry_error) == pytest.approx(kick_deg, abs=1.0)  # the injected error
    est = read_poses(tmp_path / "imu" / "poses_kitti.txt", seq.tr)
    optimised_error = heading_error_deg(est[after], seq.poses[after])
    assert np.median(optimised_error) < kick_deg / 2


def test_gps_requested_without_a_gps_file_names_it(tmp_path):
    from dlc.errors import ConfigError
    from dlc.sim import base_config, generate_sequence

    cfg = base_config(scene="corridor", sensor="vlp16", frames=3, seed=2)
    cfg["gps"] = {"enabled": False}
    cfg["sensor"]["columns"] = 90
    root = tmp_path / "nogps"
    generate_sequence(cfg, root, "00", progress=False)
    with pytest.raises(ConfigError, match="gps.txt"):
        run_full(root, tmp_path / "out", "pipeline.stages.0.gps=true", loop="none")


class SlowDenoiser(Denoiser):
    """Keeps everything, but takes 0.2 s per local map (a stand-in for a heavy network)."""

    name = "slow"

    def filter(self, points):
        time.sleep(0.2)
        return np.ones(len(points), dtype=bool), None, None


def test_worker_budget_skips_denoising_when_keyframes_pile_up(tmp_path):
    """Ten keyframes handed over at once with max_backlog=1: the worker denoises only while
    at most one keyframe waits, every keyframe still reaches the back end, and
    keyframe_timing.csv records which ones were denoised and their latency: a keyframe
    waits for every denoising (0.2 s each) up to and including its own."""
    stage = KeyframeSlam(
        tmp_path, ISAM2Backend(), denoiser=SlowDenoiser(), max_backlog=1, map_voxel_m=None
    )
    state = RunState(sequence=None)
    stage.start(state)
    rng = np.random.default_rng(0)
    for k in range(10):
        pose = make_pose(np.eye(3), [2.0 * k, 0.0, 0.0])
        kf = Keyframe(
            k, 3 * k, 0.3 * k, pose, local_map=rng.normal(size=(50, 4)).astype(np.float32)
        )
        state.poses += [pose] * 3
        state.keyframes.append(kf)
        stage.on_keyframe(state, kf)
    stage.finish(state)
    with open(tmp_path / "keyframe_timing.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["keyframe"]) for r in rows] == list(range(10))
    denoised = [r["denoised"] == "1" for r in rows]
    assert denoised[-1] and 0 < sum(denoised) < 10  # the queue is empty at the last one
    denoised_so_far = np.cumsum(denoised)
    latency_ms = np.array([float(r["latency_ms"]) for r in rows])
    # hand-over of all ten takes well under 50 ms; the worker serialises the 200 ms sleeps
    assert np.all(latency_ms >= 200.0 * denoised_so_far - 50.0)
    assert len(stage.backend.poses()) == 10


class HalfDenoiser(Denoiser):
    """Removes the points with x < 0: a denoiser whose cut is easy to see."""

    name = "half"

    def filter(self, points):
        return np.asarray(points)[:, 0] >= 0.0, None, None


@pytest.mark.parametrize("target", ["denoised", "unfiltered"])
def test_verification_target_chooses_the_candidate_maps_loops_register_against(tmp_path, target):
    """The detector and map.ply see the denoised local maps either way; with
    ``verification_target=unfiltered`` the neighbourhood maps verification registers against
    are the local maps as they were before the denoiser."""
    stage = KeyframeSlam(tmp_path, ISAM2Backend(), denoiser=HalfDenoiser(), map_voxel_m=None,
                         asynchronous=False, verification_target=target)  # fmt: skip
    state = RunState(sequence=None)
    stage.start(state)
    local_map = np.random.default_rng(0).normal(size=(200, 4)).astype(np.float32)
    for k in range(2):
        kf = Keyframe(k, k, 0.1 * k, make_pose(np.eye(3), [2.0 * k, 0, 0]), local_map=local_map)
        state.poses.append(kf.pose)
        stage.on_keyframe(state, kf)
    stage.finish(state)
    kept = int((local_map[:, 0] >= 0).sum())
    assert all(len(kf.cloud()) == kept for kf in stage.history.keyframes.values())
    expected = kept if target == "denoised" else len(local_map)
    assert len(stage.history.neighbourhood_map(0, 1)) == 2 * expected
    own = stage.history.neighbourhood_map(0, 0)  # keyframe 0 alone, in its own frame
    full = local_map if target == "unfiltered" else local_map[local_map[:, 0] >= 0]
    np.testing.assert_allclose(np.sort(own, axis=0), np.sort(full, axis=0), atol=1e-5)


def test_verification_target_must_be_named(tmp_path):
    from dlc.errors import ConfigError

    with pytest.raises(ConfigError, match="verification_target='raw'.*unfiltered"):
        KeyframeSlam(tmp_path, ISAM2Backend(), verification_target="raw")
