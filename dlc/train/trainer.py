"""One generic trainer for every network in dlc (D-Net, LC-Net).

A network is trained through a :class:`~dlc.train.task.Task`. :class:`Trainer` builds the
optimizer and the per-epoch lr scheduler from the config's factories, does gradient clipping,
optional bf16 autocast, validation every epoch, TensorBoard, atomic ``last.ckpt`` /
``best.ckpt`` (model, optimizer, scheduler, epoch, RNG state, resolved config, content hash;
loadable with ``torch.load(weights_only=True)``), bit-identical ``resume`` (``true|auto``, see
:mod:`dlc.train.run_dir`; a damaged ``last.ckpt`` is refused), seeding, a progress bar and DDP
when started by ``torchrun`` or as the tasks of a SLURM job (:mod:`dlc.train.distributed`; gloo
on CPU, NCCL on GPU).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch.utils.data import DataLoader, Dataset, DistributedSampler

from dlc.checkpoint import (
    CKPT_FORMAT,
    atomic_save,
    load_checkpoint,
    load_model_weights,
    plain,
    save_checkpoint,
)
from dlc.errors import ConfigError, DataError
from dlc.train.config import TrainerConfig
from dlc.train.distributed import dist_env, init_process_group
from dlc.train.rng import rng_state, seed_everything, set_rng_state
from dlc.train.run_dir import cut_history, prepare_out_dir
from dlc.train.task import Task


def _to_device(batch: Any, device: torch.device) -> Any:
    if isinstance(batch, torch.Tensor):
        return batch.to(device, non_blocking=True)
    if isinstance(batch, Mapping):
        return {k: _to_device(v, device) for k, v in batch.items()}
    if isinstance(batch, list | tuple):
        return type(batch)(_to_device(v, device) for v in batch)
    return batch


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
        self.dist = env = dist_env()  # torchrun's or SLURM's variables
        self.world, self.rank, self.local_rank = env.world, env.rank, env.local_rank
        self.epoch = 0
        self.global_step = 0
        self.best = math.inf if self.monitor_mode == "min" else -math.inf
        self.best_epoch = 0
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
        if self.world > 1:
            init_process_group(self.dist, backend="nccl" if want_cuda else "gloo")
        if want_cuda:
            # a SLURM task bound to its own GPU (--gpus-per-task) sees only that one
            self.device = torch.device("cuda", self.local_rank % torch.cuda.device_count())
            torch.cuda.set_device(self.device)
        else:
            self.device = torch.device("cpu")
        seed_everything(self.cfg.seed + self.rank)
        self.task.to(self.device)
        if self.world > 1:
            from torch.nn.parallel import DistributedDataParallel

            self.model = DistributedDataParallel(
                self.task, device_ids=[self.device.index] if want_cuda else None
            )
        else:
            self.model = self.task
        params = [p for p in self.task.parameters() if p.requires_grad]
        self.optimizer = self.cfg.optimizer(params)
        self.scheduler = self.cfg.scheduler(self.optimizer)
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
            "best_epoch": self.best_epoch,
            "monitor": self.monitor,
            "metrics": {k: float(v) for k, v in (metrics or {}).items()},
            "rng": rng_state(),
            "config": self.config,
        }

    def _resume(self, path: Path) -> None:
        """Continue from the (checked) training checkpoint ``path``."""
        ckpt = load_model_weights(self.task, path, model_name=self.task.model_name)
        self.optimizer.load_state_dict(ckpt["optimizer"])
        self.scheduler.load_state_dict(ckpt["scheduler"])
        self.epoch = int(ckpt["epoch"])
        self.global_step = int(ckpt["global_step"])
        self.best = float(ckpt["best"])
        self.best_epoch = int(ckpt.get("best_epoch", 0))
        set_rng_state(ckpt["rng"])
        if self.is_main:
            print(f"resumed from {path} at epoch {self.epoch}")
            self._repair_best(path, ckpt)

    def _repair_best(self, last: Path, ckpt: dict) -> None:
        """After a stop between writing ``last.ckpt`` and ``best.ckpt`` of an improved epoch,
        ``best.ckpt`` is rewritten from ``last.ckpt`` (both are that epoch)."""
        best = self.out_dir / "best.ckpt"
        if self.best_epoch != self.epoch:
            return
        try:
            if load_checkpoint(best, hint=False).get("epoch") == self.epoch:
                return
        except DataError:
            pass  # missing or damaged: it is rewritten
        atomic_save(ckpt, best)
        print(f"{best}: rewritten from {last.name}, whose epoch {self.epoch} is the best")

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

    def _train_step(self, step: int, batch: Any) -> dict[str, float]:
        """One optimizer step; returns the logged terms (plus ``grad_norm`` when clipping)."""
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
        return {k: float(v.detach()) for k, v in out.items()}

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
            vals = self._train_step(step, batch)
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

    def _monitored(self, train_stats: Mapping, val_stats: Mapping) -> float:
        monitored = val_stats.get(self.monitor, train_stats.get(self.monitor))
        if monitored is None:
            raise ConfigError(
                f"monitored metric {self.monitor!r} is neither a validation metric "
                f"{sorted(val_stats)} nor a training term {sorted(train_stats)}"
            )
        return monitored

    def _record_epoch(self, lr: float, t0: float, metrics: dict, val_stats: dict, improved: bool):
        """Rank 0: append to ``metrics.jsonl``, log to TensorBoard, write the checkpoints."""
        record = {"epoch": self.epoch, "lr": lr, "time_s": time.time() - t0, **metrics}
        self.history.append(record)
        with open(self.out_dir / "metrics.jsonl", "a") as f:
            f.write(json.dumps(record) + "\n")  # one write: a stop leaves whole lines
        if self.writer is not None:
            for k, v in val_stats.items():
                self.writer.add_scalar(f"val/{k}", v, self.epoch)
            self.writer.add_scalar("epoch_lr", lr, self.epoch)
            if hasattr(self.task, "log_images"):
                self.task.log_images(self.writer, self.epoch)
            self.writer.flush()
        # last.ckpt first: a stop before best.ckpt is repaired on resume (_repair_best)
        ckpt = save_checkpoint(self.checkpoint(metrics), self.out_dir / "last.ckpt")
        if improved:
            atomic_save(ckpt, self.out_dir / "best.ckpt")  # the same, hash included
        shown = ", ".join(f"{k}={v:.4g}" for k, v in metrics.items())
        print(f"epoch {self.epoch}/{self.cfg.epochs} lr={lr:.3g} {shown}", flush=True)

    def fit(self) -> dict:
        """Train for ``cfg.epochs`` epochs (continuing from ``last.ckpt`` with ``resume``).

        Returns a summary: epochs, best monitored value, final metrics, checkpoint paths.
        Before anything is written, raises :class:`ConfigError` when ``out_dir`` does not fit
        ``resume`` / ``overwrite`` and :class:`DataError` for a damaged ``last.ckpt``
        (:func:`dlc.train.run_dir.prepare_out_dir`); ``metrics.jsonl`` is cut back to the
        epoch the run goes on from.
        """
        start = prepare_out_dir(self.out_dir, self.cfg.resume, self.cfg.overwrite, self.is_main)
        self._setup()
        if start is not None:
            self._resume(start)
        self.history = cut_history(self.out_dir / "metrics.jsonl", self.epoch, self.is_main)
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
            monitored = self._monitored(train_stats, val_stats)
            improved = self._improved(monitored)
            if improved:
                self.best, self.best_epoch = float(monitored), self.epoch
            if self.is_main:
                self._record_epoch(lr, t0, metrics, val_stats, improved)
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
