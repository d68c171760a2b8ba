"""Trainer settings (``configs/trainer/*.yaml``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from functools import partial
from typing import Any

import torch
from torch.optim.lr_scheduler import StepLR

from dlc.checkpoint import plain
from dlc.errors import ConfigError
from dlc.train.run_dir import check_resume_setting


def _adam() -> Callable:
    return partial(torch.optim.Adam, lr=1e-3, betas=(0.9, 0.999), weight_decay=0.0)


def _step_lr() -> Callable:
    return partial(StepLR, step_size=60, gamma=0.1)


@dataclass
class TrainerConfig:
    """Trainer settings. ``optimizer(params)`` and ``scheduler(optimizer)`` are factories
    (the ``_partial_: true`` nodes of ``configs/trainer/optimizer`` and ``.../scheduler``); the
    scheduler is stepped once per epoch."""

    epochs: int = 10
    batch_size: int = 4
    val_batch_size: int | None = None
    num_workers: int = 0
    optimizer: Callable[..., torch.optim.Optimizer] = field(default_factory=_adam)
    scheduler: Callable[..., Any] = field(default_factory=_step_lr)
    grad_clip: float = 0.0  # max global grad norm, 0 = off
    precision: str = "fp32"  # fp32 | bf16 (autocast)
    seed: int = 0
    max_steps_per_epoch: int | None = None
    max_val_steps: int | None = None
    log_every: int = 10
    monitor: str | None = None  # default: the task's
    monitor_mode: str | None = None
    progress: bool = True
    resume: bool | str = False  # true | false | auto (dlc.train.run_dir)
    overwrite: bool = False  # a fresh start replaces an earlier training in out_dir
    threads: int | None = None  # torch.set_num_threads when set
    device: str = "auto"  # auto | cpu | cuda
    tensorboard: bool = True

    def __post_init__(self) -> None:
        if self.precision not in ("fp32", "bf16"):
            raise ConfigError(f"trainer.precision must be fp32|bf16, got {self.precision!r}")
        check_resume_setting(self.resume, self.overwrite)

    @classmethod
    def from_any(cls, cfg: Any) -> TrainerConfig:
        """From a :class:`TrainerConfig`, None (the defaults) or a (Dict)Config mapping, whose
        ``optimizer`` / ``scheduler`` nodes are instantiated with ``hydra.utils.instantiate``."""
        if isinstance(cfg, cls):
            return cfg
        if cfg is None:
            return cls()
        data = plain(cfg) if _is_omegaconf(cfg) else dict(cfg)
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ConfigError(
                f"unknown trainer setting(s) {sorted(unknown)}; known: {sorted(known)}"
            )
        for key in ("optimizer", "scheduler"):
            if isinstance(data.get(key), Mapping):
                from hydra.utils import instantiate

                data[key] = instantiate(data[key], _convert_="all")
        return cls(**data)


def _is_omegaconf(cfg: Any) -> bool:
    try:
        from omegaconf import DictConfig
    except ImportError:  # pragma: no cover
        return False
    return isinstance(cfg, DictConfig)
