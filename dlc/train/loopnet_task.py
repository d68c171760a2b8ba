"""``python train.py loopnet``: LC-Net as a :class:`dlc.train.Task` for the shared Trainer.

Config: ``configs/train/loopnet/train.yaml`` (groups ``model``, ``loss``, ``data``,
``experiment``; shared ``trainer`` and ``sensor``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dlc.data.loop_pairs import LoopPairDataset, banks_from_config
from dlc.errors import ConfigError, DataError
from dlc.loop.preprocess import network_projection
from dlc.loop.range_image import RangeProjection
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


@dataclass
class LoopData:
    """Pairs mined from KITTI-layout sequences (``configs/train/loopnet/data/*.yaml``; the
    mining settings are those of :func:`dlc.data.loop_pairs.build_bank`, distances in metres).

    ``forbidden_sequences`` (the test sequences) are refused in training and validation.
    ``extra_sources`` pools more roots: ``[{root, train_sequences, val_sequences}, ...]``
    (the multi-sensor suite, ``data=sensors``). Every sequence is projected with its own
    sensor (simulator ``meta.yaml``, else the config's ``sensor``), as the detector does with
    ``projection=sensor``. ``context_m`` (metres or ``auto``) is the trailing context of each
    keyframe's description (:mod:`dlc.loop.context`), recorded in the checkpoint.
    """

    root: str
    train_sequences: list
    val_sequences: list
    forbidden_sequences: list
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
    extra_sources: list = field(default_factory=list)
    context_m: float | str = "auto"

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

    def pair_settings(self) -> dict[str, float]:
        """The :class:`~dlc.data.loop_pairs.LoopPairDataset` labelling / sampling settings."""
        return dict(
            pos_fraction=float(self.pos_fraction),
            hard_fraction=float(self.hard_fraction),
            pos_threshold=float(self.pos_threshold),
            neg_threshold=float(self.neg_threshold),
            pos_max_distance=float(self.pos_max_distance),
            neg_min_distance=float(self.neg_min_distance),
        )


def make_loopnet_task(
    model: LCNetConfig,
    loss: Callable[..., dict],
    data: LoopData,
    sensor: Mapping[str, Any],
    seed: int,
) -> TaskSetup:
    """The task builder of ``configs/train/loopnet/train.yaml``: keyframe banks of the
    training / validation sequences (range images through ``sensor``'s projection), the pair
    datasets and the task, its LC-Net initialised under ``torch.manual_seed(seed)``."""
    sources = data.sources()
    projection = network_projection(sensor, model)
    gt_size = (data.gt_rows, data.gt_cols)
    mining = vars(data)
    train_banks, val_banks = [], []
    for root, train, val in sources:
        train_banks += banks_from_config(root, train, model, sensor, gt_size, mining,
                                         data.cache_dir)  # fmt: skip
        val_banks += banks_from_config(root, val, model, sensor, gt_size, mining,
                                       data.cache_dir)  # fmt: skip
    train_seqs = [s for _, train, _ in sources for s in train]
    val_seqs = [s for _, _, val in sources for s in val]
    yaw_cols = model.cols if model.encoder == "range" else model.point_columns
    common = dict(encoder=model.encoder, yaw_cols=yaw_cols, **data.pair_settings())
    train_set = LoopPairDataset(train_banks, epoch_size=int(data.epoch_size), seed=0, **common)
    val_set = LoopPairDataset(
        val_banks, epoch_size=int(data.val_size), seed=VAL_SEED, fixed=True, **common
    )
    n_pos = sum(len(p) for p in train_set.pos)
    n_pairs = sum(len(b.pairs) for b in train_banks)
    print(
        f"loopnet: {sum(len(b) for b in train_banks)} train keyframes, {n_pairs} mined pairs "
        f"({n_pos} positive) from {train_seqs}; validation {val_seqs}",
        flush=True,
    )
    torch.manual_seed(int(seed))
    context = data.context_m if isinstance(data.context_m, str) else float(data.context_m)
    task = LoopNetTask(model, loss, projection, context)
    return TaskSetup(task=task, train_set=train_set, val_set=val_set)
