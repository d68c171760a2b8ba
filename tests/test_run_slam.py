"""run_slam / run_baseline end to end on a tiny simulated sequence, and the reliability cases."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree
from slam_fixtures import FRAMES, copy_sequence, scan_path, tiny_synthetic, write_points

from dlc.errors import DataError
from dlc.eval.bench_slam import interleaved_round
from dlc.eval.odometry import ate_rmse
from dlc.eval.run import run_and_score
from dlc.eval.trajectory_files import evaluate_files
from dlc.geometry.se3 import make_pose, relative, rotation_angle
from dlc.io import GenericFolderSequence, KittiSequence
from dlc.io.frame import FirstFrames
from dlc.io.kitti import read_pose_matrix_file, read_poses
from dlc.keyframes import KeyframeBuilder
from dlc.slam.baselines import BareKissICP, kiss_settings
from dlc.slam.odometry import KissOdometry
from dlc.slam.run_loop import Pipeline
from dlc.slam.stage import Stage

REPO = Path(__file__).resolve().parents[1]
# the metrics every run reports (besides the run's identity)
METRIC_KEYS = set(
    "frames path_length_m ate_rmse_m rpe_trans_m t_err_pct r_err_deg_per_100m"
    " ms_per_frame_median hz".split()
)
# The tiny sequence: VLP-16, 3 cm range noise, ~15 % ghosts, 24 frames (~22 m). KISS-ICP's
# frame-to-frame error on such scans is ~1 cm; over 24 frames the drift stays well under 1 % of
# the path, so 0.1 m ATE is a bound that catches a broken frame convention or registration.
# Deskew is off: the simulator's scans are already expressed at the frame time (see report).
ATE_BOUND_M = 0.1
FAST = ["progress=false", "odometry.deskew=false", "odometry.max_num_threads=1"]
FAST_ODOMETRY = {"deskew": False, "max_num_threads": 1}


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    return tiny_synthetic(tmp_path_factory.getbasetemp())


def run_script(script: str, *overrides: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "2", "MPLBACKEND": "Agg"}
    cmd = [sys.executable, str(REPO / "scripts" / script), *overrides]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=300)


def pipeline(local_map: bool = False) -> Pipeline:
    odometry = KissOdometry(deskew=False, max_num_threads=1)
    return Pipeline(odometry, KeyframeBuilder(local_map=local_map))


def run(pipe: Pipeline, seq, out: Path, plots: bool = False) -> dict:
    """Run and score ``pipe`` over ``seq`` into ``out``; the metrics."""
    return run_and_score(pipe, seq, out, progress=False, plots=plots)


def test_run_slam_end_to_end(root, tmp_path):
    out = tmp_path / "run"
    proc = run_script(
        "run_slam.py",
        "dataset=synthetic",
        f"dataset.root={root}",
        "dataset.sequence=00",
        "pipeline=odometry",
        f"out_dir={out}",
        *FAST,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ate_rmse_m" in proc.stdout  # the summary table
    for name in (
        "poses_kitti.txt",
        "poses_tum.txt",
        "keyframes.txt",
        "timing.csv",
        "metrics.json",
        "trajectory.png",
        ".hydra/config.yaml",
    ):
        assert (out / name).is_file(), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics)
    assert metrics["frames"] == FRAMES and metrics["status"] == "ok"
    assert metrics["scan_correction"] == "none"  # simulated HDL/VLP scans are never "fixed"
    assert metrics["ate_rmse_m"] < ATE_BOUND_M
    assert metrics["t_err_pct"] is None  # 22 m is shorter than the 100 m KITTI segments
    # poses_kitti.txt is in the frame of the ground-truth file (camera frame via Tr)
    seq = KittiSequence(root, "00")
    est = read_poses(out / "poses_kitti.txt", seq.tr)
    assert len(est) == FRAMES
    assert np.allclose(est[0], np.eye(4)) and ate_rmse(est, seq.poses) < ATE_BOUND_M
    raw_gt = read_pose_matrix_file(root / "poses" / "00.txt")
    raw_est = read_pose_matrix_file(out / "poses_kitti.txt")
    # metrics are computed in the frame of the GT file, as the devkit would
    assert ate_rmse(raw_est, raw_gt) == pytest.approx(metrics["ate_rmse_m"], rel=1e-9)
    assert np.linalg.norm(raw_est[-1, :3, 3] - raw_gt[-1, :3, 3]) < 0.3
    with open(out / "timing.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == FRAMES
    assert {"load", "odometry", "keyframes", "write", "total"} <= set(rows[0])
    # keyframes.txt rows: id, frame index, time, 12 pose values
    kf = np.loadtxt(out / "keyframes.txt", ndmin=2)
    assert kf.shape[1] == 15 and kf[0, 1] == 0 and len(kf) == metrics["keyframes"] > 2

    # scripts/eval_odometry.py scores the written file against the GT file with the same numbers
    scored = evaluate_files(out / "poses_kitti.txt", root / "poses" / "00.txt")
    assert scored["ate_rmse_m"] == pytest.approx(metrics["ate_rmse_m"], rel=1e-9)
    assert scored["rpe_trans_m"] == pytest.approx(metrics["rpe_trans_m"], rel=1e-9)


def test_run_baseline_kiss_icp_equals_harness_and_kiss_slam_runs(root, tmp_path):
    out = tmp_path / "kiss_slam"
    proc = run_script(
        "run_baseline.py",
        "method=kiss_slam",
        "dataset=synthetic",
        f"dataset.root={root}",
        f"out_dir={out}",
        "plots=false",
        *FAST,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    slam = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(slam) and slam["method"] == "kiss_slam"
    assert len(read_pose_matrix_file(out / "poses_kitti.txt")) == FRAMES
    assert slam["ate_rmse_m"] < ATE_BOUND_M
    # same input points and settings: bare KISS-ICP and the harness give the same trajectory
    seq = KittiSequence(root, "00")
    bare_front_end = BareKissICP(kiss_settings(FAST_ODOMETRY, seq))
    bare = run(Pipeline(bare_front_end, name="kiss_icp"), seq, tmp_path / "bare")
    harness = run(pipeline(), seq, tmp_path / "harness")
    assert bare["ate_rmse_m"] == pytest.approx(harness["ate_rmse_m"], rel=1e-6)
    # to round-off: KISS-ICP's TBB thread cap is process-wide (see test_odometry)
    np.testing.assert_allclose(
        read_pose_matrix_file(tmp_path / "bare" / "poses_kitti.txt"),
        read_pose_matrix_file(tmp_path / "harness" / "poses_kitti.txt"),
        rtol=0,
        atol=1e-9,
    )


def test_corrupt_scan_stops_with_the_file_named_after_saving_poses(root, tmp_path):
    data = copy_sequence(root, tmp_path / "data")
    bad = scan_path(data, 10)
    bad.write_bytes(bad.read_bytes()[:-6])  # size no longer a multiple of 16 B
    out = tmp_path / "run"
    proc = run_script(
        "run_slam.py", "dataset=synthetic", f"dataset.root={data}", f"out_dir={out}", *FAST
    )
    assert proc.returncode == 2  # a user-caused error (dlc.cli)
    assert str(bad) in proc.stderr and "multiple of 16" in proc.stderr
    assert "Traceback" not in proc.stderr
    saved = read_pose_matrix_file(out / "poses_kitti.txt")
    assert len(saved) == 10  # frames 0..9 were written before the error
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed" and str(bad) in metrics["error"]


def test_skip_bad_frames_interpolates_and_counts(root, tmp_path):
    data = copy_sequence(root, tmp_path / "data")
    bad = scan_path(data, 10)
    bad.write_bytes(bad.read_bytes()[:-6])
    seq = KittiSequence(data, "00", skip_bad_frames=True)
    with pytest.warns(UserWarning, match="skipping frame 10"):
        metrics = run(pipeline(), seq, tmp_path / "run")
    assert metrics["skipped_frames"] == 1 and metrics["skipped_frame_indices"] == [10]
    est = read_poses(tmp_path / "run" / "poses_kitti.txt", seq.tr)
    assert len(est) == FRAMES
    # frame 10 lies between 9 and 11 (interpolated), close to the ground truth
    mid = 0.5 * (est[9, :3, 3] + est[11, :3, 3])
    assert np.linalg.norm(est[10, :3, 3] - mid) < 0.02
    assert np.linalg.norm(est[10, :3, 3] - seq.poses[10, :3, 3]) < 0.2
    assert metrics["ate_rmse_m"] < ATE_BOUND_M


def test_empty_and_few_point_scans_are_handled(root, tmp_path):
    data = copy_sequence(root, tmp_path / "data")
    write_points(data, 8, np.zeros((0, 4), np.float32))
    write_points(data, 14, np.array([[5.0, 1.0, 0.0, 0.2], [7.0, -2.0, 0.5, 0.1]]))
    # an empty scan is bad input by default ...
    strict = KittiSequence(data, "00")
    with pytest.raises(DataError, match="empty"):
        run(pipeline(), strict, tmp_path / "strict")
    # ... and with dataset.allow_empty=true it (and the 2-point scan) coasts on the motion model
    seq = KittiSequence(data, "00", allow_empty=True)
    metrics = run(pipeline(), seq, tmp_path / "run")
    assert metrics["status"] == "ok" and metrics["degenerate_frames"] == 2
    assert metrics["ate_rmse_m"] < ATE_BOUND_M


def test_sequence_without_ground_truth_reports_timing_only(root, tmp_path):
    data = copy_sequence(root, tmp_path / "data")
    (data / "poses" / "00.txt").unlink()
    seq = KittiSequence(data, "00")
    assert seq.poses is None
    metrics = run(pipeline(), seq, tmp_path / "run", plots=True)
    assert metrics["ate_rmse_m"] is None and metrics["t_err_pct"] is None
    with open(tmp_path / "run" / "timing.csv") as f:
        totals = [float(r["total"]) for r in csv.DictReader(f)]
    assert metrics["ms_per_frame_median"] == pytest.approx(float(np.median(totals)), abs=1e-3)
    assert metrics["hz"] == pytest.approx(1000.0 / metrics["ms_per_frame_median"])
    assert metrics["ground_truth"] is False and metrics["path_length_m"] > 10
    assert (tmp_path / "run" / "trajectory.png").is_file()


def test_generic_folder_poses_stay_in_the_lidar_frame(root, tmp_path):
    seq_k = KittiSequence(root, "00")
    folder = tmp_path / "scans"
    folder.mkdir()
    for i in range(12):
        seq_k[i].points.tofile(folder / f"scan{i}.bin")
    from dlc.io.kitti import write_pose_matrix_file

    write_pose_matrix_file(tmp_path / "gt_lidar.txt", seq_k.poses[:12])
    seq = GenericFolderSequence(folder, poses=tmp_path / "gt_lidar.txt")
    metrics = run(pipeline(), seq, tmp_path / "run")
    est = read_pose_matrix_file(tmp_path / "run" / "poses_kitti.txt")
    assert np.allclose(est[0], np.eye(4))
    assert np.linalg.norm(est[-1, :3, 3] - seq.poses[-1, :3, 3]) < 0.2  # LiDAR frame, no Tr
    assert metrics["ate_rmse_m"] < ATE_BOUND_M


class CountingBackend(Stage):
    """A stand-in for later stages: sees frames and keyframes, replaces poses at the end."""

    name = "backend"

    def __init__(self):
        self.frames, self.keyframes = 0, []

    def on_frame(self, state, index, result):
        self.frames += 1

    def on_keyframe(self, state, keyframe):
        assert keyframe.local_map is not None  # local maps are ready for the stages
        self.keyframes.append(keyframe.id)

    def finish(self, state):
        shift = make_pose(np.eye(3), [0.0, 0.0, 1.0])
        state.poses = [shift @ p for p in state.poses]


def test_local_maps_carry_labels_stages_plug_in_and_interrupts_keep_poses(root, tmp_path):
    seq = KittiSequence(root, "00")
    backend = CountingBackend()
    odometry = KissOdometry(deskew=False, max_num_threads=1)
    pipe = Pipeline(odometry, KeyframeBuilder(local_map=True), [backend], name="test")
    metrics = run(pipe, seq, tmp_path / "run")
    assert backend.frames == FRAMES and backend.keyframes == list(range(metrics["keyframes"]))
    final = read_poses(tmp_path / "run" / "poses_kitti.txt", seq.tr)
    assert np.allclose(final[:, 2, 3] - seq.poses[:, 2, 3], 1.0, atol=0.2)  # the stage's poses
    with open(tmp_path / "run" / "timing.csv") as f:
        assert "backend" in next(csv.reader(f))
    kfs = pipe.keyframes.keyframes
    assert len(kfs) >= 3
    for kf in kfs[1:]:
        assert kf.local_map.dtype == np.float32 and len(kf.local_map) > 1000
        assert len(kf.local_map_labels) == len(kf.local_map)
        assert kf.source_frames[-1] == kf.frame_index
    # the local map, in the keyframe frame, holds the keyframe's own (deskewed) scan: every
    # scan point has a local-map point within its 0.2 m voxel (diagonal 0.2 * sqrt(3) m)
    kf = kfs[2]
    gap, _ = cKDTree(kf.local_map[:, :3]).query(kf.scan[:, :3])
    assert gap.max() <= 0.2 * np.sqrt(3) + 1e-6
    # the keyframe pose is its frame's odometry pose: within the drift bound of the truth
    # (~1 cm per frame over 24 frames, see ATE_BOUND_M; 0.3 m as for the last frame above)
    error = relative(seq.poses[kf.frame_index], kf.pose)
    assert np.linalg.norm(error[:3, 3]) < 0.3
    assert np.degrees(float(rotation_angle(error[:3, :3]))) < 2.0

    class Interrupt(KittiSequence):
        def load_frame(self, index):
            if index == 7:
                raise KeyboardInterrupt
            return super().load_frame(index)

    with pytest.raises(KeyboardInterrupt):
        run(pipeline(), Interrupt(root, "00"), tmp_path / "cut", plots=True)
    assert len(read_pose_matrix_file(tmp_path / "cut" / "poses_kitti.txt")) == 7
    assert json.loads((tmp_path / "cut" / "metrics.json").read_text())["status"] == "interrupted"


def test_bench_odometry_rounds(root, tmp_path):
    """The benchmark steps both loops over the same frames: bare KISS-ICP and the harness end
    on the same pose (the same work is timed), and the harness's time covers at least the
    per-stage times it recorded itself."""
    seq = FirstFrames(KittiSequence(root, "00"), 6)
    assert len(seq) == 6 and len(seq.poses) == 6
    bare = BareKissICP(kiss_settings(FAST_ODOMETRY, seq))
    t_bare, t_harness = interleaved_round(pipeline(), bare, seq, tmp_path / "round0")
    harness_poses = read_pose_matrix_file(tmp_path / "round0" / "poses_kitti.txt")
    assert len(harness_poses) == 6
    final = read_poses(tmp_path / "round0" / "poses_kitti.txt", seq.tr)[-1]
    np.testing.assert_allclose(bare.kiss.last_pose, final, rtol=0, atol=1e-9)
    with open(tmp_path / "round0" / "timing.csv") as f:
        recorded_s = sum(float(r["total"]) for r in csv.DictReader(f)) / 1e3
    assert t_harness >= recorded_s
    assert json.loads((tmp_path / "round0" / "metrics.json").read_text())["status"] == "ok"
