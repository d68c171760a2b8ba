"""One generic trainer for every network in dlc (D-Net, LC-Net).

A network is trained through a :class:`Task`: an ``nn.Module`` with

- ``training_step(batch) -> dict[str, Tensor]``: ``"loss"`` (the scalar to minimise) plus
  every loss term, logged as ``train/<name>``;
- ``validation_step(batch) -> dict[str, float]``: metrics, averaged over the validation set
  and logged as ``val/<name>``; the one named by ``monitor`` picks ``best.ckpt``;
- optionally ``log_images(writer, step)`` (e.g. a rendered point cloud) and ``on_epoch_start``.

``forward(batch)`` defaults to ``training_step`` so DDP sees a plain forward.

:class:`Trainer` does Adam, StepLR / exponential schedules, gradient clipping, optional bf16
autocast, validation every epoch, TensorBoard, atomic ``last.ckpt`` / ``best.ckpt`` (model,
optimizer, scheduler, epoch, RNG state, resolved config; loadable with
``torch.load(weights_only=True)``), bit-identical ``resume``, seeding, a progress bar and DDP
when started by ``torchrun`` (gloo on CPU, NCCL on GPU).
"""

from __future__ import annotations

import json
import math
import os
import random
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from torch import nn
from torch.utils.data import DataLoader, Dataset, DistributedSampler

from dlc.errors import ConfigError, DataError

CKPT_FORMAT = "dlc-ckpt-1"


class Task(nn.Module):
    """Base class of a trainable task (see the module docstring)."""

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
    """What a task factory (``train.py``'s ``TASKS``) returns for the trainer."""

    task: Task
    train_set: Dataset
    val_set: Dataset | None = None
    collate_fn: Callable | None = None


@dataclass
class TrainerConfig:
    """Trainer settings (``configs/trainer/*.yaml``)."""

    epochs: int = 10
    batch_size: int = 4
    val_batch_size: int | None = None
    num_workers: int = 0
    lr: float = 1e-3
    weight_decay: float = 0.0
    betas: tuple[float, float] = (0.9, 0.999)
    scheduler: str = "step"  # step | exponential | none
    step_size: int = 60  # epochs (step)
    gamma: float = 0.1  # factor per step_size epochs (step) or per epoch (exponential)
    grad_clip: float = 0.0  # max global grad norm, 0 = off
    precision: str = "fp32"  # fp32 | bf16 (autocast)
    seed: int = 0
    max_steps_per_epoch: int | None = None
    max_val_steps: int | None = None
    log_every: int = 10
    monitor: str | None = None  # default: the task's
    monitor_mode: str | None = None
    progress: bool = True
    resume: bool = False
    threads: int | None = None  # torch.set_num_threads when set
    device: str = "auto"  # auto | cpu | cuda
    tensorboard: bool = True

    @classmethod
    def from_any(cls, cfg: Any) -> TrainerConfig:
        if isinstance(cfg, cls):
            return cfg
        if cfg is None:
            return cls()
        try:
            from omegaconf import DictConfig, OmegaConf

            if isinstance(cfg, DictConfig):
                cfg = OmegaConf.to_container(cfg, resolve=True)
        except ImportError:  # pragma: no cover
            pass
        data = dict(cfg)
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise ConfigError(
                f"unknown trainer setting(s) {sorted(unknown)}; known: "
                f"{sorted(cls.__dataclass_fields__)}"
            )
        if "betas" in data:
            data["betas"] = tuple(data["betas"])
        out = cls(**data)
        if out.scheduler not in ("step", "exponential", "none"):
            raise ConfigError(
                f"trainer.scheduler must be step|exponential|none, got {out.scheduler!r}"
            )
        if out.precision not in ("fp32", "bf16"):
            raise ConfigError(f"trainer.precision must be fp32|bf16, got {out.precision!r}")
        return out


# ----------------------------------------------------------------------------- utilities


def seed_everything(seed: int) -> None:
    """Seed Python, NumPy and torch (all devices)."""
    random.seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002 - global state is what users touch
    torch.manual_seed(seed)


