"""Denoising samples: local maps -> random patches with two augmented views.

A **local map** is the scans ``[kf - window + 1, kf]`` of a sequence transformed into the
keyframe's sensor frame with the ground-truth poses (noisy input points with their noise
labels, and the clean returns as target), voxel-thinned. Its preprocessing (clean normals by
PCA toward the keyframe sensor, Zhang 2008 curvature weights) is cached on disk as ``.npz``
so epochs after the first only draw patches.

A **sample** is a patch around a random centre: the ``n_context`` nearest noisy points
(the first ``n_query`` of them are the queries), their two-scale neighbour indices, the clean
points within the query radius (``n_gt``, padded, with a mask), per-query noise targets and
ground-truth normals; two independently augmented views (rotation, scaling, jitter, and with
``patch.intensity_augment.enabled`` the intensity augmentation of
:func:`dlc.data.augment.augment_intensity`, per view, drawn from a child generator so the
geometry of the views is the same with it on or off). Randomness comes from
``(seed, epoch, index)`` only, so runs and resumes are reproducible.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from dlc.cache import cache_key, save_npz_atomic
from dlc.data.augment import (
    AugmentConfig,
    IntensityAugmentConfig,
    augment_intensity,
    darken_ghosts,
    inject_noise,
    random_similarity,
)
from dlc.errors import DataError
from dlc.geometry.curvature import curvature_weights, normal_section_curvature
from dlc.geometry.neighbors import build
from dlc.geometry.normals import pca_normals
from dlc.geometry.voxel import voxel_downsample_indices
from dlc.io.labels import is_noise, noise_label
from dlc.keyframes import keyframe_windows, merge_local_map
from dlc.models.denoise_net import point_visibility


@dataclass
class LocalMap:
    """A preprocessed local map in its keyframe's sensor frame (metres).

    ``points`` ``float32 (N, 4)`` noisy input; ``labels`` ``uint16 (N,)`` noise labels;
    ``clean`` ``float32 (M, 3)``; ``clean_normals`` ``float32 (M, 3)`` (toward the sensor);
    ``clean_sigma`` ``float32 (M,)`` normalised curvature weights for L_Geo; ``scans``: how many
    scans were merged into it (1: a single scan, as the loop detector's keyframes are; 0:
    unknown, e.g. a Paris tile).
    """

    points: np.ndarray
    labels: np.ndarray
    clean: np.ndarray
    clean_normals: np.ndarray
    clean_sigma: np.ndarray
    name: str = ""
    scans: int = 0

    def save(self, path: Path) -> None:
        save_npz_atomic(path, points=self.points, labels=self.labels, clean=self.clean,
                        clean_normals=self.clean_normals, clean_sigma=self.clean_sigma,
                        name=np.array(self.name), scans=np.array(self.scans))  # fmt: skip

    @classmethod
    def load(cls, path: Path) -> LocalMap:
        with np.load(path) as z:
            scans = int(z["scans"]) if "scans" in z.files else 0
            return cls(z["points"], z["labels"], z["clean"], z["clean_normals"],
                       z["clean_sigma"], str(z["name"]), scans)  # fmt: skip


def make_local_map(
    points: np.ndarray,
    labels: np.ndarray,
    clean: np.ndarray,
    name: str = "",
    voxel_m: float = 0.05,
    normal_k: int = 16,
    sigma_floor: float = 0.2,
    seed: int = 0,
    scans: int = 0,
) -> LocalMap:
    """Preprocess raw ``(N, 4)`` noisy points + labels and ``(M, >=3)`` clean points, merged
    from ``scans`` scans (0: unknown)."""
    rng = np.random.default_rng(seed)
    if voxel_m > 0:
        keep = voxel_downsample_indices(points, voxel_m, rng)
        points, labels = points[keep], labels[keep]
        clean = clean[voxel_downsample_indices(clean, voxel_m, rng)]
    clean = np.ascontiguousarray(clean[:, :3], dtype=np.float32)
    if len(clean) < 8 or len(points) < 8:
        raise ValueError(f"local map {name!r} too small ({len(points)} noisy, {len(clean)} clean)")
    index = build(clean)
    normals = pca_normals(clean, k=normal_k, index=index)
    curv = normal_section_curvature(clean, normals, k=normal_k, index=index)
    return LocalMap(
        points=np.ascontiguousarray(points, dtype=np.float32),
        labels=noise_label(labels),
        clean=clean,
        clean_normals=normals,
        clean_sigma=curvature_weights(curv, floor=sigma_floor),
        name=name,
        scans=int(scans),
    )


def local_map_windows(
    seq, window: int | None = None, keyframe_distance_m: float | None = None,
    keyframe_rotation_deg: float = 15.0,
) -> list[tuple[int, int]]:  # fmt: skip
    """``(keyframe, window)`` pairs of a sequence with ground-truth poses: with
    ``keyframe_distance_m`` the pipeline's keyframe rule (the scans since the previous keyframe,
    :func:`dlc.keyframes.keyframe_windows`; the first keyframe is skipped), otherwise every
    frame with ``window`` scans ending at it."""
    if keyframe_distance_m is not None:
        if seq.poses is None:
            raise DataError(seq.path, "keyframe local maps need ground-truth poses")
        wins = keyframe_windows(seq.poses, keyframe_distance_m, keyframe_rotation_deg)
        return [(last, last - first + 1) for first, last in wins[1:]]
    if not window or window < 1:
        raise ValueError(f"need window >= 1 or keyframe_distance_m, got window={window!r}")
    return [(kf, window) for kf in range(window - 1, len(seq))]


def sequence_local_map(
    seq, keyframe: int, window: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw local map of ``seq`` (a :class:`dlc.io.Sequence` with poses, labels and clean
    returns) at frame ``keyframe``: scans ``keyframe-window+1 .. keyframe`` in its frame."""
    if seq.poses is None:
        raise DataError(seq.path, "denoising local maps need ground-truth poses")
    frames = list(range(max(0, keyframe - window + 1), keyframe + 1))
    scans = [seq[i] for i in frames]
    for i, f in zip(frames, scans, strict=True):
        if f.labels is None or f.clean is None:
            raise DataError(seq.frame_path(i), "denoising needs labels/ and clean/ for every scan")
    poses = seq.poses[frames]
    points, _ = merge_local_map(seq.poses[keyframe], poses, [f.points for f in scans])
    clean, _ = merge_local_map(seq.poses[keyframe], poses, [f.clean for f in scans])
    return points, np.concatenate([f.labels for f in scans]), clean[:, :3]


