"""The real-data checks (dlc.eval.real_checks): metrics on hand-made scans with known labels, the
label maps, the intensity contract on a 0-255 folder, pass / fail, and a short run on
../shared/data (skipped when it is absent)."""

import numpy as np
import pytest
from omegaconf import OmegaConf

from dlc.denoise.base import Denoiser
from dlc.eval.denoise_metrics import LabelMap
from dlc.eval.real_checks import (
    checkpoint_labels,
    checks,
    kitti_clouds,
    narrow_field_checks,
    narrow_field_row,
    run,
    score_clouds,
    wads_clouds,
)
from dlc.eval.script_config import compose_option
from dlc.io import labels as labels_mod
from dlc.io.kitti import write_labels, write_scan


class BrightRemover(Denoiser):
    """Removes every point whose intensity is above 0.5 (so the test decides what goes)."""

    name = "bright"

    def filter(self, points):
        return points[:, 3] <= 0.5, None, None


def wads_map() -> LabelMap:
    return LabelMap.from_config(compose_option("label_map", "wads"))


def test_label_maps():
    wads = wads_map()
    instance = np.uint32(7 << 16)  # SemanticKITTI's instance id in the upper 16 bits
    labels = np.array([110, 111, 40, 0, 110 | instance, 50 | instance], np.uint32)
    np.testing.assert_array_equal(wads.is_noise(labels), [1, 0, 0, 0, 1, 0])
    np.testing.assert_array_equal(wads.display(labels), [1, 0, 0, 0, 1, 0])
    assert wads.display_names() == ["real", "falling snow"]
    dlc = LabelMap.from_config(compose_option("label_map", "dlc"))
    np.testing.assert_array_equal(dlc.is_noise(np.array([0, 1, 2, 3, 4, 110])), [0, 1, 1, 1, 1, 0])
    np.testing.assert_array_equal(dlc.display(np.array([0, 1, 2, 3, 4])), [0, 1, 2, 3, 4])
    # the simulator's label map scores what D-Net is trained to remove: every non-clean class
    every_class = np.array(sorted(labels_mod.NAMES), np.uint32)
    np.testing.assert_array_equal(dlc.is_noise(every_class), labels_mod.is_noise(every_class))
    assert dlc.display_names()[1:] == [labels_mod.NAMES[c] for c in sorted(labels_mod.NAMES)[1:]]


def test_score_clouds_by_hand():
    # 10 points: 3 falling snow, 2 accumulated snow, 5 road; the remover takes 2 snow flakes,
    # one accumulated-snow point and nothing else: tp 2, fp 1, fn 1, tn 6
    labels = np.array([110, 110, 110, 111, 111, 40, 40, 40, 40, 40], np.uint32)
    bright = np.array([1, 1, 0, 1, 0, 0, 0, 0, 0, 0], bool)
    pts = np.c_[np.arange(10.0), np.zeros((10, 2)), np.where(bright, 0.9, 0.1)].astype(np.float32)
    got = score_clouds(BrightRemover(), [(pts, wads_map().is_noise(labels))])
    assert (got["tp"], got["fp"], got["fn"], got["tn"]) == (2, 1, 1, 6)
    assert got["precision"] == pytest.approx(2 / 3) and got["recall"] == pytest.approx(2 / 3)
    assert got["f1"] == pytest.approx(2 / 3)
    assert got["real_kept"] == pytest.approx(6 / 7) and got["removed"] == pytest.approx(0.3)
    # two clouds pool; an unlabelled cloud gives the removed fraction only
    twice = score_clouds(BrightRemover(), [(pts, wads_map().is_noise(labels))] * 2)
    assert twice["tp"] == 4 and twice["points"] == 20 and twice["clouds"] == 2
    unlabelled = score_clouds(BrightRemover(), [(pts, None)])
    assert unlabelled["removed"] == pytest.approx(0.3) and "f1" not in unlabelled


