"""Checkpoint I/O of every dlc network: atomic save with a content hash, a ``weights_only`` load
that checks the file before trusting it, and the export of a trained network's weights + config.

A checkpoint is a dict with ``model`` (a state dict), ``model_name``, ``model_config`` (plain
hyper-parameters) and, for training checkpoints, the optimizer / scheduler / RNG state and the
resolved run ``config``. A training checkpoint holds the *task's* state dict, whose network sits
under the ``model.`` prefix (beside e.g. loss buffers); an exported one holds the network's own.
:func:`network_state` is the one place that tells them apart.

Integrity (:func:`load_checkpoint`): the zip archive's CRC-32 checksums, the SHA-256
:func:`content_hash` that :func:`save_checkpoint` stores under ``sha256`` (over every entry:
tensors' dtype, shape and bytes, every other value exactly), and finite weights. A checkpoint of
the earlier format ``dlc-ckpt-1`` has no hash: it is accepted with the other two checks and a
warning. Every refusal is one :class:`~dlc.errors.DataError` line naming the file.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import re
import warnings
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from dlc.errors import DataError

#: the format of checkpoints written now: ``dlc-ckpt-1`` plus the ``sha256`` content hash
CKPT_FORMAT = "dlc-ckpt-2"
#: formats (None: no ``format`` entry) written before the hash: accepted without one
LEGACY_FORMATS = (None, "dlc-ckpt-1")
#: the entry holding :func:`content_hash`
HASH_KEY = "sha256"
#: where a training task keeps its network (``Task.model``) in its state dict
TASK_PREFIX = "model."
#: a training run's two checkpoints, each the other's alternative when one is damaged
TRAINING_CKPTS = ("last.ckpt", "best.ckpt")

#: the entry recording the intensity convention a network was trained with
INTENSITY_KEY = "intensity"
#: intensities in ``[0, 1]``, what dlc's readers hand the pipeline (:mod:`dlc.io.intensity`);
#: checkpoints from before the record were trained on it too
INTENSITY_UNIT = "unit"

_ZIP_MAGIC = b"PK\x03\x04"


def atomic_save(obj: Any, path: str | Path) -> None:
    """``torch.save`` to a temporary file in the same folder, then ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def content_hash(ckpt: Mapping) -> str:
    """SHA-256 (hex) of every entry of ``ckpt`` but :data:`HASH_KEY`: keys in sorted order,
    tensors as dtype, shape and raw bytes, other values by type and exact value (floats in
    hex). It survives a ``torch.load`` / ``torch.save`` round trip and a move between devices."""
    h = hashlib.sha256()
    _feed(h, {k: v for k, v in ckpt.items() if k != HASH_KEY})
    return h.hexdigest()


def _scalar(obj: Any) -> bytes:
    if obj is None:
        return b"N;"
    if isinstance(obj, bool):
        return b"b1;" if obj else b"b0;"
    if isinstance(obj, int):
        return f"i{obj};".encode()
    if isinstance(obj, float):
        return f"f{obj.hex()};".encode()
    if isinstance(obj, str):
        raw = obj.encode()
        return f"s{len(raw)}:".encode() + raw
    if isinstance(obj, torch.dtype | torch.device | torch.Size):
        return _scalar(f"{type(obj).__name__}:{obj}")
    raise TypeError(f"a checkpoint cannot hold a {type(obj).__name__} ({obj!r})")


def _feed(h: Any, obj: Any) -> None:
    """Feed ``obj``'s canonical bytes to the hash ``h``."""
    if isinstance(obj, torch.Tensor):
        t = obj.detach().cpu().contiguous()
        h.update(f"T{t.dtype}{tuple(t.shape)}:".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy())
    elif isinstance(obj, Mapping):
        items = sorted(((_scalar(k), v) for k, v in obj.items()), key=lambda kv: kv[0])
        h.update(f"D{len(items)}:".encode())
        for key, value in items:
            h.update(key)
            _feed(h, value)
    elif isinstance(obj, list | tuple):
        h.update(f"L{len(obj)}:".encode())
        for value in obj:
            _feed(h, value)
    elif isinstance(obj, np.generic):
        _feed(h, obj.item())
    else:
        h.update(_scalar(obj))


def save_checkpoint(ckpt: Mapping, path: str | Path) -> dict:
    """Write ``ckpt`` atomically as format :data:`CKPT_FORMAT` with its :func:`content_hash`.
    Returns what was written."""
    stamped = {**ckpt, "format": CKPT_FORMAT}
    stamped[HASH_KEY] = content_hash(stamped)
    atomic_save(stamped, path)
    return stamped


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