@dataclass
class PatchConfig:
    """Patch sampling (``configs/train/denoise/data/*.yaml``)."""

    n_query: int = 512
    n_context: int = 1536
    n_gt: int = 768
    noise_centre_prob: float = 0.3  # centre a patch on a noise point this often
    views: int = 2
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    intensity_augment: IntensityAugmentConfig = field(default_factory=IntensityAugmentConfig)


class LocalMapCache:
    """Build-once, load-later local maps under ``cache_dir`` (``.npz`` per map), with a small
    in-memory LRU of loaded maps and their kd-trees."""

    def __init__(self, cache_dir: str | Path, keep_in_memory: int = 64):
        self.cache_dir = Path(cache_dir)
        self.keep = keep_in_memory
        self._mem: OrderedDict[str, tuple[LocalMap, object, object]] = OrderedDict()

    def path(self, key: str) -> Path:
        return self.cache_dir / f"{key}.npz"

    def get(self, key: str, build_fn) -> tuple[LocalMap, object, object]:
        if key in self._mem:
            self._mem.move_to_end(key)
            return self._mem[key]
        p = self.path(key)
        if p.is_file():
            lm = LocalMap.load(p)
        else:
            lm = build_fn()
            lm.save(p)
        item = (lm, build(lm.points), build(lm.clean))
        self._mem[key] = item
        while len(self._mem) > self.keep:
            self._mem.popitem(last=False)
        return item