def rng_state() -> dict:
    """RNG states of Python, NumPy and torch as tensors/ints (``weights_only``-safe)."""
    np_state = np.random.get_state()  # noqa: NPY002
    py_state = random.getstate()
    state = {
        "torch": torch.get_rng_state(),
        "numpy_keys": torch.from_numpy(np_state[1].astype(np.int64)),
        "numpy_pos": int(np_state[2]),
        "numpy_has_gauss": int(np_state[3]),
        "numpy_cached_gauss": float(np_state[4]),
        "python": torch.tensor(py_state[1], dtype=torch.int64),
        "python_version": int(py_state[0]),
    }
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: Mapping) -> None:
    """Inverse of :func:`rng_state`."""
    torch.set_rng_state(state["torch"])
    np.random.set_state(  # noqa: NPY002
        (
            "MT19937",
            state["numpy_keys"].numpy().astype(np.uint32),
            int(state["numpy_pos"]),
            int(state["numpy_has_gauss"]),
            float(state["numpy_cached_gauss"]),
        )
    )
    random.setstate((int(state["python_version"]), tuple(state["python"].tolist()), None))
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def atomic_save(obj: Any, path: str | Path) -> None:
    """``torch.save`` to a temporary file in the same folder, then ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def plain(obj: Any) -> Any:
    """A config as plain dicts/lists/str/numbers (OmegaConf resolved) for checkpoints."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(obj, DictConfig | ListConfig):
            return OmegaConf.to_container(obj, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    if isinstance(obj, Mapping):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v) for v in obj]
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    return str(obj)


