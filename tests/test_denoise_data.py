"""Denoising data: local maps, patches, two views, cache; a tiny KITTI-layout fixture."""

from pathlib import Path

import numpy as np
import pytest
import torch

from dlc.data.augment import inject_noise
from dlc.data.denoise_dataset import (
    DenoisePatches,
    PatchConfig,
    local_map_windows,
    paris_maps,
    sequence_local_map,
    synthetic_maps,
)
from dlc.errors import DataError
from dlc.geometry.se3 import make_pose, rotz
from dlc.io import KittiSequence
from dlc.io.kitti import write_calib, write_labels, write_poses, write_scan, write_times
from dlc.io.labels import CLEAN, GHOST, OUTLIER
from dlc.keyframes import keyframe_windows
from dlc.models import DenoiseNetConfig


def tiny_scene(rng, n=3000):
    """World points: ground z=0 and a wall y=6 (x in [-10, 20]); normals up / -y."""
    g = np.c_[rng.uniform(-10, 20, n), rng.uniform(-6, 6, n), np.zeros(n)]
    w = np.c_[rng.uniform(-10, 20, n // 2), np.full(n // 2, 6.0), rng.uniform(0, 3, n // 2)]
    return np.r_[g, w]


def write_tiny_sequence(root: Path, name: str = "10", frames: int = 6, seed: int = 0) -> Path:
    """KITTI-layout sequence with noisy scans, labels (outliers, ghosts behind the wall),
    clean returns and ground-truth poses; the sensor drives along x at 1.7 m height."""
    rng = np.random.default_rng(seed)
    seq = root / "sequences" / name
    world = tiny_scene(rng)
    poses = np.repeat(np.eye(4)[None], frames, 0)
    poses[:, 0, 3] = np.arange(frames) * 0.5
    poses[:, 2, 3] = 1.7
    for i in range(frames):
        local = world - poses[i, :3, 3]
        local = local[np.linalg.norm(local, axis=1) < 12]
        clean = np.c_[local, np.full(len(local), 0.5)].astype(np.float32)
        noisy = clean.copy()
        noisy[:, :3] += rng.normal(0, 0.01, (len(noisy), 3))
        k = len(clean) // 30
        d = clean[rng.integers(0, len(clean), k), :3]
        outl = d * rng.uniform(0.2, 0.9, (k, 1))
        ghost_src = clean[clean[:, 1] > 5.9][:k, :3].copy()
        ghost_src[:, 1] = 6.0 + (6.0 - ghost_src[:, 1]) + rng.uniform(0.5, 1.5, len(ghost_src))
        pts = np.r_[
            noisy, np.c_[outl, np.full(k, 0.1)], np.c_[ghost_src, np.full(len(ghost_src), 0.1)]
        ]
        lab = np.r_[np.full(len(noisy), CLEAN), np.full(k, OUTLIER), np.full(len(ghost_src), GHOST)]
        write_scan(seq / "velodyne" / f"{i:06d}.bin", pts.astype(np.float32))
        write_labels(seq / "labels" / f"{i:06d}.label", lab.astype(np.uint32))
        write_scan(seq / "clean" / f"{i:06d}.bin", clean)
    # scene mesh (world frame): ground 40 x 20 m and the wall, two triangles each
    v = np.array([[-15, -8, 0], [25, -8, 0], [25, 8, 0], [-15, 8, 0],
                  [-15, 6, 0], [25, 6, 0], [25, 6, 3], [-15, 6, 3]], float)  # fmt: skip
    tri = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]], np.int32)
    from dlc.io.ply import write_mesh

    write_mesh(seq / "mesh.ply", v, tri, np.zeros(4, np.uint8))
    write_calib(seq / "calib.txt", np.eye(4))
    write_times(seq / "times.txt", np.arange(frames) * 0.1)
    write_poses(root / "poses" / f"{name}.txt", poses, np.eye(4))
    return root


@pytest.fixture
def tiny_root(tmp_path):
    root = tmp_path / "syn"
    write_tiny_sequence(root, "10", seed=0)
    write_tiny_sequence(root, "19", seed=1)
    return root


