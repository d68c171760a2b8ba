"""D-Net training data: where the local maps come from (``configs/train/denoise/data/*.yaml``,
one ``_target_`` per source) and the patch datasets cut from them."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from dlc.data.denoise_dataset import DenoisePatches, paris_maps, patch_config, synthetic_maps
from dlc.data.teacher import TeacherLogits
from dlc.errors import ConfigError
from dlc.models.denoise_net import DenoiseNetConfig

SPLITS = ("train", "val")
#: validation patches are the same every epoch, drawn with this seed
VAL_SEED = 12345


@dataclass
class DenoiseData(ABC):
    """Patch settings shared by every map source (``data/patches.yaml``).

    Args:
        voxel_m: local-map voxel size, metres.
        sigma_floor: curvature weight of flat regions in L_Geo.
        patches_per_map, val_patches_per_map: samples per map and epoch.
        cache_dir: where preprocessed local maps are stored.
        prepare: build every cached map before training.
        patch: :class:`dlc.data.denoise_dataset.PatchConfig` fields.
        teacher: a D-Net checkpoint to distil (its logits on every map become soft targets,
            :mod:`dlc.data.teacher`); None: labels only.
    """

    voxel_m: float
    sigma_floor: float
    patches_per_map: int
    val_patches_per_map: int
    cache_dir: str
    prepare: bool
    patch: dict
    teacher: str | None

    @abstractmethod
    def maps(self, split: str) -> list:
        """``(key, build_fn)`` local maps of ``split`` (``train`` or ``val``)."""

    def maps_by_source(self, split: str) -> dict[str, list]:
        """The ``split`` maps per data source, by name (one source: ``{"all": maps}``); the
        exported D-Net gets an operating point per source (:mod:`dlc.train.export`)."""
        return {"all": self.maps(split)}

    def datasets(self, model_cfg: DenoiseNetConfig, seed: int) -> tuple[DenoisePatches, ...]:
        """Training patches (seeded by ``seed``) and fixed validation patches, prepared
        (cached) when ``prepare``."""
        pcfg = patch_config(self.patch)
        teacher = TeacherLogits(self.teacher, self.cache_dir) if self.teacher else None
        train = DenoisePatches(self.maps("train"), model_cfg, pcfg, self.patches_per_map,
                               self.cache_dir, seed=seed, teacher=teacher)  # fmt: skip
        val = DenoisePatches(self.maps("val"), model_cfg, pcfg, self.val_patches_per_map,
                             self.cache_dir, seed=VAL_SEED, fixed=True,
                             teacher=teacher)  # fmt: skip
        if self.prepare:
            train.prepare()
            val.prepare()
        return train, val


def _check_split(split: str) -> None:
    if split not in SPLITS:
        raise ConfigError(f"data split must be one of {SPLITS}, got {split!r}")


@dataclass
class KeyframeMaps(DenoiseData):
    """The keyframe-map rule shared by the synthetic sources.

    Args:
        keyframe_distance_m: the pipeline's keyframe rule (the scans since the last keyframe);
            None: a fixed ``window`` of scans ending at each frame.
        stride: every ``stride``-th local map.
        max_maps_per_sequence_train, max_maps_per_sequence_val: caps (None: all).
        single_scan_every: training only: every n-th keyframe map is also given as the
            keyframe's own scan alone (None: none). The loop detector's denoiser cleans single
            keyframe scans, and a recording of thinned keyframe exports is as sparse; a D-Net
            that saw only multi-scan maps takes their sparse far structure for noise.
            Validation keeps the maps alone, so its loss stays comparable across runs.
    """

    keyframe_distance_m: float | None
    window: int | None
    stride: int
    max_maps_per_sequence_train: int | None
    max_maps_per_sequence_val: int | None
    single_scan_every: int | None = field(default=None, kw_only=True)

    def maps_of(self, source: Mapping, split: str) -> list:
        """``(key, build_fn)`` maps of one ``source`` (``root``, ``<split>_sequences``;
        ``stride`` / ``max_maps_per_sequence_<split>`` / ``single_scan_every`` override the
        shared values)."""
        _check_split(split)
        cap = source.get(f"max_maps_per_sequence_{split}")
        cap = getattr(self, f"max_maps_per_sequence_{split}") if cap is None else cap
        single = source.get("single_scan_every", self.single_scan_every)
        seqs = [str(s) for s in source[f"{split}_sequences"]]
        return synthetic_maps(source["root"], seqs, self.window,
                              source.get("stride") or self.stride, self.voxel_m, cap,
                              self.sigma_floor, self.keyframe_distance_m,
                              single if split == "train" else None)  # fmt: skip


@dataclass
class SyntheticMaps(KeyframeMaps):
    """Keyframe local maps of dlc's synthetic sequences (KITTI layout with labels/ and clean/).

    Args:
        root: dataset folder (``sequences/``, ``poses/``).
        train_sequences, val_sequences: sequence names.
    """

    root: str
    train_sequences: list
    val_sequences: list

    def maps(self, split: str) -> list:
        _check_split(split)
        return self.maps_of(
            {"root": self.root, f"{split}_sequences": getattr(self, f"{split}_sequences")}, split
        )


@dataclass
class PooledSyntheticMaps(KeyframeMaps):
    """Keyframe local maps pooled over several synthetic roots (e.g. the HDL-64 loop sequences
    and the multi-sensor suite), each with its own sequences and caps.

    Args:
        sources: one mapping per root: ``root``, ``train_sequences``, ``val_sequences`` and
            optionally ``stride`` / ``max_maps_per_sequence_train`` / ``_val`` overriding the
            shared values.
    """

    sources: list

    def maps(self, split: str) -> list:
        return [m for source in self.sources for m in self.maps_of(source, split)]

    def maps_by_source(self, split: str) -> dict[str, list]:
        """Per source, named by its root's folder (e.g. ``synthetic_pipeline``)."""
        out = {Path(str(src["root"])).name: self.maps_of(src, split) for src in self.sources}
        if len(out) < len(self.sources):
            raise ConfigError("data.sources: give each source a root of its own folder name")
        return out


@dataclass
class ParisMaps(DenoiseData):
    """Paris-rue-Madame tiles with injected noise (the paper's training set).

    Args:
        train_files, val_files: ``.ply`` files.
        tile_size_m: tile edge, metres.
        sensor_height_m: virtual sensor height above the tile's median height, metres.
        max_tiles: cap per file (None: all).
        noise: :func:`dlc.data.augment.inject_noise` settings (None: its defaults).
    """

    train_files: list
    val_files: list
    tile_size_m: float
    sensor_height_m: float
    max_tiles: int | None
    noise: dict | None

    def maps(self, split: str) -> list:
        _check_split(split)
        out = []
        for f in getattr(self, f"{split}_files"):
            out += paris_maps(f, self.tile_size_m, self.sensor_height_m,
                              dict(self.noise) if self.noise else None,
                              self.voxel_m, self.max_tiles,
                              sigma_floor=self.sigma_floor)  # fmt: skip
        return out
