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
        threshold: outlier-logit threshold; None: the checkpoint's calibrated ``threshold``
            (max F1 on the validation patches, see :func:`export_dnet`), else 0.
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
            if ckpt.get("model_name") not in (None, "DenoiseNet"):
                raise DataError(checkpoint, f"checkpoint is for model {ckpt.get('model_name')!r}, "
                                            "not 'DenoiseNet'")  # fmt: skip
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
            state = ckpt["model"]
            if any(k.startswith("model.") for k in state):  # a training checkpoint of the task
                ckpt = {
                    **ckpt,
                    "model": {k[6:]: v for k, v in state.items() if k.startswith("model.")},
                }
            apply_state_dict(model, ckpt["model"], checkpoint)
        if backend is not None:  # neighbour search at inference (same distribution of draws)
            from dlc.geometry.neighbors import default_backend

            model.cfg.backend = default_backend() if backend == "auto" else backend
        self.model = model.to(device).eval()
        self.threshold = stored_threshold if threshold is None else float(threshold)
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


def calibrate_threshold(model: DenoiseNet, dataset, max_samples: int | None = None) -> dict:
    """Outlier-logit threshold with the best F1 on ``dataset`` (denoising patches, e.g. the
    validation split). Returns ``{"threshold", "f1", "precision", "recall"}``."""
    from torch.utils.data import default_collate

    from dlc.train.denoise_task import DenoiseTask

    task = DenoiseTask(model, None).eval()
    logits, labels = [], []
    n = len(dataset) if max_samples is None else min(max_samples, len(dataset))
    with torch.no_grad():
        for i in range(n):
            out, b = task.run(default_collate([dataset[i]]))
            logits.append(out["logit"].flatten())
            labels.append(b["noise"].flatten() > 0.5)
    lg, lb = torch.cat(logits).numpy(), torch.cat(labels).numpy()
    order = np.argsort(-lg)
    tp = np.cumsum(lb[order])
    fp = np.cumsum(~lb[order])
    prec = tp / np.maximum(tp + fp, 1)
    rec = tp / max(lb.sum(), 1)
    f1 = 2 * prec * rec / np.maximum(prec + rec, 1e-12)
    best = int(np.argmax(f1))
    thr = float(0.5 * (lg[order][best] + lg[order][min(best + 1, len(lg) - 1)]))
    return {"threshold": thr, "f1": float(f1[best]), "precision": float(prec[best]),
            "recall": float(rec[best])}  # fmt: skip


def export_dnet(
    train_ckpt: str | Path,
    out_path: str | Path,
    extra: dict | None = None,
    calibrate: bool = True,
    calibration_split: str = "val",
    per_map: int = 8,
) -> dict:
    """Write a small inference checkpoint (fp32 weights of the network only, its config, the
    run's config and metrics) from a ``train.py denoise`` checkpoint. With ``calibrate`` the
    outlier threshold is set to the max-F1 one on patches (uniformly random centres, so the
    class balance of whole maps) of the run's ``calibration_split`` maps (validation by
    default; never test data). Returns what was saved."""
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
    weights = ((ckpt.get("config") or {}).get("loss") or {}).get("weights") or {}
    if weights.get("outlier", 1.0) == 0.0:
        # trained without the outlier term (loss=no_outlier, the paper's D-Net): its logit
        # means nothing, so nothing is removed and points are only moved
        small["threshold"] = float("inf")
        small["calibration"] = {"threshold": float("inf"), "reason": "outlier loss weight 0"}
    elif calibrate and ckpt.get("config"):
        ds = _val_set(ckpt["config"], per_map, calibration_split)
        small["calibration"] = {**calibrate_threshold(model.eval(), ds), "split": calibration_split,
                                "samples": len(ds)}  # fmt: skip
        small["threshold"] = small["calibration"]["threshold"]
    atomic_save(small, out_path)
    return small


def _val_set(config: dict, per_map: int = 8, split: str = "val"):
    from omegaconf import OmegaConf

    from dlc.data.denoise_dataset import DenoisePatches, patch_config
    from dlc.train.denoise_task import _maps

    cfg = OmegaConf.create(config)
    d = cfg.data
    mcfg = DenoiseNetConfig.from_any(OmegaConf.to_container(cfg.model, resolve=True))
    pcfg = patch_config(OmegaConf.to_container(d.patch, resolve=True))
    # uniformly random patch centres: the class balance of whole local maps, not the
    # noise-enriched one of training
    pcfg.noise_centre_prob = 0.0
    return DenoisePatches(_maps(d, split), mcfg, pcfg, per_map, d.cache_dir, seed=54321,
                          fixed=True)  # fmt: skip


if __name__ == "__main__":  # python -m dlc.denoise.dnet TRAIN_CKPT OUT.pt [--no-calibrate]
    import sys

    saved = export_dnet(sys.argv[1], sys.argv[2], calibrate="--no-calibrate" not in sys.argv)
    size = Path(sys.argv[2]).stat().st_size / 1e6
    print(f"wrote {sys.argv[2]} ({size:.2f} MB, epoch {saved['epoch']}, "
          f"calibration {saved.get('calibration')})")  # fmt: skip