def test_checks_pass_and_fail():
    targets = OmegaConf.create({"kitti_max_removed": 0.05, "wads_min_f1": 0.7,
                                "wads_min_real_kept": 0.95, "wads_intensity": "auto",
                                "wads_voxel_m": 0})  # fmt: skip
    wads = {"data": "WADS snow scan", "intensity": "auto", "voxel_m": 0.0}
    rows = [
        {"data": "KITTI local maps", "method": "dnet", "removed": 0.04},
        {**wads, "method": "dnet", "f1": 0.75, "real_kept": 0.94},
        {**wads, "intensity": "raw", "method": "dnet", "f1": 0.1, "real_kept": 0.5},
        {**wads, "method": "ror", "f1": 0.8, "real_kept": 0.79},
        {**wads, "method": "sor", "f1": 0.02, "real_kept": 0.98},
    ]
    got = {c["check"]: c["passed"] for c in checks(rows, ["dnet"], ["sor", "ror"], targets)}
    assert got == {"KITTI local maps: removed": True, "WADS F1": True,
                   "WADS real points kept": False, "WADS F1 above SOR/ROR/DROR": False}  # fmt: skip
    assert checks(rows[:1], ["dnet"], ["sor"], targets)[0]["passed"]
    assert checks([], ["dnet"], ["sor"], targets) == []  # skipped data: no checks


def test_checkpoint_labels():
    assert checkpoint_labels(["checkpoints/denoise_net.pt"]) == {
        "dnet": "checkpoints/denoise_net.pt"
    }
    two = checkpoint_labels(["checkpoints/denoise_net.pt", "runs/a/best.ckpt"])
    assert list(two) == ["dnet[denoise_net]", "dnet[best]"]
    same = checkpoint_labels(["runs/a/best.ckpt", "runs/b/best.ckpt"])
    assert list(same) == ["dnet[a/best]", "dnet[b/best]"]


def test_wads_clouds_intensity_contract(tmp_path):
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-20, 20, (500, 3)), rng.integers(0, 256, 500)].astype(np.float32)
    labels = np.where(rng.uniform(size=500) < 0.2, 110, 40).astype(np.uint32)
    write_scan(tmp_path / "scan.bin", pts)
    write_labels(tmp_path / "scan.label", labels)
    cfg = OmegaConf.create({"label_map": "wads", "intensity": ["auto", "raw", 255],
                            "voxels_m": [0, 5.0]})  # fmt: skip
    got = wads_clouds(tmp_path, cfg)
    scale, [(auto, noise)] = got[("auto", 0.0)]
    assert scale == 255.0
    np.testing.assert_allclose(auto[:, 3], pts[:, 3] / 255, rtol=1e-6)
    np.testing.assert_array_equal(noise, labels == 110)
    raw_scale, [(raw, _)] = got[("raw", 0.0)]
    assert raw_scale is None and raw[:, 3].max() == pts[:, 3].max() > 1
    np.testing.assert_allclose(got[("255", 0.0)][1][0][0], auto)
    _, [(thin, thin_noise)] = got[("auto", 5.0)]
    assert len(thin) < len(pts)
    rows = [np.flatnonzero((pts[:, :3] == p[:3]).all(axis=1))[0] for p in thin]
    np.testing.assert_array_equal(thin_noise, labels[rows] == 110)  # labels follow their points