MCFG = DenoiseNetConfig()
PCFG = PatchConfig(n_query=64, n_context=192, n_gt=96)


def test_local_map_in_keyframe_frame(tiny_root):
    seq = KittiSequence(tiny_root, "10")
    pts, lab, clean = sequence_local_map(seq, 5, 3)
    # ground plane at z = -1.7 in the keyframe's sensor frame, for all three scans
    ground = clean[np.abs(clean[:, 2] + 1.7) < 0.05]
    assert len(ground) > 0.5 * len(clean)
    assert len(pts) == len(lab) and len(pts) > len(seq[5].points)


def test_keyframe_windows_follow_the_pipeline_rule():
    """Keyframes every 2 m along x at 0.9 m per frame: each local map holds the scans since
    the previous keyframe, exactly as KeyframeBuilder cuts them."""
    poses = np.stack([make_pose(np.eye(3), [0.9 * i, 0.0, 0.0]) for i in range(12)])
    assert keyframe_windows(poses, 2.0) == [(0, 0), (1, 3), (4, 6), (7, 9)]
    turn = np.stack([make_pose(rotz(np.radians(10.0 * i)), [0, 0, 0]) for i in range(5)])
    assert keyframe_windows(turn, 2.0, 15.0) == [(0, 0), (1, 2), (3, 4)]


def test_local_map_windows_modes(tiny_root):
    seq = KittiSequence(tiny_root, "10")
    fixed = local_map_windows(seq, window=3)
    assert fixed[0] == (2, 3) and len(fixed) == len(seq) - 2
    by_keyframe = local_map_windows(seq, keyframe_distance_m=0.5)
    wins = keyframe_windows(seq.poses, 0.5)
    assert by_keyframe == [(last, last - first + 1) for first, last in wins[1:]]
    with pytest.raises(ValueError, match="window"):
        local_map_windows(seq)


def test_patches_two_views_and_targets(tiny_root, tmp_path):
    maps = synthetic_maps(tiny_root, ["10"], window=3, stride=2)
    ds = DenoisePatches(maps, MCFG, PCFG, patches_per_map=2, cache_dir=tmp_path / "cache")
    s = ds[0]
    assert s["xyz"].shape == (2, 192, 3) and s["nbr_small"].shape == (2, 64, 16)
    assert s["gt"].shape == (2, 96, 3) and s["noise"].shape == (2, 64)
    assert set(np.unique(s["noise"].numpy())) <= {0.0, 1.0}
    # the two views differ (augmentation) but are the same points up to a similarity
    a, b = s["xyz"][0].numpy(), s["xyz"][1].numpy()
    assert not np.allclose(a, b)
    da = np.linalg.norm(a[:, None] - a[None, :20], axis=2)
    db = np.linalg.norm(b[:, None] - b[None, :20], axis=2)
    ratio = np.median(db[da > 0.5] / da[da > 0.5])
    assert 0.8 < ratio < 1.25
    # small-scale neighbours lie within r_small (after augmentation, in that view)
    x = s["xyz"][0]
    d = torch.linalg.norm(x[s["nbr_small"][0]] - x[:64, None], dim=2)
    assert d.max() <= MCFG.r_small + 1e-5
    # normals are unit, GT inside the patch is masked where padded
    assert torch.allclose(torch.linalg.norm(s["normal_gt"], dim=2), torch.ones(2, 64), atol=1e-4)
    # reproducible per (seed, epoch, index); other epochs differ
    assert torch.equal(ds[0]["xyz"], s["xyz"])
    ds.set_epoch(1)
    assert not torch.equal(ds[0]["xyz"], s["xyz"])


