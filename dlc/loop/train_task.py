"""``python train.py loopnet``: LC-Net as a :class:`dlc.train.Task` for the shared Trainer.

Config: ``configs/train/loopnet/train.yaml`` (groups ``model``, ``loss``, ``data``,
``experiment``; shared ``trainer`` and ``sensor``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from dlc.data.loop_pairs import LoopPairDataset, banks_from_config
from dlc.errors import ConfigError, DataError
from dlc.loop.preprocess import Preprocessor, network_projection
from dlc.loop.range_image import RangeProjection
from dlc.losses.loop import loop_loss
from dlc.models.lc_net import LCNet, LCNetConfig
from dlc.train.trainer import Task, TaskSetup


def average_precision(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the precision/recall curve (step-wise average precision)."""
    labels = np.asarray(labels) > 0.5
    if labels.sum() == 0:
        return 0.0
    order = np.argsort(-np.asarray(scores), kind="stable")
    tp = np.cumsum(labels[order])
    precision = tp / np.arange(1, len(order) + 1)
    return float((precision * labels[order]).sum() / labels.sum())


class LoopNetTask(Task):
    """LC-Net with ``L = w_ce L_ce + w_reg L_reg``; ``best.ckpt`` by validation AP."""

    monitor = "ap"
    monitor_mode = "max"
    model_name = "lc_net"

    def __init__(self, model_cfg: LCNetConfig, loss_cfg: dict, projection: RangeProjection):
        super().__init__()
        self.model = LCNet(model_cfg)
        self.loss_cfg = {"w_ce": 1.0, "w_reg": 1.0, "sigma_bins": 1.0, **dict(loss_cfg)}
        self.projection = projection
        self._val: list[tuple[np.ndarray, np.ndarray]] = []

    def model_config(self) -> dict:
        return {**self.model.cfg.to_dict(), "projection": self.projection.to_dict()}

    def _loss(self, batch) -> tuple[dict, dict]:
        out = self.model(batch["query"], batch["cand"])
        terms = loop_loss(out, batch["label"], batch["yaw"], **self.loss_cfg)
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


def _plain(x: Any) -> Any:
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(x, DictConfig | ListConfig):
            return OmegaConf.to_container(x, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    return x


def make_loopnet_task(cfg) -> TaskSetup:
    """Build task and datasets from the composed ``configs/train/loopnet/train.yaml``."""
    model_cfg = LCNetConfig(**_plain(cfg.model))
    data = _plain(cfg.data)
    root = Path(data["root"])
    if not (root / "sequences").is_dir():
        raise DataError(root, "no sequences/ folder: generate it with scripts/make_synthetic.py")
    train_seqs = [str(s) for s in data["train_sequences"]]
    val_seqs = [str(s) for s in data["val_sequences"]]
    test = {str(s) for s in data.get("forbidden_sequences", [])}
    if test & set(train_seqs + val_seqs):
        raise ConfigError(f"test sequences {sorted(test & set(train_seqs + val_seqs))} in training")
    sensor = _plain(cfg.sensor)
    projection = network_projection(sensor, model_cfg)
    pre = Preprocessor(model_cfg, projection)
    cache = data.get("cache_dir")
    gt_size = (data.get("gt_rows"), data.get("gt_cols"))
    train_banks = banks_from_config(root, train_seqs, pre, sensor, gt_size, data, cache)
    val_banks = banks_from_config(root, val_seqs, pre, sensor, gt_size, data, cache)
    yaw_cols = model_cfg.cols if model_cfg.encoder == "range" else model_cfg.point_columns
    common = dict(
        encoder=model_cfg.encoder,
        yaw_cols=yaw_cols,
        pos_fraction=float(data.get("pos_fraction", 0.5)),
        hard_fraction=float(data.get("hard_fraction", 0.25)),
        pos_threshold=float(data.get("pos_threshold", 0.3)),
        neg_threshold=float(data.get("neg_threshold", 0.15)),
        pos_max_distance=float(data.get("pos_max_distance", 4.0)),
        neg_min_distance=float(data.get("neg_min_distance", 8.0)),
    )
    train_set = LoopPairDataset(
        train_banks, epoch_size=int(data.get("epoch_size", 2048)), seed=0, **common
    )
    val_set = LoopPairDataset(
        val_banks, epoch_size=int(data.get("val_size", 512)), seed=12345, fixed=True, **common
    )
    n_pos = sum(len(p) for p in train_set.pos)
    n_pairs = sum(len(b.pairs) for b in train_banks)
    print(
        f"loopnet: {sum(len(b) for b in train_banks)} train keyframes, {n_pairs} mined pairs "
        f"({n_pos} positive) from {train_seqs}; validation {val_seqs}",
        flush=True,
    )
    task = LoopNetTask(model_cfg, _plain(cfg.loss), projection)
    return TaskSetup(task=task, train_set=train_set, val_set=val_set)
