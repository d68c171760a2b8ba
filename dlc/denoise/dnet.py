"""D-Net inference wrapper behind the :class:`~dlc.denoise.base.Denoiser` interface."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from dlc.denoise.base import Denoiser
from dlc.errors import DataError
from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig
from dlc.train.trainer import apply_state_dict, load_checkpoint


class DNetDenoiser(Denoiser):
    """Runs :class:`DenoiseNet` on a cloud: points with ``logit > threshold`` are removed,
    the rest are moved by the predicted displacement (``move=False`` keeps them in place).

    Args:
        checkpoint: a training (``last/best.ckpt``) or exported (``denoise_net.pt``) checkpoint.
        model: an already built model instead of a checkpoint.
        threshold: outlier-logit threshold.
        chunk: query points per forward chunk.
        precision: ``fp32`` or ``bf16`` (autocast).
        seed: neighbour-sampling seed (inference is deterministic for a given seed).
        threads: torch CPU threads (None: leave as is).
    """

    name = "dnet"

    def __init__(self, checkpoint: str | Path | None = None, model: DenoiseNet | None = None,
                 threshold: float = 0.0, move: bool = True, chunk: int = 1024,
                 precision: str = "fp32", seed: int = 0, threads: int | None = None,
                 device: str = "cpu"):  # fmt: skip
        if model is None:
            if checkpoint is None:
                raise ValueError("DNetDenoiser needs a checkpoint or a model")
            ckpt = load_checkpoint(checkpoint)
            if ckpt.get("model_name") not in (None, "DenoiseNet"):
                raise DataError(checkpoint, f"checkpoint is for model {ckpt.get('model_name')!r}, "
                                            "not 'DenoiseNet'")  # fmt: skip
            cfg = ckpt.get("model_config")
            if cfg is None:
                raise DataError(checkpoint, "checkpoint has no model_config")
            try:
                model = DenoiseNet(DenoiseNetConfig.from_any(cfg))
            except TypeError as exc:
                raise DataError(
                    checkpoint, f"model_config does not fit DenoiseNet ({exc})"
                ) from exc
            state = ckpt["model"]
            if any(k.startswith("model.") for k in state):  # a training checkpoint of the task
                ckpt = {
                    **ckpt,
                    "model": {k[6:]: v for k, v in state.items() if k.startswith("model.")},
                }
            apply_state_dict(model, ckpt["model"], checkpoint)
        self.model = model.to(device).eval()
        self.threshold, self.move, self.chunk = float(threshold), bool(move), int(chunk)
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


def export_dnet(train_ckpt: str | Path, out_path: str | Path, extra: dict | None = None) -> dict:
    """Write a small inference checkpoint (fp32 weights of the network only, its config, the
    run's config and metrics) from a ``train.py denoise`` checkpoint. Returns what was saved."""
    from dlc.train.trainer import atomic_save, plain

    ckpt = load_checkpoint(train_ckpt)
    state = {k[6:]: v.float() for k, v in ckpt["model"].items() if k.startswith("model.")}
    if not state:
        state = {k: v.float() for k, v in ckpt["model"].items()}
    model = DenoiseNet(DenoiseNetConfig.from_any(ckpt["model_config"]))
    apply_state_dict(model, state, train_ckpt)
    small = {
        "format": "dlc-ckpt-1",
        "model_name": "DenoiseNet",
        "model_config": ckpt["model_config"],
        "model": state,
        "epoch": ckpt.get("epoch"),
        "metrics": ckpt.get("metrics", {}),
        "config": ckpt.get("config"),
        **plain(extra or {}),
    }
    atomic_save(small, out_path)
    return small


if __name__ == "__main__":  # python -m dlc.denoise.dnet TRAIN_CKPT OUT.pt
    import sys

    saved = export_dnet(sys.argv[1], sys.argv[2])
    size = Path(sys.argv[2]).stat().st_size / 1e6
    print(f"wrote {sys.argv[2]} ({size:.2f} MB, epoch {saved['epoch']})")