def _read(path: Path) -> dict:
    """``torch.load(weights_only=True)`` of a file whose zip checksums were checked first;
    every failure is one line about the file (never torch's advice to load unsafely)."""
    with path.open("rb") as f:
        head = f.read(4)
    if not head:
        raise DataError(path, "empty file, not a dlc checkpoint")
    is_zip = head == _ZIP_MAGIC
    if is_zip:
        try:
            with zipfile.ZipFile(path) as z:
                bad = z.testzip()
        except (zipfile.BadZipFile, EOFError, OSError) as exc:
            problem = f"the zip archive is truncated or corrupted ({exc})"
            raise DataError(path, f"damaged checkpoint: {problem}") from None
        if bad is not None:
            problem = f"the bytes of {bad} do not match their checksum"
            raise DataError(path, f"damaged checkpoint: {problem} (changed after writing)")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch's messages span lines, advise unsafe loads
        found = re.search(r"GLOBAL (\S+)", str(exc))
        if isinstance(exc, pickle.UnpicklingError) and found:
            problem = (
                f"it refers to the Python object {found[1]}, which a checkpoint of tensors and "
                "plain data never holds (not loaded: that could run code)"
            )
            raise DataError(path, f"not a dlc checkpoint: {problem}") from None
        if not is_zip:
            raise DataError(
                path, "not a dlc checkpoint (not a file written by torch.save)"
            ) from None
        raise DataError(path, "damaged checkpoint: torch cannot read its contents") from None
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("model"), Mapping):
        raise DataError(path, "not a dlc checkpoint (no 'model' state dict)")
    return ckpt


def _check_finite(state: Mapping, path: Path) -> None:
    counts = {
        k: int((~torch.isfinite(v)).sum())
        for k, v in state.items()
        if isinstance(v, torch.Tensor) and v.is_floating_point()
    }
    bad = {k: n for k, n in counts.items() if n}
    if bad:
        k = next(iter(bad))
        more = f" (and in {len(bad) - 1} more tensor(s))" if len(bad) > 1 else ""
        problem = f"{bad[k]} of {state[k].numel()} values of {k!r} are NaN or infinite{more}"
        raise DataError(
            path, f"unusable weights: {problem} (a diverged training or a damaged file)"
        )


def _verify(ckpt: dict, path: Path) -> None:
    """The content hash (or the legacy format without one) and finite weights."""
    stored = ckpt.get(HASH_KEY)
    fmt = ckpt.get("format")
    if stored is not None:
        if stored != content_hash(ckpt):
            problem = "its content does not match the SHA-256 hash stored in it"
            raise DataError(path, f"damaged checkpoint: {problem} (changed after writing)")
    elif fmt not in LEGACY_FORMATS:
        raise DataError(path, f"damaged checkpoint: format {fmt!r} but no {HASH_KEY} hash")
    else:
        warnings.warn(
            f"{path}: checkpoint of format {fmt or 'unnamed'} without a content hash: only its "
            "checksums and finite weights are checked (save_checkpoint adds the hash)",
            stacklevel=3,
        )
    _check_finite(ckpt["model"], path)


def _alternative(path: Path) -> str:
    """What to do instead of loading the damaged ``path``: its sibling training checkpoint
    when that one is intact, else how to replace the file. Nothing is loaded in its place."""
    if path.name not in TRAINING_CKPTS:
        return "; restore the file or export it again (python -m dlc.train.export)"
    other = path.with_name(TRAINING_CKPTS[1 - TRAINING_CKPTS.index(path.name)])
    if not other.is_file():
        return f"; no {other.name} next to it: train again into a fresh out_dir"
    try:
        epoch = load_checkpoint(other, hint=False).get("epoch")
    except DataError:
        return f"; {other.name} next to it is damaged too: train again into a fresh out_dir"
    if path.name == "last.ckpt":
        return (
            f"; the earlier {other} (epoch {epoch}) is intact: copy it to last.ckpt to resume "
            f"from epoch {epoch}, or train into a fresh out_dir"
        )
    return f"; {other} (epoch {epoch}) is intact: use it instead"


def load_checkpoint(path: str | Path, hint: bool = True) -> dict:
    """Load a dlc checkpoint with ``weights_only=True`` after checking that it is intact (see
    the module docstring). A refusal is a :class:`DataError` naming ``path``; with ``hint``
    it says what to use instead (e.g. the intact ``best.ckpt`` next to a damaged
    ``last.ckpt``), which is never loaded in its place."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "checkpoint file does not exist")
    try:
        ckpt = _read(path)
        _verify(ckpt, path)
    except DataError as exc:
        if not hint:
            raise
        raise DataError(path, exc.problem + _alternative(path)) from None
    return ckpt


def check_model_name(ckpt: Mapping, model_name: str | None, path: str | Path) -> None:
    """Refuse a checkpoint stored for another model (a missing name is accepted)."""
    stored = ckpt.get("model_name")
    if model_name is not None and stored is not None and stored != model_name:
        raise DataError(path, f"checkpoint is for model {stored!r}, not {model_name!r}")


def intensity_convention(ckpt: Mapping, path: str | Path) -> str:
    """The intensity convention ``ckpt`` was trained with: its ``intensity`` entry, or
    ``unit`` when it predates the record. Any other is refused: dlc's readers give ``unit``."""
    convention = ckpt.get(INTENSITY_KEY) or INTENSITY_UNIT
    if convention != INTENSITY_UNIT:
        raise DataError(
            path,
            f"trained on intensities of convention {convention!r}, but dlc's readers hand the"
            f" network {INTENSITY_UNIT!r} ones (0-1, dlc.io.intensity): retrain it on them",
        )
    return convention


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
    ``out_path`` (atomically, with its content hash). Returns what was saved."""
    return save_checkpoint(inference_checkpoint(load_checkpoint(ckpt_path), extra), out_path)