def test_intensity_augmentation_per_view_and_off_by_default(tiny_root, tmp_path):
    """Off (patches.yaml's default) nothing changes or is drawn, whatever its other settings:
    the map's own intensities (0.5 surfaces, 0.1 noise). On: only the intensities change,
    each view its own, in [0, 1] and reproducibly; the geometry stays that of the off patches."""
    from dataclasses import replace

    from omegaconf import OmegaConf

    from dlc.config_path import config_dir
    from dlc.data.augment import IntensityAugmentConfig
    from dlc.data.denoise_dataset import patch_config

    shipped = OmegaConf.load(config_dir() / "train/denoise/data/patches.yaml").patch
    assert patch_config(shipped).intensity_augment == IntensityAugmentConfig(enabled=False)
    maps = synthetic_maps(tiny_root, ["10"], window=3, stride=2)

    def samples(intensity: IntensityAugmentConfig) -> list[dict]:
        pcfg = replace(PCFG, intensity_augment=intensity)
        ds = DenoisePatches(maps, MCFG, pcfg, patches_per_map=2, cache_dir=tmp_path / "cache")
        return [ds[i] for i in range(len(ds))]

    plain = samples(IntensityAugmentConfig())
    off = samples(IntensityAugmentConfig(enabled=False, prob=1.0, dropout_prob=1.0))
    on_cfg = IntensityAugmentConfig(enabled=True, prob=1.0, dropout_prob=0.0)
    on = samples(on_cfg)
    for p, o, a in zip(plain, off, on, strict=True):
        assert set(np.unique(p["intensity"].numpy())) <= {np.float32(0.5), np.float32(0.1)}
        assert all(torch.equal(p[k], o[k]) for k in p)
        assert all(torch.equal(p[k], a[k]) for k in p if k != "intensity")
        assert not torch.equal(a["intensity"][0], a["intensity"][1])  # per view
        assert not torch.equal(p["intensity"], a["intensity"])
        assert 0.0 <= float(a["intensity"].min()) and float(a["intensity"].max()) <= 1.0
    again = samples(on_cfg)
    assert all(torch.equal(x["intensity"], y["intensity"]) for x, y in zip(on, again, strict=True))


def test_cache_written_and_reused(tiny_root, tmp_path):
    calls = []
    maps = synthetic_maps(tiny_root, ["10"], window=3, stride=2)
    key, fn = maps[0]

    def counting():
        calls.append(1)
        return fn()

    cache = tmp_path / "cache"
    DenoisePatches([(key, counting)], MCFG, PCFG, cache_dir=cache)[0]
    assert (cache / f"{key}.npz").is_file() and len(calls) == 1
    DenoisePatches([(key, counting)], MCFG, PCFG, cache_dir=cache)[0]  # new process-alike
    assert len(calls) == 1


def test_missing_labels_and_poses_fail_clearly(tiny_root):
    import shutil

    shutil.rmtree(tiny_root / "sequences" / "10" / "labels")
    with pytest.raises(DataError, match="labels"):
        sequence_local_map(KittiSequence(tiny_root, "10"), 2, 2)
    (tiny_root / "poses" / "19.txt").unlink()
    with pytest.raises(DataError, match="poses"):
        sequence_local_map(KittiSequence(tiny_root, "19"), 2, 2)


def test_inject_noise_labels():
    rng = np.random.default_rng(0)
    clean = np.c_[rng.uniform(-10, 10, (1000, 2)), np.full(1000, -1.7), np.ones(1000)].astype(
        np.float32
    )
    noisy, lab = inject_noise(clean, rng)
    assert len(noisy) == len(lab) > 1000
    assert (lab[:1000] == CLEAN).all() and {OUTLIER, GHOST} <= set(lab.tolist())
    assert np.isfinite(noisy).all()
    assert inject_noise(clean[:0], rng)[0].shape == (0, 4)