class DenoisePatches(Dataset):
    """Patches of local maps for D-Net training; see the module docstring.

    Args:
        maps: ``[(key, build_fn)]`` -- a cache key and a function returning a :class:`LocalMap`.
        model_cfg: radii / neighbour counts (a :class:`dlc.models.DenoiseNetConfig`).
        patch: patch settings; ``patches_per_map`` samples per map and epoch.
        cache_dir: where preprocessed maps are stored.
        teacher: distillation targets (:class:`dlc.data.teacher.TeacherLogits`): each sample
            then carries the teacher's logit of every query point (``teacher_logit``), NaN
            (no target) on single-scan maps: a teacher trained on multi-scan maps takes a
            single scan's sparse far structure for noise, and the labels alone teach there.
    """

    def __init__(self, maps, model_cfg, patch: PatchConfig, patches_per_map: int = 8,
                 cache_dir: str | Path = "datasets/cache/denoise", seed: int = 0,
                 fixed: bool = False, teacher=None):  # fmt: skip
        self.maps = list(maps)
        if not self.maps:
            raise DataError(Path(cache_dir), "no local maps to train on")
        self.model_cfg = model_cfg
        self.patch = patch
        self.per_map = patches_per_map
        self.cache = LocalMapCache(cache_dir)
        self.seed = seed
        self.fixed = fixed  # validation: same patches every epoch
        self.teacher = teacher
        self.epoch = 0
        self._gaps: dict[str, np.ndarray] = {}

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.maps) * self.per_map

    def prepare(self, progress: bool = True) -> None:
        """Build every cached map now (with a progress bar) instead of on first use."""
        from tqdm.auto import tqdm

        for key, fn in tqdm(self.maps, desc="local maps", disable=not progress):
            if not self.cache.path(key).is_file():
                fn().save(self.cache.path(key))
        if self.teacher is not None:
            for key, _ in tqdm(self.maps, desc="teacher logits", disable=not progress):
                # the cached file alone: no neighbour indices built just to read its points
                lm = LocalMap.load(self.cache.path(key))
                if lm.scans != 1:
                    self.teacher.logits(key, lm.points)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        key, fn = self.maps[i // self.per_map]
        lm, noisy_idx, clean_idx = self.cache.get(key, fn)
        rng = np.random.default_rng([self.seed, 0 if self.fixed else self.epoch, i])
        teacher = None
        if self.teacher is not None:
            teacher = (np.full(len(lm.points), np.nan, np.float32) if lm.scans == 1
                       else self.teacher.logits(key, lm.points))  # fmt: skip
        return patch_sample(lm, noisy_idx, clean_idx, self.model_cfg, self.patch, rng, teacher,
                            self._visibility(key, lm))  # fmt: skip

    def _visibility(self, key: str, lm: LocalMap) -> np.ndarray | None:
        """The map's occlusion gaps when the model reads them (computed once per map)."""
        if not getattr(self.model_cfg, "visibility_feature", False):
            return None
        if key not in self._gaps:
            self._gaps[key] = point_visibility(self.model_cfg, lm.points[:, :3])
        return self._gaps[key]


def patch_sample(lm: LocalMap, noisy_idx, clean_idx, mcfg, pcfg: PatchConfig,
                 rng: np.random.Generator, teacher_logit: np.ndarray | None = None,
                 visibility: np.ndarray | None = None) -> dict[str, torch.Tensor]:  # fmt: skip
    """One training sample (tensors with a leading ``views`` dimension) from a local map;
    ``teacher_logit`` ``(N,)`` per map point adds the queries' ``teacher_logit``, and
    ``visibility`` ``(N,)`` (the map's occlusion gaps, :func:`dlc.models.point_visibility`)
    the context points' ``visibility``."""
    noise = is_noise(lm.labels)
    if noise.any() and rng.random() < pcfg.noise_centre_prob:
        centre = lm.points[rng.choice(np.flatnonzero(noise)), :3]
    else:
        centre = lm.points[rng.integers(len(lm.points)), :3]
    _, ctx = noisy_idx.knn(centre[None], pcfg.n_context)
    ctx = ctx[0]
    pts = lm.points[ctx]
    q = pts[: pcfg.n_query, :3]
    radius = float(np.linalg.norm(q - centre, axis=1).max()) + 0.05
    gt_ids = np.asarray(clean_idx.radius(centre[None], radius)[0])
    if len(gt_ids) == 0:
        _, gt_ids = clean_idx.knn(centre[None], 1)
        gt_ids = gt_ids[0]
    gt_ids = rng.permutation(gt_ids)[: pcfg.n_gt]
    gt_mask = np.zeros(pcfg.n_gt, bool)
    gt_mask[: len(gt_ids)] = True
    gt_ids = np.resize(gt_ids, pcfg.n_gt)
    _, nn_clean = clean_idx.knn(q, 1)
    normal_gt = lm.clean_normals[nn_clean[:, 0]]
    intensity_cfg = pcfg.intensity_augment
    intensity_rng = rng.spawn(1)[0] if intensity_cfg.enabled else None  # rng's stream untouched
    views = []
    for _ in range(pcfg.views):
        rot, scale = random_similarity(rng, pcfg.augment)
        xyz = (pts[:, :3].astype(np.float64) @ rot.T) * scale
        xyz += rng.normal(0, pcfg.augment.jitter_m, xyz.shape)
        xyz = xyz.astype(np.float32)
        (small, large), counts = build(xyz).sample_two_radii(
            xyz[: pcfg.n_query],
            (mcfg.r_small, mcfg.r_large),
            (mcfg.k_small, mcfg.k_large),
            rng,
            mcfg.max_candidates,
            return_counts=True,
        )
        intensity = pts[:, 3]
        if intensity_cfg.enabled:
            intensity = augment_intensity(pts, intensity_rng, intensity_cfg)[:, 3]
            intensity = darken_ghosts(intensity, lm.labels[ctx], intensity_rng, intensity_cfg)
        views.append({
            "xyz": xyz,
            "intensity": intensity.astype(np.float32),
            "nbr_small": small,
            "nbr_large": large,
            "counts": counts,
            "gt": ((lm.clean[gt_ids].astype(np.float64) @ rot.T) * scale).astype(np.float32),
            "gt_mask": gt_mask,
            "gt_sigma": lm.clean_sigma[gt_ids],
            "noise": noise[ctx[: pcfg.n_query]].astype(np.float32),
            "normal_gt": (normal_gt.astype(np.float64) @ rot.T).astype(np.float32),
        })  # fmt: skip
        if teacher_logit is not None:
            views[-1]["teacher_logit"] = teacher_logit[ctx[: pcfg.n_query]]
        if visibility is not None:  # the map's, before the views turn / scale it about the sensor
            views[-1]["visibility"] = visibility[ctx]
    return {k: torch.from_numpy(np.stack([v[k] for v in views])) for k in views[0]}


# ----------------------------------------------------------------------------- sources


def synthetic_maps(root: str | Path, sequences: Iterable[str], window: int | None = 5,
                   stride: int = 10, voxel_m: float = 0.05,
                   max_maps_per_sequence: int | None = None, sigma_floor: float = 0.2,
                   keyframe_distance_m: float | None = None,
                   single_scan_every: int | None = None) -> list:  # fmt: skip
    """``(key, build_fn)`` local maps of KITTI-layout sequences with labels/ and clean/:
    every ``stride``-th window of :func:`local_map_windows` (fixed ``window`` scans, or the
    pipeline's keyframe rule with ``keyframe_distance_m``). With ``single_scan_every`` = n,
    every n-th of those keyframes also gives its own scan alone as a map (what the loop
    detector's denoiser cleans, and what a thinned keyframe export looks like)."""
    from dlc.io import KittiSequence

    out = []
    for name in sequences:
        seq = KittiSequence(root, str(name))
        wins = local_map_windows(seq, window, keyframe_distance_m)[::stride]
        if max_maps_per_sequence:
            wins = wins[:: max(1, len(wins) // max_maps_per_sequence)][:max_maps_per_sequence]
        # the key changes when the sequence is regenerated (simulator fingerprint, file times)
        stamp = [seq.meta.get("fingerprint"), len(seq), seq.scan_paths[-1].stat().st_mtime_ns]
        if single_scan_every:
            wins = wins + [(kf, 1) for kf, _ in wins[:: int(single_scan_every)]]
        for kf, window in wins:
            params = {"src": str(Path(seq.path).resolve()), "kf": kf, "window": window,
                      "voxel": voxel_m, "sigma_floor": sigma_floor, "stamp": stamp,
                      "v": 3}  # fmt: skip

            def fn(seq=seq, kf=kf, name=name, window=window):
                p, lab, c = sequence_local_map(seq, kf, window)
                return make_local_map(p, lab, c, f"{name}/{kf:06d}", voxel_m,
                                      sigma_floor=sigma_floor, scans=window)  # fmt: skip

            out.append((f"syn_{name}_{kf:06d}_{cache_key(params)}", fn))
    return out


def paris_maps(path: str | Path, tile_size_m: float = 20.0, sensor_height_m: float = 2.0,
               noise: dict | None = None, voxel_m: float = 0.05, max_tiles: int | None = None,
               seed: int = 0, sigma_floor: float = 0.2) -> list:  # fmt: skip
    """``(key, build_fn)`` local maps from Paris-rue-Madame tiles with injected noise.

    Each tile (already centred by :class:`dlc.io.ParisRueMadame`) is shifted so that a virtual
    sensor ``sensor_height_m`` above the tile's median height sits at the origin, then the
    point-cloud noise models of :func:`dlc.data.augment.inject_noise` are applied.
    """
    from dlc.io import ParisRueMadame

    prm = ParisRueMadame(path)
    out = []
    for t, patch in enumerate(prm.tiles(tile_size_m)):
        if max_tiles is not None and t >= max_tiles:
            break
        params = {
            "src": str(Path(path).resolve()),
            "tile": patch.tile,
            "size": tile_size_m,
            "h": sensor_height_m,
            "noise": noise,
            "voxel": voxel_m,
            "seed": seed,
        }

        def fn(patch=patch, t=t):
            clean = patch.points.copy()
            clean[:, 2] -= sensor_height_m
            noisy, labels = inject_noise(clean, np.random.default_rng([seed, t]), **(noise or {}))
            return make_local_map(noisy, labels, clean[:, :3], f"paris/{patch.tile}", voxel_m,
                                  sigma_floor=sigma_floor)  # fmt: skip

        out.append((f"paris_{patch.tile[0]}_{patch.tile[1]}_{cache_key(params)}", fn))
    return out


def patch_config(cfg) -> PatchConfig:
    """A :class:`PatchConfig` from a plain/OmegaConf mapping (ranges given as lists)."""
    d = dict(cfg or {})
    aug = {k: tuple(v) if k == "scale" else v for k, v in dict(d.pop("augment", {}) or {}).items()}
    ranges = ("gain", "gamma", "patches", "patch_radius_m", "patch_gain", "ghost_gain")
    intensity = dict(d.pop("intensity_augment", {}) or {})
    intensity = {k: tuple(v) if k in ranges else v for k, v in intensity.items()}
    return PatchConfig(**d, augment=AugmentConfig(**aug),
                       intensity_augment=IntensityAugmentConfig(**intensity))  # fmt: skip


__all__ = ["LocalMap", "DenoisePatches", "PatchConfig", "local_map_windows", "make_local_map",
           "patch_config", "paris_maps", "sequence_local_map", "synthetic_maps"]  # fmt: skip
