"""``python train.py loopnet``: LC-Net as a :class:`dlc.train.Task` for the shared Trainer.

Config: ``configs/train/loopnet/train.yaml`` (groups ``model``, ``loss``, ``data``,
``experiment``; shared ``trainer`` and ``sensor``). Data: simulator sequences in the KITTI
layout (:class:`LoopData`) or a user's own recording with poses (:class:`RecordingLoopData`,
``experiment=finetune_recording``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dlc.data.loop_pairs import (
    KeyframeBank,
    LoopPairDataset,
    RecordingSplit,
    banks_from_config,
    check_split,
    sequence_bank,
    split_recording,
)
from dlc.denoise.base import Denoiser
from dlc.errors import ConfigError, DataError
from dlc.io.frame import Sequence as ScanSequence
from dlc.keyframes import select_keyframes
from dlc.loop.context import is_narrow_fov
from dlc.loop.preprocess import network_projection
from dlc.loop.range_image import RangeProjection, sequence_sensor
from dlc.models.lc_net import LCNet, LCNetConfig
from dlc.pr import average_precision
from dlc.train.task import Task, TaskSetup

#: validation pairs are the same every epoch, drawn with this seed
VAL_SEED = 12345


class LoopNetTask(Task):
    """LC-Net trained with ``loss(out, label, yaw)`` (:func:`dlc.losses.loop.loop_loss`
    with its weights bound: ``w_ce L_ce + w_reg L_reg``); ``best.ckpt`` by validation AP."""

    monitor = "ap"
    monitor_mode = "max"
    model_name = "lc_net"

    def __init__(self, model_cfg: LCNetConfig, loss: Callable[..., dict],
                 projection: RangeProjection, context_m: float | str = 0.0):  # fmt: skip
        """``context_m``: the data's trailing-context setting (metres or ``auto``), recorded in
        the checkpoint so that the detector describes keyframes the same way."""
        super().__init__()
        self.model = LCNet(model_cfg)
        self.loss = loss
        self.projection = projection
        self.context_m = context_m
        self._val: list[tuple[np.ndarray, np.ndarray]] = []

    def model_config(self) -> dict:
        return {**self.model.cfg.to_dict(), "projection": self.projection.to_dict(),
                "context_m": self.context_m}  # fmt: skip

    def _loss(self, batch) -> tuple[dict, dict]:
        out = self.model(batch["query"], batch["cand"])
        terms = self.loss(out, batch["label"], batch["yaw"])
        return out, terms

    def training_step(self, batch) -> dict[str, torch.Tensor]:
        return self._loss(batch)[1]

    def validation_step(self, batch) -> dict[str, float]:
        out, terms = self._loss(batch)
        prob = torch.sigmoid(out["overlap_logit"]).cpu().numpy()
        lab = batch["label"].cpu().numpy()
        self._val.append((prob, lab))
        pred = prob > 0.5
        return {
            "loss": float(terms["loss"]),
            "ce": float(terms["ce"]),
            "reg": float(terms["reg"]),
            "yaw_err_deg": float(terms["yaw_err_deg"]),
            "acc": float((pred == (lab > 0.5)).mean()),
            "ap": average_precision(prob, lab),
        }

    def log_images(self, writer, step: int) -> None:
        if self._val:
            prob = np.concatenate([p for p, _ in self._val])
            lab = np.concatenate([t for _, t in self._val])
            writer.add_pr_curve("val/pr_curve", lab > 0.5, prob, step)
        self._val = []


@dataclass(kw_only=True)
class PairMining:
    """How pairs are mined and labelled (the settings of
    :func:`dlc.data.loop_pairs.build_bank` and :class:`~dlc.data.loop_pairs.LoopPairDataset`,
    distances in metres), shared by every data node of ``configs/train/loopnet/data``.
    ``context_m`` (metres or ``auto``) is the trailing context of each keyframe's description
    (:mod:`dlc.loop.context`), recorded in the checkpoint. ``denoiser`` (a ``configs/denoiser``
    node, built by Hydra; None: off) also gives every bank its keyframes cleaned by it, and
    each side of a pair is taken from those with ``denoised_fraction``: LC-Net then learns
    the keyframes the pipeline hands it after denoising as well as raw ones."""

    cache_dir: str | None
    min_distance: float
    search_radius: float
    pairs_per_query: int
    near_radius: float
    far_per_query: int
    revisit_gap_s: float
    max_keyframes: int | None
    gt_rows: int | None
    gt_cols: int | None
    pos_threshold: float
    pos_max_distance: float
    neg_threshold: float
    neg_min_distance: float
    pos_fraction: float
    hard_fraction: float
    epoch_size: int
    val_size: int
    context_m: float | str = "auto"
    denoiser: Denoiser | None = None
    denoised_fraction: float = 0.5

    def pair_settings(self) -> dict[str, float]:
        """The :class:`~dlc.data.loop_pairs.LoopPairDataset` labelling / sampling settings."""
        return dict(
            pos_fraction=float(self.pos_fraction),
            hard_fraction=float(self.hard_fraction),
            pos_threshold=float(self.pos_threshold),
            neg_threshold=float(self.neg_threshold),
            pos_max_distance=float(self.pos_max_distance),
            neg_min_distance=float(self.neg_min_distance),
            denoised_fraction=float(self.denoised_fraction),
        )


@dataclass
class LoopBanks:
    """What a data node gives the task builder: the training and validation keyframe banks,
    their names (for the log), the network's projection recorded in the checkpoint, and the
    checkpoint the data suggests starting from (``init_from=auto``; None: none)."""

    train: list[KeyframeBank]
    val: list[KeyframeBank]
    train_names: list[str]
    val_names: list[str]
    projection: RangeProjection
    init_from: str | None = None


@dataclass(kw_only=True)
class LoopData(PairMining):
    """Pairs mined from KITTI-layout sequences (``configs/train/loopnet/data/*.yaml``).

    ``forbidden_sequences`` (the test sequences) are refused in training and validation.
    ``extra_sources`` pools more roots: ``[{root, train_sequences, val_sequences}, ...]``
    (the multi-sensor suite, ``data=sensors``). Every sequence is projected with its own
    sensor (simulator ``meta.yaml``, else the config's ``sensor``), as the detector does with
    ``projection=sensor``.
    """

    root: str
    train_sequences: list
    val_sequences: list
    forbidden_sequences: list
    extra_sources: list = field(default_factory=list)

    def sources(self) -> list[tuple[str, list[str], list[str]]]:
        """``(root, training names, validation names)`` per source, after the checks."""
        out = []
        first = dict(root=self.root, train_sequences=self.train_sequences,
                     val_sequences=self.val_sequences)  # fmt: skip
        srcs = [first] + [dict(s) for s in self.extra_sources]
        for src in srcs:
            root = str(src["root"])
            if not (Path(root) / "sequences").is_dir():
                raise DataError(
                    root, "no sequences/ folder: generate it with scripts/make_synthetic.py"
                )
            train = [str(s) for s in src.get("train_sequences") or []]
            val = [str(s) for s in src.get("val_sequences") or []]
            bad = {str(s) for s in self.forbidden_sequences} & set(train + val)
            if bad:
                raise ConfigError(f"test sequences {sorted(bad)} in training ({root})")
            out.append((root, train, val))
        return out

    def banks(self, model: LCNetConfig, sensor: Mapping[str, Any]) -> LoopBanks:
        """One bank per training / validation sequence of every source."""
        sources = self.sources()
        gt_size = (self.gt_rows, self.gt_cols)
        mining = vars(self)
        train_banks, val_banks = [], []
        for root, train, val in sources:
            train_banks += banks_from_config(root, train, model, sensor, gt_size, mining,
                                             self.cache_dir)  # fmt: skip
            val_banks += banks_from_config(root, val, model, sensor, gt_size, mining,
                                           self.cache_dir)  # fmt: skip
        return LoopBanks(
            train=train_banks,
            val=val_banks,
            train_names=[s for _, train, _ in sources for s in train],
            val_names=[s for _, _, val in sources for s in val],
            projection=network_projection(sensor, model),
        )


@dataclass(kw_only=True)
class RecordingLoopData(PairMining):
    """Pairs mined from a user's own recording with poses (``data=recording``,
    ``configs/train/loopnet/data/recording.yaml``): ``dataset`` is the sequence of a
    ``configs/dataset`` node, any :mod:`dlc.io` reader (``generic``: a folder of scans,
    ``rosbag``) whose ``poses`` (world_T_lidar, e.g. another SLAM system's output) give the
    pairs' overlaps.

    One bank of the whole recording, split by :func:`dlc.data.loop_pairs.split_recording`:
    the last ``val_fraction`` of the keyframes are held back (the validation queries), the
    earlier keyframes within ``holdout_m`` of a held-back one are left out of training (so
    the held-back places, their revisit partners included, are never learnt), the rest
    train. Refused (:func:`~dlc.data.loop_pairs.check_split`) with fewer than
    ``min_keyframes`` training keyframes, or fewer revisits (within ``pos_max_distance`` m,
    more than ``revisit_gap_s`` s and ``min_travelled_m`` m earlier) than
    ``min_train_revisits`` among the training keyframes or ``min_held_back_revisits`` among
    the held-back queries. ``init_checkpoints``: ``{wide, narrow}``, the shipped LC-Net that
    ``init_from=auto`` starts from for the recording's horizontal field of view
    (:func:`dlc.loop.context.is_narrow_fov`: below 180 deg, narrow).
    """

    dataset: Any
    val_fraction: float = 0.3
    holdout_m: float = 8.0
    min_travelled_m: float = 8.0
    min_keyframes: int = 20
    min_train_revisits: int = 3
    min_held_back_revisits: int = 3
    init_checkpoints: dict = field(default_factory=dict)

    def open(self) -> ScanSequence:
        """The recording (the :mod:`dlc.io` sequence Hydra built from the ``dataset`` node, or
        the node itself, built here), refused without poses."""
        seq = self.dataset
        if not isinstance(seq, ScanSequence):
            from hydra.utils import instantiate

            seq = instantiate(seq, _convert_="all")
        if seq.poses is None:
            raise ConfigError(
                f"dataset.poses is not set for {seq.path}: fine-tuning mines its pairs from "
                "the recording's poses; set dataset.poses=PATH (world_T_lidar, KITTI 3x4 rows "
                "or TUM, e.g. another SLAM system's trajectory of this recording)"
            )
        return seq

    def split(self, poses: np.ndarray, times: np.ndarray) -> RecordingSplit:
        """The split of the recording's keyframes (``poses`` ``(K, 4, 4)`` world_T_lidar,
        ``times`` ``(K,)`` s, in trajectory order)."""
        return split_recording(poses, times, self.val_fraction, self.holdout_m,
                               self.pos_max_distance, self.revisit_gap_s,
                               self.min_travelled_m)  # fmt: skip

    def banks(self, model: LCNetConfig, sensor: Mapping[str, Any]) -> LoopBanks:
        """The training and held-back banks of the recording."""
        seq = self.open()
        name = seq.name or "recording"
        # refused on the poses alone, before any scan is read
        kf = select_keyframes(seq.poses, min_distance=float(self.min_distance))
        kf = kf[: self.max_keyframes] if self.max_keyframes else kf
        check_split(self.split(seq.poses[kf], seq.times[kf]), seq.path, int(self.min_keyframes),
                    int(self.min_train_revisits), int(self.min_held_back_revisits),
                    float(self.revisit_gap_s))  # fmt: skip
        bank, projection = sequence_bank(seq, name, model, sensor, (self.gt_rows, self.gt_cols),
                                         vars(self), self.cache_dir)  # fmt: skip
        split = self.split(bank.poses, bank.times)  # the same keyframes (build_bank's rule)
        narrow = bool(is_narrow_fov(sequence_sensor(seq, sensor), seq[0].points))
        init = self.init_checkpoints.get("narrow" if narrow else "wide")
        print(
            f"recording {seq.path}: {len(bank)} keyframes, {int(split.train.sum())} train "
            f"({split.train_revisits} revisits), {int(split.held_back.sum())} held back "
            f"({split.held_back_revisits} revisits), {int(split.excluded.sum())} left out "
            f"within {self.holdout_m:g} m of the held-back ones; "
            f"{'narrow' if narrow else 'wide'} field of view",
            flush=True,
        )
        return LoopBanks(
            train=[bank.subset(split.train, f"{name}:train")],
            val=[bank.subset(split.validation, f"{name}:held-back")],
            train_names=[f"{name}:train"],
            val_names=[f"{name}:held-back"],
            projection=projection,
            init_from=None if init is None else str(init),
        )


def make_loopnet_task(
    model: LCNetConfig,
    loss: Callable[..., dict],
    data: LoopData | RecordingLoopData,
    sensor: Mapping[str, Any],
    seed: int,
) -> TaskSetup:
    """The task builder of ``configs/train/loopnet/train.yaml``: keyframe banks of the
    training / validation data (range images through ``sensor``'s projection), the pair
    datasets and the task, its LC-Net initialised under ``torch.manual_seed(seed)``."""
    banks = data.banks(model, sensor)
    train_banks = banks.train
    yaw_cols = model.cols if model.encoder == "range" else model.point_columns
    common = dict(encoder=model.encoder, yaw_cols=yaw_cols, **data.pair_settings())
    train_set = LoopPairDataset(train_banks, epoch_size=int(data.epoch_size), seed=0, **common)
    val_set = LoopPairDataset(
        banks.val, epoch_size=int(data.val_size), seed=VAL_SEED, fixed=True, **common
    )
    n_pos = sum(len(p) for p in train_set.pos)
    n_pairs = sum(len(b.pairs) for b in train_banks)
    print(
        f"loopnet: {sum(len(b) for b in train_banks)} train keyframes, {n_pairs} mined pairs "
        f"({n_pos} positive) from {banks.train_names}; validation {banks.val_names}",
        flush=True,
    )
    torch.manual_seed(int(seed))
    context = data.context_m if isinstance(data.context_m, str) else float(data.context_m)
    task = LoopNetTask(model, loss, banks.projection, context)
    return TaskSetup(task=task, train_set=train_set, val_set=val_set, init_from=banks.init_from)
