"""Checkpoint I/O of every dlc network: atomic save, ``weights_only`` load, content checks and
the export of a trained network's weights + config.

A checkpoint is a dict with ``model`` (a state dict), ``model_name``, ``model_config`` (plain
hyper-parameters) and, for training checkpoints, the optimizer / scheduler / RNG state and the
resolved run ``config``. A training checkpoint holds the *task's* state dict, whose network sits
under the ``model.`` prefix (beside e.g. loss buffers); an exported one holds the network's own.
:func:`network_state` is the one place that tells them apart.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import nn

from dlc.errors import DataError

CKPT_FORMAT = "dlc-ckpt-1"
#: where a training task keeps its network (``Task.model``) in its state dict
TASK_PREFIX = "model."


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


def check_model_name(ckpt: Mapping, model_name: str | None, path: str | Path) -> None:
    """Refuse a checkpoint stored for another model (a missing name is accepted)."""
    stored = ckpt.get("model_name")
    if model_name is not None and stored is not None and stored != model_name:
        raise DataError(path, f"checkpoint is for model {stored!r}, not {model_name!r}")


def network_state(state: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The network's own weights: the ``model.`` part of a training task's state dict (other
    task entries dropped), or ``state`` itself when it is already a network's."""
    if any(k.startswith(TASK_PREFIX) for k in state):
        n = len(TASK_PREFIX)
        return {k[n:]: v for k, v in state.items() if k.startswith(TASK_PREFIX)}
    return dict(state)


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


def load_network_weights(model: nn.Module, ckpt: Mapping, path: str | Path) -> None:
    """Load a (training or exported) checkpoint's network weights into the network ``model``."""
    apply_state_dict(model, network_state(ckpt["model"]), path)


def load_model_weights(
    model: nn.Module,
    path: str | Path,
    model_name: str | None = None,
    model_config: Mapping | None = None,
) -> dict:
    """Load ``path``'s state dict into ``model`` as stored (a training task into a task),
    refusing other models or configs clearly.

    Checks, in order: the stored ``model_name``, the stored ``model_config`` against
    ``model_config`` (every differing key is named), then missing / unexpected keys and shape
    mismatches. Returns the checkpoint dict.
    """
    ckpt = load_checkpoint(path)
    check_model_name(ckpt, model_name, path)
    if model_config is not None and ckpt.get("model_config") is not None:
        a, b = dict(ckpt["model_config"]), plain(dict(model_config))
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        if diff:
            detail = ", ".join(f"{k}: checkpoint={a.get(k)!r} vs config={b.get(k)!r}" for k in diff)
            raise DataError(path, f"checkpoint model config differs: {detail}")
    apply_state_dict(model, ckpt["model"], path)
    return ckpt


def inference_checkpoint(ckpt: Mapping, extra: Mapping | None = None) -> dict:
    """The small inference-only checkpoint of a training one: the network's fp32 weights, its
    name and config, the run's config, epoch and metrics, plus ``extra`` entries."""
    return {
        "format": CKPT_FORMAT,
        "model_name": ckpt.get("model_name"),
        "model_config": ckpt.get("model_config"),
        "model": {k: v.detach().clone().float() for k, v in network_state(ckpt["model"]).items()},
        "epoch": ckpt.get("epoch"),
        "metrics": ckpt.get("metrics", {}),
        "config": ckpt.get("config"),
        **plain(dict(extra or {})),
    }


def export_weights(
    ckpt_path: str | Path, out_path: str | Path, extra: Mapping | None = None
) -> dict:
    """Write :func:`inference_checkpoint` of the training checkpoint ``ckpt_path`` to
    ``out_path`` (atomically). Returns what was saved."""
    small = inference_checkpoint(load_checkpoint(ckpt_path), extra)
    atomic_save(small, out_path)
    return small
