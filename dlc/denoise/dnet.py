"""D-Net inference wrapper behind the :class:`~dlc.denoise.base.Denoiser` interface."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from dlc.checkpoint import check_model_name, load_checkpoint, load_network_weights
from dlc.denoise.base import Denoiser
from dlc.errors import ConfigError, DataError
from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig


class DNetDenoiser(Denoiser):
    """Runs :class:`DenoiseNet` on a cloud: points with ``logit > threshold`` are removed,
    the rest are moved by the predicted displacement (``move=False`` keeps them in place).

    Args:
        checkpoint: a training (``last/best.ckpt``) or exported (``denoise_net.pt``) checkpoint,
            loaded and checked here, when the denoiser is built (content hash, finite weights
            and threshold: :func:`dlc.checkpoint.load_checkpoint`).
        model: an already built model instead of a checkpoint.
        threshold: outlier-logit threshold; None: the checkpoint's calibrated ``threshold``
            (max F1 on the validation patches, see :func:`dlc.train.export.export_dnet`), else 0.
        chunk: query points per forward chunk.
        precision: ``fp32`` or ``bf16`` (autocast).
        seed: neighbour-sampling seed (inference is deterministic for a given seed).
        threads: torch CPU threads (None: leave as is).
    """

    name = "dnet"

    def __init__(self, checkpoint: str | Path | None = None, model: DenoiseNet | None = None,
                 threshold: float | None = None, move: bool = True, chunk: int = 1024,
                 precision: str = "fp32", seed: int = 0, threads: int | None = None,
                 device: str = "cpu", backend: str | None = None):  # fmt: skip
        stored_threshold = 0.0
        if model is None:
            if checkpoint is None:
                raise ValueError("DNetDenoiser needs a checkpoint or a model")
            ckpt = load_checkpoint(checkpoint)
            check_model_name(ckpt, "DenoiseNet", checkpoint)
            stored_threshold = float(ckpt.get("threshold", 0.0))
            cfg = ckpt.get("model_config")
            if cfg is None:
                raise DataError(checkpoint, "checkpoint has no model_config")
            try:
                model = DenoiseNet(DenoiseNetConfig.from_any(cfg))
            except TypeError as exc:
                raise DataError(
                    checkpoint, f"model_config does not fit DenoiseNet ({exc})"
                ) from exc
            load_network_weights(model, ckpt, checkpoint)
        if backend is not None:  # neighbour search at inference (same distribution of draws)
            from dlc.geometry.neighbors import default_backend

            model.cfg.backend = default_backend() if backend == "auto" else backend
        self.model = model.to(device).eval()
        self.threshold = stored_threshold if threshold is None else float(threshold)
        if np.isnan(self.threshold):  # every logit <= NaN is False: every point removed
            if threshold is not None:
                raise ConfigError("denoiser.threshold=nan: give a number, or null (calibrated)")
            raise DataError(checkpoint, "stored threshold is NaN: set denoiser.threshold")
        self.move, self.chunk = bool(move), int(chunk)
        if precision not in ("fp32", "bf16"):
            raise ValueError(f"precision must be fp32|bf16, got {precision!r}")
        self.dtype = torch.bfloat16 if precision == "bf16" else torch.float32
        self.seed = seed
        if threads:
            torch.set_num_threads(int(threads))

    def filter(self, points):
        n = len(points)
        if n == 0:
            return np.zeros(0, dtype=bool), None, None
        out = self.model.predict(points, chunk=self.chunk, seed=self.seed, dtype=self.dtype)
        keep = out["logit"] <= self.threshold
        moved = out["points"] if self.move else None
        return keep, moved, out["logit"]