def test_wads_augmentations_change_what_they_name(tmp_path):
    """Each wads.augment entry: a gain scales (and clips) intensities only, keep thins points
    and labels together, range noise moves points along their rays only; the augmented rows
    sit beside the target rows, which the checks still read."""
    from dlc.eval.real_checks import augment_cloud, find_row, wads_rows

    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-20, 20, (400, 3)), rng.uniform(0, 1, 400)].astype(np.float32)
    noise = rng.uniform(size=400) < 0.2
    bright, same = augment_cloud(pts, noise, {"gain": 3.0}, rng)
    np.testing.assert_array_equal(bright[:, :3], pts[:, :3])
    np.testing.assert_array_equal(same, noise)
    np.testing.assert_allclose(bright[:, 3], np.minimum(pts[:, 3] * 3, 1), rtol=1e-6)
    thin, thin_noise = augment_cloud(pts, noise, {"keep": 0.5}, rng)
    assert 120 < len(thin) < 280 and len(thin_noise) == len(thin)
    rows = [np.flatnonzero((pts == p).all(axis=1))[0] for p in thin]
    np.testing.assert_array_equal(thin_noise, noise[rows])
    moved, _ = augment_cloud(pts, noise, {"range_sigma_m": 0.03}, rng)
    unit = pts[:, :3] / np.linalg.norm(pts[:, :3], axis=1, keepdims=True)
    np.testing.assert_allclose(moved[:, :3] / np.linalg.norm(moved[:, :3], axis=1,
                               keepdims=True), unit, atol=1e-5)  # fmt: skip
    step = np.linalg.norm(moved[:, :3], axis=1) - np.linalg.norm(pts[:, :3], axis=1)
    assert 0.02 < step.std() < 0.04

    raw = np.c_[pts[:, :3], np.round(pts[:, 3] * 255)].astype(np.float32)
    write_scan(tmp_path / "scan.bin", raw)
    write_labels(tmp_path / "scan.label", np.where(noise, 110, 40).astype(np.uint32))
    cfg = OmegaConf.create({
        "wads": {"label_map": "wads", "intensity": ["auto"], "voxels_m": [0],
                 "augment": [{"name": "thinned", "keep": 0.5}]},
        "targets": {"wads_intensity": "auto", "wads_voxel_m": 0},
    })  # fmt: skip

    class Near(Denoiser):
        name = "near"

        def filter(self, points):
            return np.linalg.norm(points[:, :3], axis=1) < 20.0, None, None

    got = wads_rows(tmp_path, cfg, {"near": Near()}, [])
    assert [r["data"] for r in got] == ["WADS snow scan", "WADS snow scan, thinned"]
    assert got[1]["points"] < got[0]["points"] == 400
    assert find_row(got, data="WADS snow scan", method="near") is got[0]


def test_kitti_clouds_keyframe_rule(tmp_path):
    from test_denoise_data import write_tiny_sequence

    write_tiny_sequence(tmp_path, "00", frames=6)  # 0.5 m per frame along x
    cfg = OmegaConf.create({"sequence": "00", "frames": None, "scan_correction": "none",
                            "scan_voxel_m": 0.2, "intensity_scale": "auto"})  # fmt: skip
    keyframes = {"distance_m": 2.0, "rotation_deg": 15.0, "voxel_size_m": 0.2}
    clouds, scale = kitti_clouds(tmp_path, cfg, keyframes)
    # keyframes at x = 0 and 2 m (frames 0 and 4): maps of scan 0 and of scans 1-4
    assert scale == 1.0 and len(clouds["local maps"]) == 2 and len(clouds["single scans"]) == 6
    first, second = clouds["local maps"][0][0], clouds["local maps"][1][0]
    assert len(first) == len(clouds["single scans"][0][0]) and len(second) > len(first)
    cfg.frames = 3
    clouds, _ = kitti_clouds(tmp_path, cfg, keyframes)
    assert len(clouds["local maps"]) == 1 and len(clouds["single scans"]) == 3