def test_paris_tiles_with_noise(tmp_path):
    from dlc.io.paris import write_paris_ply

    rng = np.random.default_rng(0)
    xyz = np.c_[rng.uniform(0, 40, 6000), rng.uniform(0, 20, 6000), rng.uniform(0, 0.05, 6000)]
    path = tmp_path / "GT_Madame_tiny.ply"
    write_paris_ply(path, xyz + [650000, 6861000, 40], rng.uniform(0, 1, 6000),
                    np.zeros(6000, np.int32), np.zeros(6000, np.int32))  # fmt: skip
    maps = paris_maps(path, tile_size_m=20.0)
    assert len(maps) == 2
    # Patches centred on a noise point: that point is its own nearest neighbour, so the first
    # query of both views is noise; the two views share their targets.
    on_noise = PatchConfig(n_query=64, n_context=192, n_gt=96, noise_centre_prob=1.0)
    ds = DenoisePatches(maps, MCFG, on_noise, cache_dir=tmp_path / "cache")
    for i in range(len(ds)):
        s = ds[i]
        assert s["xyz"].shape == (2, 192, 3)
        assert s["noise"][:, 0].tolist() == [1.0, 1.0]
        assert torch.equal(s["noise"][0], s["noise"][1])
    lm = ds.cache.get(*maps[0])[0]
    assert abs(np.median(lm.clean[:, 2]) + 2.0) < 0.1  # virtual sensor 2 m above the street
    assert (lm.labels != CLEAN).any()


def test_pooled_maps_take_each_root_with_its_own_caps(tmp_path):
    """data=sensors pools several synthetic roots: each source's sequences, stride and caps,
    with the shared values where a source sets none; keys name each source's own files."""
    from dlc.train.denoise_data import PooledSyntheticMaps

    a, b = tmp_path / "a", tmp_path / "b"
    write_tiny_sequence(a, "10", seed=0)
    write_tiny_sequence(b, "20", seed=2)
    write_tiny_sequence(b, "35", seed=3)
    shared = dict(voxel_m=0.2, sigma_floor=0.2, patches_per_map=1, val_patches_per_map=1,
                  cache_dir=str(tmp_path / "cache"), prepare=False, patch={},
                  teacher=None)  # fmt: skip
    pooled = PooledSyntheticMaps(
        **shared,
        sources=[
            {"root": str(a), "train_sequences": ["10"], "val_sequences": []},
            {"root": str(b), "train_sequences": ["20"], "val_sequences": ["35"],
             "max_maps_per_sequence_train": 2},
        ],  # fmt: skip
        keyframe_distance_m=None, window=3, stride=1,
        max_maps_per_sequence_train=None, max_maps_per_sequence_val=None,
    )  # fmt: skip
    n_a = len(synthetic_maps(a, ["10"], window=3, stride=1, voxel_m=0.2))
    train = pooled.maps("train")
    assert len(train) == n_a + 2  # all of a's windows, b capped at 2
    assert [k.split("_")[1] for k, _ in train] == ["10"] * n_a + ["20"] * 2
    n_val = len(synthetic_maps(b, ["35"], window=3, stride=1, voxel_m=0.2))
    assert [k.split("_")[1] for k, _ in pooled.maps("val")] == ["35"] * n_val  # uncapped


def test_ghost_darkening_changes_only_the_ghosts():
    """darken_ghosts: one gain in ghost_gain on the GHOST points, the others untouched; off
    (enabled false or ghost_prob 0) a copy, with nothing drawn from the generator."""
    from dlc.data.augment import IntensityAugmentConfig, darken_ghosts

    intensity = np.array([0.8, 0.5, 0.6, 0.4], np.float32)
    labels = np.array([CLEAN, GHOST, OUTLIER, GHOST], np.uint16)
    cfg = IntensityAugmentConfig(enabled=True, ghost_prob=1.0, ghost_gain=(0.1, 0.2))
    out = darken_ghosts(intensity, labels, np.random.default_rng(0), cfg)
    np.testing.assert_array_equal(out[[0, 2]], intensity[[0, 2]])
    gain = out[[1, 3]] / intensity[[1, 3]]
    assert gain[0] == pytest.approx(gain[1]) and 0.1 <= gain[0] <= 0.2
    for off in (IntensityAugmentConfig(enabled=False, ghost_prob=1.0),
                IntensityAugmentConfig(enabled=True, ghost_prob=0.0)):  # fmt: skip
        rng = np.random.default_rng(1)
        np.testing.assert_array_equal(darken_ghosts(intensity, labels, rng, off), intensity)
        assert rng.uniform() == np.random.default_rng(1).uniform()