def load_checkpoint(path: str | Path) -> dict:
    """Load a dlc checkpoint with ``weights_only=True``; clear error when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "checkpoint file does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - re-raised with the path
        raise DataError(path, f"not a loadable torch checkpoint ({exc})") from exc
    if not isinstance(ckpt, dict) or "model" not in ckpt:
        raise DataError(path, "not a dlc checkpoint (no 'model' state dict)")
    return ckpt


def load_model_weights(
    model: nn.Module,
    path: str | Path,
    model_name: str | None = None,
    model_config: Mapping | None = None,
) -> dict:
    """Load ``path``'s weights into ``model``, refusing other models or configs clearly.

    Checks, in order: the stored ``model_name``, the stored ``model_config`` against
    ``model_config`` (every differing key is named), then missing / unexpected keys and shape
    mismatches. Returns the checkpoint dict.
    """
    ckpt = load_checkpoint(path)
    stored = ckpt.get("model_name")
    if model_name is not None and stored is not None and stored != model_name:
        raise DataError(path, f"checkpoint is for model {stored!r}, not {model_name!r}")
    if model_config is not None and ckpt.get("model_config") is not None:
        a, b = dict(ckpt["model_config"]), plain(dict(model_config))
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        if diff:
            detail = ", ".join(f"{k}: checkpoint={a.get(k)!r} vs config={b.get(k)!r}" for k in diff)
            raise DataError(path, f"checkpoint model config differs: {detail}")
    apply_state_dict(model, ckpt["model"], path)
    return ckpt


def apply_state_dict(model: nn.Module, state: Mapping, path: str | Path) -> None:
    """``model.load_state_dict(state)`` with an error naming missing / unexpected keys and
    shape mismatches (``path`` is the checkpoint the state came from)."""
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    shapes = sorted(
        f"{k}: checkpoint {tuple(state[k].shape)} vs model {tuple(own[k].shape)}"
        for k in set(own) & set(state)
        if tuple(state[k].shape) != tuple(own[k].shape)
    )
    if missing or unexpected or shapes:
        parts = []
        if missing:
            parts.append(f"missing keys {missing[:5]}")
        if unexpected:
            parts.append(f"unexpected keys {unexpected[:5]}")
        if shapes:
            parts.append(f"shape mismatch {shapes[:5]}")
        raise DataError(path, "checkpoint does not fit the model: " + "; ".join(parts))
    model.load_state_dict(dict(state))


def export_weights(
    ckpt_path: str | Path, out_path: str | Path, extra: Mapping | None = None
) -> None:
    """Write a small inference-only checkpoint (model weights, name, config) from a training one."""
    ckpt = load_checkpoint(ckpt_path)
    small = {
        "format": CKPT_FORMAT,
        "model_name": ckpt.get("model_name"),
        "model_config": ckpt.get("model_config"),
        "model": {k: v.detach().clone().float() for k, v in ckpt["model"].items()},
        "epoch": ckpt.get("epoch"),
        "metrics": ckpt.get("metrics", {}),
        "config": ckpt.get("config"),
    }
    if extra:
        small.update(plain(dict(extra)))
    atomic_save(small, out_path)


def _ddp_env() -> tuple[int, int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    return world, rank, local


def _to_device(batch: Any, device: torch.device) -> Any:
    if isinstance(batch, torch.Tensor):
        return batch.to(device, non_blocking=True)
    if isinstance(batch, Mapping):
        return {k: _to_device(v, device) for k, v in batch.items()}
    if isinstance(batch, list | tuple):
        return type(batch)(_to_device(v, device) for v in batch)
    return batch


# ----------------------------------------------------------------------------- trainer


class Trainer:
    """Train a :class:`Task` on a dataset; see the module docstring.

    Args:
        cfg: trainer settings (:class:`TrainerConfig`, a dict or a DictConfig).
        task: the task to train (moved to the device, wrapped in DDP when distributed).
        train_set, val_set: torch datasets; ``set_epoch(epoch)`` is called when they have it.
        out_dir: run directory (checkpoints, ``tb/`` events, ``metrics.jsonl``).
        collate_fn: batch collation (default torch's).
        config: the full resolved run config, stored in checkpoints.
    """

    def __init__(
        self,
        cfg: Any,
        task: Task,
        train_set: Dataset,
        val_set: Dataset | None = None,
        out_dir: str | Path = ".",
        collate_fn: Callable | None = None,
        config: Any = None,
    ):
        self.cfg = TrainerConfig.from_any(cfg)
        self.task = task
        self.train_set = train_set
        self.val_set = val_set
        self.out_dir = Path(out_dir)
        self.collate_fn = collate_fn
        self.config = plain(config) if config is not None else {"trainer": plain(vars(self.cfg))}
        self.monitor = self.cfg.monitor or task.monitor
        self.monitor_mode = self.cfg.monitor_mode or task.monitor_mode
        if self.monitor_mode not in ("min", "max"):
            raise ConfigError(f"monitor_mode must be min|max, got {self.monitor_mode!r}")
        self.world, self.rank, self.local_rank = _ddp_env()
        self.epoch = 0
        self.global_step = 0
        self.best = math.inf if self.monitor_mode == "min" else -math.inf
        self.history: list[dict] = []

    # -- setup
    @property
    def is_main(self) -> bool:
        return self.rank == 0

    def _setup(self) -> None:
        if self.cfg.threads:
            torch.set_num_threads(int(self.cfg.threads))
        want_cuda = self.cfg.device == "cuda" or (
            self.cfg.device == "auto" and torch.cuda.is_available()
        )
        if self.world > 1 and not dist.is_initialized():
            dist.init_process_group(backend="nccl" if want_cuda else "gloo")
        if want_cuda:
            torch.cuda.set_device(self.local_rank)
            self.device = torch.device("cuda", self.local_rank)
        else:
            self.device = torch.device("cpu")
        seed_everything(self.cfg.seed + self.rank)
        self.task.to(self.device)
        if self.world > 1:
            from torch.nn.parallel import DistributedDataParallel

            self.model = DistributedDataParallel(
                self.task, device_ids=[self.local_rank] if want_cuda else None
            )
        else:
            self.model = self.task
        params = [p for p in self.task.parameters() if p.requires_grad]
        self.optimizer = torch.optim.Adam(
            params, lr=self.cfg.lr, betas=self.cfg.betas, weight_decay=self.cfg.weight_decay
        )
        if self.cfg.scheduler == "step":
            self.scheduler = torch.optim.lr_scheduler.StepLR(
                self.optimizer, step_size=self.cfg.step_size, gamma=self.cfg.gamma
            )
        elif self.cfg.scheduler == "exponential":
            self.scheduler = torch.optim.lr_scheduler.ExponentialLR(
                self.optimizer, gamma=self.cfg.gamma
            )
        else:
            self.scheduler = torch.optim.lr_scheduler.LambdaLR(self.optimizer, lambda _: 1.0)
        self.writer = None
        if self.is_main:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            if self.cfg.tensorboard:
                from torch.utils.tensorboard import SummaryWriter

                self.writer = SummaryWriter(str(self.out_dir / "tb"))

    def _loader(self, dataset: Dataset, train: bool) -> DataLoader:
        sampler = DistributedSampler(
            dataset,
            num_replicas=self.world,
            rank=self.rank,
            shuffle=train,
            seed=self.cfg.seed,
            drop_last=False,
        )
        bs = self.cfg.batch_size if train else (self.cfg.val_batch_size or self.cfg.batch_size)
        return DataLoader(
            dataset,
            batch_size=bs,
            sampler=sampler,
            num_workers=self.cfg.num_workers,
            collate_fn=self.collate_fn,
            drop_last=False,
        )

    # -- checkpoints
    def checkpoint(self, metrics: Mapping[str, float] | None = None) -> dict:
        return {
            "format": CKPT_FORMAT,
            "model_name": self.task.model_name,
            "model_config": plain(self.task.model_config()),
            "model": self.task.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "scheduler": self.scheduler.state_dict(),
            "epoch": self.epoch,
            "global_step": self.global_step,
            "best": float(self.best),
            "monitor": self.monitor,
            "metrics": {k: float(v) for k, v in (metrics or {}).items()},
            "rng": rng_state(),
            "config": self.config,
        }

    def _resume(self) -> None:
        path = self.out_dir / "last.ckpt"
        if not path.is_file():
            if self.is_main:
                print(f"resume=true but {path} does not exist: starting from scratch")
            return
        ckpt = load_model_weights(self.task, path, model_name=self.task.model_name)
        self.optimizer.load_state_dict(ckpt["optimizer"])
        self.scheduler.load_state_dict(ckpt["scheduler"])
        self.epoch = int(ckpt["epoch"])
        self.global_step = int(ckpt["global_step"])
        self.best = float(ckpt["best"])
        set_rng_state(ckpt["rng"])
        hist = self.out_dir / "metrics.jsonl"
        if hist.is_file():
            self.history = [json.loads(x) for x in hist.read_text().splitlines() if x.strip()]
            self.history = [h for h in self.history if h["epoch"] <= self.epoch]
        if self.is_main:
            print(f"resumed from {path} at epoch {self.epoch}")

    # -- loops
    def _autocast(self):
        return torch.autocast(
            device_type=self.device.type,
            dtype=torch.bfloat16,
            enabled=self.cfg.precision == "bf16",
        )

    def _set_epoch(self, epoch: int) -> None:
        for ds in (self.train_set, self.val_set):
            if ds is not None and hasattr(ds, "set_epoch"):
                ds.set_epoch(epoch)
        if hasattr(self.task, "on_epoch_start"):
            self.task.on_epoch_start(epoch)

    def train_epoch(self, loader: DataLoader) -> dict[str, float]:
        from tqdm.auto import tqdm

        self.model.train()
        sums: dict[str, float] = {}
        n = 0
        total = len(loader)
        if self.cfg.max_steps_per_epoch:
            total = min(total, self.cfg.max_steps_per_epoch)
        bar = tqdm(
            total=total,
            desc=f"epoch {self.epoch + 1}/{self.cfg.epochs}",
            disable=not (self.cfg.progress and self.is_main),
            leave=False,
        )
        for step, batch in enumerate(loader):
            if step >= total:
                break
            batch = _to_device(batch, self.device)
            with self._autocast():
                out = self.model(batch)
            loss = out["loss"]
            if not torch.isfinite(loss):
                raise FloatingPointError(
                    f"non-finite loss {loss.item()} at epoch {self.epoch + 1} step {step}: "
                    + ", ".join(f"{k}={float(v):.4g}" for k, v in out.items())
                )
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if self.cfg.grad_clip and self.cfg.grad_clip > 0:
                gnorm = torch.nn.utils.clip_grad_norm_(self.task.parameters(), self.cfg.grad_clip)
                out = {**out, "grad_norm": gnorm}
            self.optimizer.step()
            self.global_step += 1
            vals = {k: float(v.detach()) for k, v in out.items()}
            for k, v in vals.items():
                sums[k] = sums.get(k, 0.0) + v
            n += 1
            if self.writer is not None and self.global_step % max(self.cfg.log_every, 1) == 0:
                for k, v in vals.items():
                    self.writer.add_scalar(f"train/{k}", v, self.global_step)
                self.writer.add_scalar("lr", self.optimizer.param_groups[0]["lr"], self.global_step)
            bar.set_postfix(loss=f"{vals['loss']:.4f}")
            bar.update()
        bar.close()
        return {k: v / max(n, 1) for k, v in sums.items()}

    @torch.no_grad()
    def validate(self, loader: DataLoader) -> dict[str, float]:
        self.model.eval()
        sums: dict[str, float] = {}
        n = 0
        for step, batch in enumerate(loader):
            if self.cfg.max_val_steps and step >= self.cfg.max_val_steps:
                break
            batch = _to_device(batch, self.device)
            with self._autocast():
                metrics = self.task.validation_step(batch)
            for k, v in metrics.items():
                sums[k] = sums.get(k, 0.0) + float(v)
            n += 1
        keys = sorted(sums)
        if self.world > 1:
            t = torch.tensor([sums[k] for k in keys] + [n], dtype=torch.float64)
            dist.all_reduce(t)
            sums = dict(zip(keys, t[:-1].tolist(), strict=True))
            n = int(t[-1].item())
        return {k: sums[k] / max(n, 1) for k in keys}

    def _improved(self, value: float) -> bool:
        return value < self.best if self.monitor_mode == "min" else value > self.best

    def fit(self) -> dict:
        """Train for ``cfg.epochs`` epochs (continuing from ``last.ckpt`` with ``resume``).

        Returns a summary: epochs, best monitored value, final metrics, checkpoint paths.
        """
        self._setup()
        if self.cfg.resume:
            self._resume()
        train_loader = self._loader(self.train_set, train=True)
        val_loader = self._loader(self.val_set, train=False) if self.val_set is not None else None
        t0 = time.time()
        metrics: dict[str, float] = {}
        while self.epoch < self.cfg.epochs:
            self._set_epoch(self.epoch)
            train_loader.sampler.set_epoch(self.epoch)
            train_stats = self.train_epoch(train_loader)
            val_stats = self.validate(val_loader) if val_loader is not None else {}
            lr = self.optimizer.param_groups[0]["lr"]
            self.scheduler.step()
            self.epoch += 1
            metrics = {**{f"train/{k}": v for k, v in train_stats.items()}}
            metrics.update({f"val/{k}": v for k, v in val_stats.items()})
            monitored = val_stats.get(self.monitor, train_stats.get(self.monitor))
            if monitored is None:
                raise ConfigError(
                    f"monitored metric {self.monitor!r} is neither a validation metric "
                    f"{sorted(val_stats)} nor a training term {sorted(train_stats)}"
                )
            improved = self._improved(monitored)
            if improved:
                self.best = float(monitored)
            if self.is_main:
                record = {"epoch": self.epoch, "lr": lr, "time_s": time.time() - t0, **metrics}
                self.history.append(record)
                with open(self.out_dir / "metrics.jsonl", "a") as f:
                    f.write(json.dumps(record) + "\n")
                if self.writer is not None:
                    for k, v in val_stats.items():
                        self.writer.add_scalar(f"val/{k}", v, self.epoch)
                    self.writer.add_scalar("epoch_lr", lr, self.epoch)
                    if hasattr(self.task, "log_images"):
                        self.task.log_images(self.writer, self.epoch)
                    self.writer.flush()
                ckpt = self.checkpoint(metrics)
                atomic_save(ckpt, self.out_dir / "last.ckpt")
                if improved:
                    atomic_save(ckpt, self.out_dir / "best.ckpt")
                shown = ", ".join(f"{k}={v:.4g}" for k, v in metrics.items())
                print(f"epoch {self.epoch}/{self.cfg.epochs} lr={lr:.3g} {shown}", flush=True)
        if self.writer is not None:
            self.writer.close()
        summary = {
            "epochs": self.epoch,
            "monitor": self.monitor,
            "best": self.best,
            "final": metrics,
            "time_s": time.time() - t0,
            "last_ckpt": str(self.out_dir / "last.ckpt"),
            "best_ckpt": str(self.out_dir / "best.ckpt"),
        }
        if self.is_main:
            (self.out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
        if self.world > 1 and dist.is_initialized():
            dist.barrier()
            dist.destroy_process_group()
        return summary