def test_real_data_run(shared_data, tmp_path):
    """The WADS scan as published (README: 115,881 points, 14,276 falling snow; ROR F1 0.20,
    keeps 79 % of the real points) and 4 real KITTI scans, ROR only (a few seconds)."""
    cfg = OmegaConf.load(compose_path("bench_real.yaml"))
    cfg.shared, cfg.out_dir, cfg.threads = str(shared_data), str(tmp_path), 1
    cfg.checkpoints, cfg.classical = [], ["ror"]
    cfg.kitti.frames, cfg.wads.voxels_m, cfg.wads.intensity = 4, [0], ["auto"]
    res = run(cfg)
    wads = next(r for r in res["rows"] if r["data"] == "WADS snow scan")
    assert wads["scale"] == 255.0 and wads["points"] == 115881
    assert wads["tp"] + wads["fn"] == 14276
    assert wads["f1"] == pytest.approx(0.20, abs=0.03)
    assert wads["real_kept"] == pytest.approx(0.79, abs=0.02)
    kitti = {r["data"]: r for r in res["rows"] if r["data"].startswith("KITTI")}
    assert kitti["KITTI single scans"]["clouds"] == 4 and kitti["KITTI local maps"]["scale"] == 1.0
    assert kitti["KITTI local maps"]["clouds"] == 2  # ~0.86 m per frame: keyframes 0 and 3
    assert (tmp_path / "results.json").is_file() and "| WADS snow scan |" in (
        tmp_path / "results.md"
    ).read_text()


def test_absent_data_is_skipped(tmp_path, capsys):
    cfg = OmegaConf.load(compose_path("bench_real.yaml"))
    cfg.shared, cfg.out_dir, cfg.checkpoints = str(tmp_path / "nothing"), str(tmp_path), []
    res = run(cfg)
    assert res["rows"] == [] and len(res["skipped"]) == 3
    out = capsys.readouterr().out
    assert "KITTI check skipped" in out and "narrow-field check skipped" in out


def compose_path(name: str):
    from dlc.config_path import config_dir

    return config_dir() / name


def test_narrow_field_run_as_a_user_runs_it(tmp_path):
    """The narrow-field check runs run_slam on a folder of scans with its poses and times and
    only the given overrides: the odometry range comes from the scans (sensor=auto), the
    revisits and loops from its run folder."""
    from slam_fixtures import tiny_synthetic

    from dlc.io import GenericFolderSequence, KittiSequence
    from dlc.slam.odometry_range import range_profile

    seq_dir = tiny_synthetic(tmp_path) / "sequences" / "00"
    poses = KittiSequence(seq_dir.parent.parent, "00").poses  # LiDAR frame
    np.savetxt(tmp_path / "poses.txt", poses[:, :3, :].reshape(len(poses), 12))
    node = OmegaConf.create({"scans": str(seq_dir / "velodyne"), "poses": "poses.txt",
                             "times": str(seq_dir / "times.txt"), "progress": False,
                             "overrides": ["pipeline=full", "denoiser=sor",
                                           "loop=scancontext"]})  # fmt: skip
    row = narrow_field_row(tmp_path, node, tmp_path / "out")
    expected = range_profile(GenericFolderSequence(seq_dir / "velodyne")).odometry_max_range_m
    assert row["odometry_max_range_m"] == expected
    assert np.isfinite(row["ate_rmse_m"]) and row["ate_rmse_m"] < 0.5
    assert 0 <= row["linked"] <= row["revisits"] and row["false_loops"] == 0
    assert row["denoiser"] == "sor" and 0.0 < row["denoiser_removed"] < 0.2
    assert (tmp_path / "out" / "narrow_field" / "loops.csv").exists()
    assert "denoiser=sor" in row["command"]


def test_narrow_field_pass_and_fail():
    targets = OmegaConf.create({"narrow_max_ate_m": 0.2, "narrow_min_linked": 0.5})
    row = {"ate_rmse_m": 0.13, "revisits": 4, "linked": 2, "false_loops": 0}
    assert [c["passed"] for c in narrow_field_checks(row, targets)] == [True, True, True]
    row = {"ate_rmse_m": 0.25, "revisits": 4, "linked": 1, "false_loops": 1}
    assert [c["passed"] for c in narrow_field_checks(row, targets)] == [False, False, False]
    no_revisit = {"ate_rmse_m": 0.1, "revisits": 0, "linked": 0, "false_loops": 0}
    assert not narrow_field_checks(no_revisit, targets)[1]["passed"]
