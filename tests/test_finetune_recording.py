"""Fine-tune on your own recording (scripts/finetune_recording.py): the split of a recording
into training and a held-back part, the refusals (no poses, too short, no revisits), the
composed config, and a tiny fine-tune end to end on a simulated two-lap recording laid out as a
user's folder of scans with poses.txt and times.txt."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from dlc.config_path import config_dir
from dlc.data.loop_pairs import check_split, split_recording
from dlc.errors import ConfigError, DataError
from dlc.geometry.se3 import make_pose
from dlc.io.kitti import write_scan, write_times

REPO = Path(__file__).resolve().parents[1]
#: two laps of one 15 x 18 m block (VLP-16, 180 columns): the second lap revisits every side
ROUTE = [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [1, 1], [0, 1]]
#: the test recording's settings: keyframes 3 m apart, revisits 10 s apart (a lap is ~14 s)
SETTINGS = ["data.min_distance=3.0", "data.revisit_gap_s=10", "data.val_fraction=0.2"]


def write_folder(src_root: Path, dest: Path, frames: slice = slice(None, None, 2),
                 poses: bool = True) -> Path:  # fmt: skip
    """A simulated KITTI-layout sequence ``00`` as a user's recording: ``scans/*.bin``,
    ``poses.txt`` (world_T_lidar, KITTI 3x4 rows) and ``times.txt``, every other frame."""
    from dlc.io import KittiSequence

    seq = KittiSequence(src_root, "00")
    idx = np.arange(len(seq))[frames]
    for j, i in enumerate(idx):
        write_scan(dest / "scans" / f"{j:06d}.bin", seq[int(i)].points)
    if poses:
        rows = seq.poses[idx, :3, :].reshape(len(idx), 12)
        np.savetxt(dest / "poses.txt", rows, fmt="%.9f")
    write_times(dest / "times.txt", seq.times[idx])
    return dest


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """Two laps around a block (~200 m in 39 s), as a folder of scans with poses and times."""
    from dlc.sim import base_config, generate_sequence

    cfg = base_config(scene="urban", sensor="vlp16", frames="route", seed=11, route=ROUTE)
    cfg["scene"].update({"blocks_x": 1, "blocks_y": 1, "block_size_m": [15.0, 18.0]})
    cfg["sensor"]["columns"] = 180
    base = tmp_path_factory.mktemp("recording")
    generate_sequence(cfg, base / "sim", "00", progress=False)
    return write_folder(base / "sim", base / "folder")


def dataset_args(folder: Path, poses: bool = True) -> list[str]:
    args = ["dataset=generic", f"dataset.path={folder / 'scans'}",
            f"dataset.times={folder / 'times.txt'}"]  # fmt: skip
    return [*args, f"dataset.poses={folder / 'poses.txt'}"] if poses else args


def finetune(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(REPO / "scripts" / "finetune_recording.py"), *args]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=cwd, env=env)


def composed(overrides: list[str]):
    root = config_dir()
    with initialize_config_dir(str(root / "train" / "loopnet"), version_base="1.3"):
        return compose("train", ["experiment=finetune_recording", *overrides,
                                 f"hydra.searchpath=[file://{root}]"])  # fmt: skip


def square_laps(laps: float, side_m: float = 20.0, step_m: float = 2.0,
                speed_mps: float = 1.0) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Keyframe poses (world_T_lidar) ``step_m`` apart around a square, ``laps`` times, and
    their times at ``speed_mps``."""
    per_side = int(side_m / step_m)
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * side_m
    pts = []
    for k in range(int(round(laps * 4 * per_side))):
        side, j = divmod(k % (4 * per_side), per_side)
        a, b = corners[side], corners[(side + 1) % 4]
        pts.append(a + (b - a) * j / per_side)
    poses = np.stack([make_pose(np.eye(3), [x, y, 0.0]) for x, y in pts])
    return poses, np.arange(len(poses)) * step_m / speed_mps


