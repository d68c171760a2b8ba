"""scripts/view_run.py on a hand-made run folder: the .rrd it writes loads back with rerun and
holds the trajectory, ground truth, loops, map and per-keyframe points; what is missing is
said in notes."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from rerun.chunk import RrdReader

from dlc.errors import ConfigError
from dlc.eval.viewer import read_keyframe_points, view_run
from dlc.io.kitti import write_pose_matrix_file, write_scan
from dlc.io.ply import write_ply
from dlc.slam.outputs import LOOP_COLUMNS, keyframe_points_path

REPO = Path(__file__).resolve().parents[1]
FRAMES, MAP_POINTS = 6, 50


def _poses(offset_y: float = 0.0) -> np.ndarray:
    poses = np.tile(np.eye(4), (FRAMES, 1, 1))
    poses[:, 0, 3] = np.arange(FRAMES) * 1.5
    poses[:, 1, 3] = offset_y
    return poses


def _loop(query, candidate, accepted, reason):
    row = dict.fromkeys(LOOP_COLUMNS, "0")
    row.update(query=query, candidate=candidate, query_frame=2 * query,
               candidate_frame=2 * candidate, accepted=int(accepted), gt_distance_m="",
               reason=reason)  # fmt: skip
    return row


def make_run(root: Path, with_points: bool = True, dataset_ok: bool = True) -> Path:
    """A run folder as dlc.slam.outputs documents it: 6 frames, 3 keyframes, two loops."""
    run, scans = root / "run", root / "scans"
    (run / ".hydra").mkdir(parents=True)
    scans.mkdir()
    est = _poses(0.1)
    rows = [f"{0.1 * i:.9f} {p[0, 3]} {p[1, 3]} {p[2, 3]} 0 0 0 1" for i, p in enumerate(est)]
    (run / "poses_tum.txt").write_text("\n".join(rows) + "\n")
    write_pose_matrix_file(run / "poses_kitti.txt", est)
    kf = ["# id frame_index time_s world_T_lidar(3x4 row-major)"]
    kf += [f"{k} {2 * k} {0.2 * k} " + " ".join(map(str, est[2 * k, :3].ravel())) for k in range(3)]
    (run / "keyframes.txt").write_text("\n".join(kf) + "\n")
    with open(run / "loops.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=LOOP_COLUMNS)
        w.writeheader()
        w.writerows([_loop(2, 0, True, ""), _loop(1, 0, False, "fitness")])
    (run / "timing.csv").write_text("frame,odometry,total\n" + "".join(
        f"{i},{i + 1}.0,{i + 1}.5\n" for i in range(FRAMES)))  # fmt: skip
    xyz = np.random.default_rng(0).uniform(-5, 5, (MAP_POINTS, 3))
    write_ply(run / "map.ply", {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                "intensity": np.linspace(0, 1, MAP_POINTS)})  # fmt: skip
    (run / "metrics.json").write_text(json.dumps({"frames": FRAMES, "ate_rmse_m": 0.1}))
    for i in range(FRAMES):
        write_scan(scans / f"{i:06d}.bin", np.ones((4, 4), np.float32))
    write_pose_matrix_file(root / "gt.txt", _poses())
    dataset = {"_target_": "dlc.io.GenericFolderSequence", "poses": str(root / "gt.txt"),
               "path": str(scans if dataset_ok else root / "gone")}  # fmt: skip
    OmegaConf.save({"dataset": dataset}, run / ".hydra" / "config.yaml")
    if with_points:
        (run / "keyframes").mkdir()
        for k in (0, 2):  # keyframe 1 has none: shown are those the run wrote
            np.save(keyframe_points_path(run, k, "kept"), np.zeros((7, 4), np.float32))
            np.save(keyframe_points_path(run, k, "removed"), np.ones((3, 4), np.float32))
    return run


def logged(rrd: Path) -> dict[str, list]:
    """Entity path -> its record batches, read back from the .rrd with rerun."""
    out: dict[str, list] = {}
    for chunk in RrdReader(rrd).stream():
        out.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return out


def sizes(batches: list, column: str) -> list[int]:
    """Per logged row, the number of elements (points, strips) of ``column``."""
    return [len(x) for rb in batches for x in rb.column(column).to_pylist()]


def test_view_run_script_writes_an_rrd_that_loads_back(tmp_path):
    run = make_run(tmp_path)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([sys.executable, str(REPO / "scripts" / "view_run.py"), f"out_dir={run}"],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path,
                       env={**env, "OMP_NUM_THREADS": "1"})  # fmt: skip
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert "note:" not in p.stdout and f"wrote {run / 'run.rrd'}" in p.stdout
    ent = logged(run / "run.rrd")
    strips = ent["/world/estimate"][0].column("LineStrips3D:strips").to_pylist()
    assert [len(s) for s in strips[0]] == [FRAMES]  # one strip through every frame
    assert np.allclose(np.array(strips[0][0])[:, 1], 0.1)
    gt = ent["/world/ground_truth"][0].column("LineStrips3D:strips").to_pylist()[0][0]
    assert len(gt) == FRAMES and np.allclose(np.array(gt)[:, 1], 0.0)
    assert sizes(ent["/world/loops/accepted"], "LineStrips3D:strips") == [1]
    assert sizes(ent["/world/loops/rejected"], "LineStrips3D:strips") == [1]
    labels = ent["/world/loops/rejected"][0].column("LineStrips3D:labels").to_pylist()
    assert labels == [["1->0 fitness"]]
    assert sizes(ent["/world/map"], "Points3D:positions") == [MAP_POINTS]
    assert sizes(ent["/world/keyframes"], "Points3D:positions") == [3]
    assert sizes(ent["/world/keyframe/kept"], "Points3D:positions") == [7, 7]
    assert sizes(ent["/world/keyframe/removed"], "Points3D:positions") == [3, 3]
    kept_frames = [f for rb in ent["/world/keyframe/kept"] for f in rb.column("frame").to_pylist()]
    assert kept_frames == [0, 4]  # at the frames of keyframes 0 and 2
    assert sum(rb.num_rows for rb in ent["/world/lidar"]) == FRAMES
    assert {"frame", "time"} <= set(ent["/world/lidar"][0].schema.names)  # both timelines
    assert sum(rb.num_rows for rb in ent["/timing/frame_ms"]) == FRAMES


def cfg(run: Path, **kw):
    base = {"out_dir": str(run), "save": str(run / "v.rrd"), "live": False, "connect": None,
            "ground_truth": True, "keyframe_points": True, "keyframe_stride": 1}  # fmt: skip
    return OmegaConf.create({**base, **kw})


def test_missing_ground_truth_and_points_are_notes(tmp_path, monkeypatch):
    run = make_run(tmp_path, with_points=False, dataset_ok=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = view_run(cfg(run, live=True))
    notes = " | ".join(out["notes"])
    assert "no ground truth: the dataset of" in notes and "gone" in notes
    assert "showing the map only" in notes and "no display" in notes
    ent = logged(Path(out["rrd"]))
    assert "/world/ground_truth" not in ent and "/world/keyframe/kept" not in ent
    assert sizes(ent["/world/map"], "Points3D:positions") == [MAP_POINTS]
    text = ent["/run/notes"][0].column("TextDocument:text").to_pylist()[0]
    assert "showing the map only" in str(text)
    with pytest.raises(ConfigError, match="nothing to do"):
        view_run(cfg(run, save=None))


@pytest.mark.slow
def test_dnet_training_logs_validation_point_clouds(tmp_path):
    """A smoke D-Net training writes TensorBoard mesh summaries of a validation patch."""
    from hydra import compose, initialize_config_dir
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from tensorboard.util.tensor_util import make_ndarray
    from test_denoise_data import write_tiny_sequence

    from dlc.config_path import config_dir
    from dlc.train.denoise_task import MESH_COLORS
    from dlc.train.run import train

    for name, seed in (("10", 0), ("19", 1)):
        write_tiny_sequence(tmp_path / "syn", name, seed=seed)
    overrides = ["experiment=smoke", f"data.root={tmp_path / 'syn'}", "data.train_sequences=[10]",
                 "data.stride=2", f"data.cache_dir={tmp_path / 'cache'}", "trainer.epochs=1",
                 "model.widths=[8,16,32]", "model.lstm_hidden=16", "model.head=[16]"]  # fmt: skip
    root = config_dir()
    with initialize_config_dir(str(root / "train" / "denoise"), version_base="1.3"):
        cfg = compose("train", [*overrides, f"hydra.searchpath=[file://{root}]"])
    train(cfg, out_dir=tmp_path / "run")
    (events,) = (tmp_path / "run" / "tb").glob("events.*")
    acc = EventAccumulator(str(events), size_guidance={"tensors": 0})
    acc.Reload()
    for tag in ("val/patch_label", "val/patch_output"):
        assert acc.SummaryMetadata(f"{tag}_VERTEX").plugin_data.plugin_name == "mesh"
        vertices = acc.Tensors(f"{tag}_VERTEX")[-1]
        colors = acc.Tensors(f"{tag}_COLOR")[-1]
        assert vertices.step == 1 and len(vertices.tensor_proto.tensor_shape.dim) == 3
        rgb = make_ndarray(colors.tensor_proto)
        assert rgb.shape == (1, 64, 3)  # the smoke patches' 64 query points
        assert {tuple(c) for c in rgb[0]} <= set(MESH_COLORS.values())


def test_a_full_run_writes_the_points_the_viewer_shows(tmp_path):
    """pipeline=full with save_keyframe_points=true: every denoised keyframe's kept and removed
    points land in keyframes/, they split one local map (SOR on their union keeps exactly the
    kept ones), and view_run logs them instead of noting their absence."""
    from slam_fixtures import tiny_synthetic

    from dlc.denoise import SOR

    root = tiny_synthetic(tmp_path)
    out = tmp_path / "run"
    cmd = [sys.executable, str(REPO / "scripts" / "run_slam.py"), "dataset=synthetic",
           f"dataset.root={root}", "pipeline=full", "denoiser=sor", "loop=none",
           "pipeline.stages.0.asynchronous=false", "pipeline.stages.0.save_keyframe_points=true",
           "progress=false", "plots=false", f"out_dir={out}"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO,
                          env={**os.environ, "OMP_NUM_THREADS": "1"}, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = (out / "keyframes.txt").read_text().splitlines()
    n_keyframes = sum(1 for line in lines if line and not line.startswith("#"))
    assert n_keyframes > 3
    for k in range(n_keyframes):
        pts = read_keyframe_points(out, k)
        assert pts is not None, f"keyframe {k} has no kept/removed points"
        union = np.concatenate([pts["kept"], pts["removed"]])
        again = SOR()(union)
        assert again.kept.sum() == len(pts["kept"]) and again.kept[: len(pts["kept"])].all()
    result = view_run(cfg(out, save=str(tmp_path / "run.rrd")))
    assert not any("kept/removed" in note for note in result["notes"])
