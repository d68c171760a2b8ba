"""Real KITTI checks (../shared/data; skipped when absent): pair registration and a 16-frame run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dlc.geometry.se3 import relative, rotation_angle
from dlc.io.frame import Frame
from dlc.io.kitti import read_calib, read_pose_matrix_file, read_poses, read_scan, read_times
from dlc.slam.odometry import KissOdometry, correct_scan

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("first", [94, 198])
def test_registration_of_real_pairs_matches_ground_truth(shared_data, first):
    """Scan-to-map KISS-ICP of frame first+1 onto frame first (HDL-64 correction on, as for every
    real KITTI scan). With a one-scan map, KISS-ICP's point-to-point ICP needs a finer map than
    its 1 m default (max_range / 100) to reach the 3 cm: at 0.5 m voxels it gives 2.5 / 2.2 cm
    and 0.04 / 0.06 deg on these pairs (default 1 m: 3.2 cm on 94->95)."""
    pairs = shared_data / "kitti00_pairs"
    if not pairs.is_dir():
        pytest.skip("kitti00_pairs not present")
    tr = read_calib(pairs / "calib.txt")["Tr"]
    gt = read_poses(pairs / "poses_00.txt", tr)  # world_T_lidar
    times = read_times(pairs / "times_00.txt")
    odometry = KissOdometry(voxel_size_m=0.5, max_num_threads=1)
    for i in (first, first + 1):
        points = correct_scan(read_scan(pairs / "velodyne" / f"{i:06d}.bin"), "kitti_hdl64")
        result = odometry.register(Frame(i, float(times[i]), points), points)
    truth = relative(gt[first], gt[first + 1])
    error = np.linalg.inv(truth) @ result.pose
    assert np.linalg.norm(truth[:3, 3]) > 0.4  # the car moves ~0.5 m per frame here
    assert np.linalg.norm(error[:3, 3]) < 0.03
    assert np.degrees(rotation_angle(error[:3, :3])) < 0.2


def test_kitti_sample_runs_end_to_end_in_the_ground_truth_frame(shared_data, tmp_path):
    root = shared_data / "kitti00_first16"
    out = tmp_path / "run"
    env = {**os.environ, "OMP_NUM_THREADS": "2", "MPLBACKEND": "Agg"}
    cmd = [
        sys.executable,
        str(REPO / "scripts" / "run_slam.py"),
        "dataset=kitti",
        f"dataset.root={root}",
        "dataset.sequence=00",
        "pipeline=odometry",
        f"out_dir={out}",
        "progress=false",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["frames"] == 16 and metrics["status"] == "ok"
    assert metrics["scan_correction"] == "kitti_hdl64"  # auto: real KITTI HDL-64 scans
    est = read_pose_matrix_file(out / "poses_kitti.txt")  # as written: camera frame
    gt = read_pose_matrix_file(root / "poses" / "00.txt")
    assert len(est) == len(gt) == 16
    assert np.allclose(est[0], np.eye(4), atol=1e-9)
    # heading along the ground truth's: the camera frame drives along +z, so does the estimate
    d_est, d_gt = est[-1, :3, 3], gt[-1, :3, 3]
    cos = d_est @ d_gt / (np.linalg.norm(d_est) * np.linalg.norm(d_gt))
    assert np.degrees(np.arccos(min(cos, 1.0))) < 3.0
    assert d_est[2] > 8.0  # ~11 m forward (GT says 12.9 m, overstated here: see data README)
    # the README's caveat: GT's constant 0.86 m/frame vs the accelerating car; ATE stays < 0.5 m
    assert metrics["ate_rmse_m"] < 0.5
    assert (out / "trajectory.png").is_file()
