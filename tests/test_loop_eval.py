"""Loop-closure evaluation: metrics on a hand-made case, the average precision against brute
force, and scripts/eval_loop_closure.py end to end on a tiny generated sequence with known
loops, checked against a hand count."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dlc.eval.loop_ground_truth import LoopGroundTruth
from dlc.eval.loop_metrics import Detections, pr_curve, sequence_metrics
from dlc.geometry.se3 import inverse, make_pose, rotz, transform_points
from dlc.io.kitti import write_calib, write_poses, write_scan, write_times
from dlc.pr import area_under, max_f1

ROOT = Path(__file__).resolve().parents[1]


def test_metrics_match_a_hand_count():
    # 6 queries; queries 2, 3, 4, 5 have true loops (their positives listed).
    positives = [[], [], [0], [1], [0, 1], [2]]
    gt = LoopGroundTruth(
        ids=np.arange(6), poses=np.tile(np.eye(4), (6, 1, 1)), times=np.arange(6) * 100.0,
        positives=[np.array(p, dtype=np.int64) for p in positives],
    )  # fmt: skip
    det = Detections(
        cand=np.array([-1, 0, 0, 2, 1, -1]),  # q1: a false alarm; q3: wrong place; q5: none
        score=np.array([-np.inf, 0.9, 0.8, 0.7, 0.6, -np.inf]),
        yaw=np.zeros(6),
        time_ms=np.ones(6),
    )
    m = sequence_metrics(det, gt, threshold=0.65)
    # At 0.65: predicted q1 (FP), q2 (TP), q3 (FP); loops = 4 -> P = 1/3, R = 1/4.
    assert (m["tp"], m["fp"]) == (1, 2)
    assert m["precision"] == pytest.approx(1 / 3) and m["recall"] == pytest.approx(1 / 4)
    # Top-1 correct: q2 and q4 -> recall@1 = 2/4; at 100 % precision nothing is recalled
    # (the highest score is a false alarm).
    assert m["recall_at_1"] == pytest.approx(0.5)
    assert m["recall_at_100_precision"] == 0.0
    # Best F1 at threshold 0.6: TP 2, FP 2 -> P 0.5, R 0.5, F1 0.5.
    assert m["f1_max"] == pytest.approx(0.5) and m["f1_max_threshold"] == pytest.approx(0.6)
    # Ranked F T F T: precision 1/2 at the first loop found, 2/4 at the second; 4 loops.
    assert m["auc"] == pytest.approx((1 / 2 + 2 / 4) / 4)


def test_average_precision_against_brute_force():
    """Without tied scores the step-wise area under the PR curve is, by brute force, the sum
    over the correct detections of the precision among the scores >= theirs, over the loops
    (queries with a loop that the detector ranked nowhere count as missed)."""
    rng = np.random.default_rng(4)
    for _ in range(50):
        n = int(rng.integers(5, 60))
        score = rng.normal(size=n)
        score[rng.random(n) < 0.2] = -np.inf  # no candidate
        has_loop = rng.random(n) < 0.6
        correct = has_loop & (rng.random(n) < 0.7)
        curve = pr_curve(score, correct, has_loop)
        valid = np.isfinite(score)
        brute = sum(
            np.mean(correct[valid & (score >= score[i])]) for i in np.flatnonzero(correct & valid)
        ) / max(has_loop.sum(), 1)
        assert area_under(curve) == pytest.approx(brute)
        # the F1max threshold is that of the best F1 over thresholds tried one by one
        f1s = {}
        for t in score[valid]:
            tp = (valid & correct & (score >= t)).sum()
            pred = (valid & (score >= t)).sum()
            p, r = tp / pred, tp / max(has_loop.sum(), 1)
            f1s[t] = 2 * p * r / (p + r) if p + r else 0.0
        best = max(f1s.values())
        f1, thr = max_f1(curve)
        assert f1 == pytest.approx(best) and f1s[thr] == pytest.approx(best)


# ---------------------------------------------------------------- tiny generated sequence


def _world(rng: np.random.Generator) -> np.ndarray:
    """Points on a ground plane and on random boxes around a 60 m x 60 m square road."""
    pts = []
    g = rng.uniform(-50, 110, (12000, 2))
    pts.append(np.c_[g, np.full(len(g), -1.7)])
    for _ in range(90):
        c = rng.uniform(-45, 105, 2)
        if np.all(np.abs(c - 30) < 36) and np.any(np.abs(np.abs(c - 30) - 30) < 6):
            continue  # keep the road free
        w, d, h = rng.uniform(2, 9), rng.uniform(2, 9), rng.uniform(2, 12)
        n = int(40 * (w + d) * h / 10) + 20
        s = rng.uniform(0, 2 * (w + d), n)
        x = np.where(s < w, s, np.where(s < w + d, w, np.where(s < 2 * w + d, 2 * w + d - s, 0)))
        y = np.where(
            s < w, 0, np.where(s < w + d, s - w, np.where(s < 2 * w + d, d, 2 * (w + d) - s))
        )
        z = rng.uniform(-1.7, h, n)
        pts.append(np.c_[c[0] + x - w / 2, c[1] + y - d / 2, z])
    return np.concatenate(pts)


def _square_path(n: int, reverse: bool = False) -> list[tuple[float, float, float]]:
    """Poses (x, y, yaw) every 60*4/n metres around the square (0,0)-(60,60)."""
    corners = [(0, 0), (60, 0), (60, 60), (0, 60)]
    out = []
    for k in range(n):
        s = 240.0 * k / n
        i, f = int(s // 60), (s % 60) / 60
        (x0, y0), (x1, y1) = corners[i], corners[(i + 1) % 4]
        out.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0), np.arctan2(y1 - y0, x1 - x0)))
    if reverse:  # drive it the other way round, heading reversed
        out = [(x, y, yaw + np.pi) for x, y, yaw in out[::-1]]
    return out


def _write_sequence(root: Path, name: str, seed: int) -> np.ndarray:
    """Lap 1, lap 2 in the same direction, lap 3 in the opposite direction; 3 m between
    frames, 2 s per frame (a lap takes 160 s)."""
    rng = np.random.default_rng(seed)
    world = _world(rng)
    path = _square_path(80) + _square_path(80) + _square_path(80, reverse=True)
    path = path[::2]  # 6 m per frame
    poses = np.stack([make_pose(rotz(yaw), np.array([x, y, 0.0])) for x, y, yaw in path])
    seq = root / "sequences" / name
    tr = np.eye(4)
    write_calib(seq / "calib.txt", tr)
    write_times(seq / "times.txt", np.arange(len(poses)) * 4.0)
    write_poses(root / "poses" / f"{name}.txt", poses, tr)
    for i, pose in enumerate(poses):
        local = transform_points(inverse(pose), world)
        r = np.linalg.norm(local[:, :2], axis=1)
        keep = (r < 45) & (r > 1.5)
        local = local[keep]
        scan = np.c_[local, rng.uniform(0, 1, len(local))].astype(np.float32)
        write_scan(seq / "velodyne" / f"{i:06d}.bin", scan)
    return poses


def _hand_count_loops(poses: np.ndarray, times: np.ndarray) -> list[set[int]]:
    """Per keyframe, the earlier ones within 4 m, more than 30 s and 8 m of travel back."""
    xyz = poses[:, :3, 3]
    path = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))]
    return [
        {j for j in range(len(poses))
         if times[j] < times[i] - 30 and path[j] < path[i] - 8
         and np.linalg.norm(xyz[j] - xyz[i]) <= 4}
        for i in range(len(poses))
    ]  # fmt: skip


def test_eval_script_end_to_end_against_a_hand_count(tmp_path):
    poses = _write_sequence(tmp_path, "00", seed=1)
    _write_sequence(tmp_path, "19", seed=2)  # the validation (threshold) sequence
    out = tmp_path / "run"
    cmd = [
        sys.executable, str(ROOT / "scripts" / "eval_loop_closure.py"),
        f"dataset.root={tmp_path}", "sequences=[00]", "val_sequence=19",
        "loops=[scancontext]", "denoisers=[none]", "keyframes.min_distance=0.5",
        "sensor=vlp16", "progress=false", f"out_dir={out}", "cache_dir=null",
    ]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    m = results["results"]["scancontext"]["00"]
    assert (out / "table.md").read_text().count("scancontext") == 2
    assert (out / "pr_00.png").is_file()

    times = np.arange(len(poses)) * 4.0
    loops = _hand_count_loops(poses, times)
    rows = list(csv.DictReader(open(out / "detections" / "scancontext_00.csv")))
    assert len(rows) == len(poses) == m["queries"]
    thr = m["threshold"]
    tp = fp = 0
    for i, row in enumerate(rows):
        cand, score = int(row["candidate"]), float(row["score"])
        if cand >= 0 and score >= thr:
            if cand in loops[i]:
                tp += 1
            else:
                fp += 1
    n_loops = sum(1 for s in loops if s)
    assert m["loops"] == n_loops > 0
    assert (m["tp"], m["fp"]) == (tp, fp)
    assert m["precision"] == pytest.approx(tp / max(tp + fp, 1) if tp + fp else 1.0)
    assert m["recall"] == pytest.approx(tp / n_loops)
    # Scan Context finds most of these clean, rotation-invariant revisits, in both directions.
    assert m["recall_at_1"] > 0.6
    assert m["by_direction"]["opposite"]["loops"] > 0 and m["by_direction"]["same"]["loops"] > 0
    assert m["by_direction"]["opposite"]["recall_at_1"] > 0.4
    assert m["yaw_error_deg"] < 10


def test_old_method_list_form_is_refused_with_the_new_one():
    cmd = [sys.executable, str(ROOT / "scripts" / "eval_loop_closure.py"),
           "loop=lcnet,scancontext", "denoisers=[none]"]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert res.returncode != 0 and "loops=[lcnet,scancontext]" in res.stderr


def test_a_sequence_of_another_sensor_is_scored_at_that_sensors_validation_threshold(tmp_path):
    import yaml

    test_root, val_root = tmp_path / "test", tmp_path / "val"
    meta = {"sensor_config": {"name": "vlp16", "rows": 16, "fov_up_deg": 15.0,
                              "fov_down_deg": -15.0, "columns": 1800}}  # fmt: skip
    for root, name, seed in ((test_root, "00", 1), (test_root, "01", 4), (val_root, "19", 2),
                             (val_root, "35", 3), (val_root, "36", 5)):  # fmt: skip
        _write_sequence(root, name, seed)
        if name in ("00", "35", "36"):  # vlp16; 01 and 19 record no sensor
            (root / "sequences" / name / "meta.yaml").write_text(yaml.safe_dump(meta))
    out = tmp_path / "run"
    cmd = [
        sys.executable, str(ROOT / "scripts" / "eval_loop_closure.py"),
        f"dataset.root={test_root}", "sequences=[00,01]", f"val_root={val_root}",
        f"sensor_val_root={val_root}", "sensor_val_sequences={vlp16: ['35', '36']}",
        "loops=[scancontext]", "denoisers=[none]", "keyframes.min_distance=0.5",
        "progress=false", f"out_dir={out}", "cache_dir=null",
    ]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    got = json.loads((out / "results.json").read_text())["results"]["scancontext"]
    assert got["00"]["val_sequence"] == "val/35+36" and got["01"]["val_sequence"] == "val/19"
    # one threshold chosen over both validation sequences' queries pooled, each scored at it
    assert got["00"]["threshold"] == got["val:35"]["threshold"] == got["val:36"]["threshold"]
    assert got["01"]["threshold"] == pytest.approx(got["val:19"]["f1_max_threshold"])
    assert 0 <= got["00"]["f1"] <= got["00"]["f1_max"] + 1e-9
    # a sensor's validation sequence cannot also be a test sequence
    bad = [*cmd[:2], f"dataset.root={val_root}", "sequences=[35]", *cmd[4:-2],
           f"out_dir={tmp_path / 'bad'}", "cache_dir=null"]  # fmt: skip
    res = subprocess.run(bad, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert res.returncode != 0 and "validation sequence of vlp16" in res.stderr