def test_the_split_holds_back_the_tail_and_its_places_and_keeps_revisits_on_both_sides():
    poses, times = square_laps(2.5)  # 100 keyframes, 2 m apart, a lap every 80 s
    split = split_recording(poses, times, val_fraction=0.2, holdout_m=8.0, radius_m=4.0,
                            gap_s=30.0, min_travelled_m=8.0)  # fmt: skip
    assert split.held_back.sum() == 20 and split.held_back[-20:].all()  # the tail, in time
    assert not (split.train & split.held_back).any() and not (split.train & split.excluded).any()
    pos = poses[:, :3, 3]
    for q in np.flatnonzero(split.held_back):  # no held-back place is a training keyframe
        assert np.linalg.norm(pos[split.train] - pos[q], axis=1).min() >= 8.0
    assert split.train_revisits > 0 and split.held_back_revisits == 20
    check_split(
        split, "rec", min_keyframes=20, min_train_revisits=3, min_held_back_revisits=3, gap_s=30.0
    )
    assert split.validation.sum() == split.held_back.sum() + split.excluded.sum()


def test_a_recording_that_returns_once_at_its_end_is_refused_naming_the_training_side():
    poses, times = square_laps(1.3)  # one lap, then back over the start: revisits at the end
    split = split_recording(poses, times, 0.3, 8.0, 4.0, 30.0, 8.0)
    assert split.held_back_revisits > 0 and split.train_revisits == 0
    with pytest.raises(DataError, match="too few revisits in the training part") as err:
        check_split(split, "rec", 10, 3, 3, 30.0)
    assert str(err.value).startswith("rec:") and "data.min_train_revisits=0" in str(err.value)
    check_split(split, "rec", 10, 0, 3, 30.0)  # same-pass pairs alone, when asked for
    # the same with its revisits moved out of reach of the gap: nothing to validate either
    split = split_recording(poses, times, 0.3, 8.0, 4.0, 1e6, 8.0)
    with pytest.raises(DataError, match="held-back part"):
        check_split(split, "rec", 10, 3, 3, 1e6)


def test_a_short_recording_is_refused_as_too_short():
    poses, times = square_laps(0.5)
    split = split_recording(poses, times, 0.3, 8.0, 4.0, 30.0, 8.0)
    with pytest.raises(DataError, match="too short to fine-tune on .*data.min_distance"):
        check_split(split, "rec", 20, 3, 3, 30.0)


def test_the_fine_tuning_config_composes_for_folders_and_bags(tmp_path):
    from hydra.utils import instantiate

    from dlc.train.loopnet_task import RecordingLoopData

    cfg = composed(["dataset.path=x"])
    assert cfg.dataset._target_ == "dlc.io.GenericFolderSequence" and cfg.sensor.name == "auto"
    assert cfg.data._target_ == "dlc.train.loopnet_task.RecordingLoopData"
    assert cfg.init_from == "auto" and cfg.trainer.optimizer.lr < 1e-3
    init = {"wide": "checkpoints/lc_net.pt", "narrow": "checkpoints/lc_net_narrow.pt"}
    assert dict(cfg.data.init_checkpoints) == init
    assert str(cfg.out_dir).startswith("outputs/finetune_recording/")
    assert cfg.finetune.loop == "lcnet" and cfg.finetune.verification == "open3d"
    bag = composed(["dataset=rosbag", "dataset.path=rec.bag", "sensor=livox_avia"])
    assert bag.data.dataset._target_ == "dlc.io.RosbagSequence"
    assert bag.sensor.name == "livox_avia"  # sensor=NAME wins over the dataset's auto
    # a folder without poses: the data node refuses naming dataset.poses
    (tmp_path / "scans").mkdir()
    write_scan(tmp_path / "scans" / "000000.bin", np.ones((10, 4), np.float32))
    cfg = composed([f"dataset.path={tmp_path / 'scans'}"])
    data = instantiate(cfg.data, _convert_="all")
    assert isinstance(data, RecordingLoopData)
    with pytest.raises(ConfigError, match=r"^dataset.poses is not set"):
        data.open()


