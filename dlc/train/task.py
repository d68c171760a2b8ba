"""The contract between a network and the :class:`~dlc.train.trainer.Trainer`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn
from torch.utils.data import Dataset


class Task(nn.Module):
    """Base class of a trainable task: an ``nn.Module`` holding the network as ``model`` with

    - ``training_step(batch) -> dict[str, Tensor]``: ``"loss"`` (the scalar to minimise) plus
      every loss term, logged as ``train/<name>``;
    - ``validation_step(batch) -> dict[str, float]``: metrics, averaged over the validation set
      and logged as ``val/<name>``; the one named by ``monitor`` picks ``best.ckpt``;
    - optionally ``log_images(writer, step)`` (e.g. a rendered point cloud) and
      ``on_epoch_start(epoch)``.

    ``forward(batch)`` defaults to ``training_step`` so DDP sees a plain forward.
    """

    #: metric (a key of ``validation_step``'s dict) that selects ``best.ckpt``
    monitor: str = "loss"
    #: ``"min"`` or ``"max"``
    monitor_mode: str = "min"
    #: name stored in checkpoints so that weights of another model are refused
    model_name: str = "model"

    def training_step(self, batch: Any) -> dict[str, torch.Tensor]:  # pragma: no cover
        raise NotImplementedError

    def validation_step(self, batch: Any) -> dict[str, float]:  # pragma: no cover
        raise NotImplementedError

    def forward(self, batch: Any) -> dict[str, torch.Tensor]:
        return self.training_step(batch)

    def model_config(self) -> dict:
        """Plain-dict hyper-parameters of the model (stored in checkpoints)."""
        return {}


@dataclass
class TaskSetup:
    """What a task builder (the ``task._target_`` of ``configs/train/<task>/train.yaml``)
    returns for the trainer."""

    task: Task
    train_set: Dataset
    val_set: Dataset | None = None
    collate_fn: Callable | None = None
    #: the checkpoint ``init_from=auto`` starts the network from (chosen by the data, e.g. the
    #: shipped LC-Net for the recording's field of view); None: auto starts from scratch
    init_from: str | None = None