@pytest.mark.slow
def test_fine_tune_on_a_recording_end_to_end(recording, tmp_path):
    """A few steps from the shipped LC-Net on a two-lap recording: the fine-tuned checkpoint,
    results.md with the shipped and fine-tuned held-back figures side by side, the thresholds
    and the run_slam overrides; checkpoints/ is left alone."""
    shipped = {p.name: p.stat().st_mtime_ns for p in (REPO / "checkpoints").glob("*.pt")}
    out = tmp_path / "out"
    tiny = ["data.epoch_size=16", "data.val_size=8", "data.gt_rows=16", "data.gt_cols=90",
            "trainer.batch_size=4", "trainer.epochs=1", "trainer.progress=false",
            "finetune.progress=false", f"data.cache_dir={tmp_path / 'cache'}"]  # fmt: skip
    res = finetune([*dataset_args(recording), *SETTINGS, *tiny, f"out_dir={out}"], REPO)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    from dlc.loop.lcnet import load_lcnet

    _, _, ckpt = load_lcnet(out / "lc_net.pt")
    assert ckpt["model_config"]["context_m"] == "auto"
    got = json.loads((out / "results.json").read_text())
    assert got["init_from"] == "checkpoints/lc_net.pt"  # a 360 deg VLP-16: the wide one
    split = got["split"]
    assert split["train_revisits"] >= 3 and split["held_back_revisits"] >= 3
    for label in ("shipped", "fine-tuned"):
        m = got["loops"][label]
        assert m["queries"] == split["held_back"] and m["loops"] > 0
        assert 0.0 <= m["f1_max"] <= 1.0 and 0.0 <= m["recall_at_1"] <= 1.0
    v = got["verification"]["none"]
    assert v["candidates"] > v["true"] > 0 and v["chosen"]["false_accepted"] == 0
    assert v["chosen"]["min_fitness"] >= 0.7  # never looser than configured
    assert set(got["verification"]) > {"none", "all"}  # D-Net's operating points were scored
    assert got["denoiser_operating_point"] in got["verification"]
    md = (out / "results.md").read_text()
    assert "| shipped |" in md and "| fine-tuned |" in md
    assert f"loop.checkpoint={out / 'lc_net.pt'}" in md
    assert f"loop.narrow_fov_checkpoint={out / 'lc_net.pt'}" in res.stdout
    assert "verification.min_fitness=" in res.stdout and "F1max" in res.stdout
    assert {p.name: p.stat().st_mtime_ns for p in (REPO / "checkpoints").glob("*.pt")} == shipped


def test_refusals_name_what_to_fix(recording, tmp_path):
    # no poses: before anything runs, naming dataset.poses
    res = finetune([*dataset_args(recording, poses=False), f"out_dir={tmp_path / 'a'}"], REPO)
    assert res.returncode == 2 and "error: dataset.poses is not set" in res.stderr
    # the output folder may not be the shipped checkpoints' (checked before Hydra makes it)
    from dlc.eval.finetune_recording import check_config

    cfg = composed([*dataset_args(recording), "out_dir=checkpoints/mine"])
    with pytest.raises(ConfigError, match="^out_dir=checkpoints/mine: inside .*checkpoints"):
        check_config(cfg)
    # the first 12 s alone: too short, one line naming the recording
    short = write_folder(recording.parent / "sim", tmp_path / "short", slice(0, 120, 2))
    res = finetune([*dataset_args(short), *SETTINGS, f"data.cache_dir={tmp_path / 'cache'}",
                    f"out_dir={tmp_path / 'b'}"], REPO)  # fmt: skip
    assert res.returncode == 2, res.stderr[-2000:]
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith(f"error: {short / 'scans'}: too short to fine-tune on"), line
