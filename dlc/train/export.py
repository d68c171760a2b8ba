"""Inference checkpoints from training ones: ``python -m dlc.train.export TRAIN_CKPT OUT.pt``.

D-Net (``model_name: DenoiseNet``) also gets its outlier threshold calibrated on the run's
validation data (:func:`export_dnet`: max F1 on the validation patches, or for a distilled
run the teacher's removal share on the validation maps); any other network is exported as is
(:func:`dlc.checkpoint.export_weights`).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path

import torch

from dlc.checkpoint import (
    INTENSITY_KEY,
    INTENSITY_UNIT,
    apply_state_dict,
    export_weights,
    inference_checkpoint,
    load_checkpoint,
    save_checkpoint,
)
from dlc.cli import fail, reported
from dlc.data.denoise_dataset import DenoisePatches, patch_config
from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig
from dlc.pr import max_f1_threshold
from dlc.train.denoise_task import DenoiseTask

#: calibration patches are drawn with this seed (not the training or validation one)
CALIBRATION_SEED = 54321


def calibrate_threshold(model: DenoiseNet, dataset, max_samples: int | None = None) -> dict:
    """Outlier-logit threshold with the best F1 on ``dataset`` (denoising patches, e.g. the
    validation split). Returns ``{"threshold", "f1", "precision", "recall"}``."""
    from torch.utils.data import default_collate

    task = DenoiseTask(model, None).eval()
    logits, labels = [], []
    n = len(dataset) if max_samples is None else min(max_samples, len(dataset))
    with torch.no_grad():
        for i in range(n):
            out, b = task.run(default_collate([dataset[i]]))
            logits.append(out["logit"].flatten())
            labels.append(b["noise"].flatten() > 0.5)
    return max_f1_threshold(torch.cat(logits).numpy(), torch.cat(labels).numpy())


def calibration_patches(config: Mapping, per_map: int = 8, split: str = "val") -> DenoisePatches:
    """Patches of the ``split`` maps of a ``train.py denoise`` run (its resolved ``config``)
    with uniformly random centres: the class balance of whole local maps, not the
    noise-enriched one of training."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    cfg = OmegaConf.create(dict(config))
    data = instantiate(cfg.data, _convert_="all")
    mcfg = instantiate(cfg.model, _convert_="all")
    pcfg = patch_config(data.patch)
    pcfg.noise_centre_prob = 0.0
    return DenoisePatches(data.maps(split), mcfg, pcfg, per_map, data.cache_dir,
                          seed=CALIBRATION_SEED, fixed=True)  # fmt: skip


def calibrate_to_teacher(model: DenoiseNet, config: Mapping, split: str = "val") -> dict:
    """Threshold at which a distilled D-Net removes the same fraction of the ``split`` local
    maps (whole maps, as the pipeline runs it) as its teacher (``config.data.teacher``) at the
    teacher's own threshold. Chosen on validation over max-F1: the student then keeps the
    teacher's operating point, and with it its distance of the kept points to the surfaces.
    Returns ``{"rule", "threshold", "removed", "teacher_removed", "f1", "maps"}``."""
    import numpy as np
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from dlc.data.denoise_dataset import LocalMapCache
    from dlc.denoise.dnet import DNetDenoiser
    from dlc.io.labels import is_noise

    data = instantiate(OmegaConf.create(dict(config)).data, _convert_="all")
    cache = LocalMapCache(data.cache_dir)
    teacher = DNetDenoiser(data.teacher, runtime="torch", chunk=4096)
    student = DNetDenoiser(model=model, runtime="torch", chunk=4096)
    logits, removed_by_teacher, noise = [], [], []
    maps = data.maps(split)
    for key, build_fn in maps:
        local_map = cache.get(key, build_fn)[0]
        pts = local_map.points
        logits.append(student.network(pts, model.sample_neighbors(pts[:, :3], 0))["logit"])
        removed_by_teacher.append(~teacher(pts).kept)
        noise.append(is_noise(local_map.labels))
    logits, removed_t, noise = map(np.concatenate, (logits, removed_by_teacher, noise))
    share = float(removed_t.mean())
    threshold = float(np.quantile(logits, 1.0 - share))
    removed = logits > threshold
    f1 = 2 * float((removed & noise).sum()) / max(float(removed.sum() + noise.sum()), 1.0)
    return {"rule": "teacher_removal", "threshold": threshold, "removed": float(removed.mean()),
            "teacher_removed": share, "f1": f1, "maps": len(maps)}  # fmt: skip


def export_dnet(
    train_ckpt: str | Path,
    out_path: str | Path,
    extra: dict | None = None,
    calibrate: bool = True,
    calibration_split: str = "val",
    per_map: int = 8,
) -> dict:
    """Write a small inference checkpoint (fp32 weights of the network only, its config, the
    run's config and metrics, a content hash, the intensity convention it was trained with:
    ``unit``, as the readers give it; ``model_config.intensity_feature`` says whether the
    network reads intensity at all) from a ``train.py denoise`` checkpoint. With
    ``calibrate`` the outlier threshold is set to the max-F1 one on
    :func:`calibration_patches` of the run's ``calibration_split`` maps (validation by
    default; never test data), or, for a distilled run (``data.teacher``), to the teacher's
    removal share on those maps (:func:`calibrate_to_teacher`). Returns what was saved."""
    ckpt = load_checkpoint(train_ckpt)
    small = inference_checkpoint(
        {**ckpt, "model_name": "DenoiseNet"}, {INTENSITY_KEY: INTENSITY_UNIT, **(extra or {})}
    )
    model = DenoiseNet(DenoiseNetConfig.from_any(ckpt["model_config"]))
    apply_state_dict(model, small["model"], train_ckpt)
    loss_cfg = (ckpt.get("config") or {}).get("loss")
    if loss_cfg is not None and loss_cfg["weights"]["outlier"] == 0.0:
        # trained without the outlier term (loss=no_outlier, the paper's D-Net): its logit
        # means nothing, so nothing is removed and points are only moved
        small["threshold"] = float("inf")
        small["calibration"] = {"threshold": float("inf"), "reason": "outlier loss weight 0"}
    elif calibrate and ckpt.get("config") and (ckpt["config"].get("data") or {}).get("teacher"):
        cal = calibrate_to_teacher(model.eval(), ckpt["config"], calibration_split)
        small["calibration"] = {**cal, "split": calibration_split}
        small["threshold"] = cal["threshold"]
    elif calibrate and ckpt.get("config"):
        ds = calibration_patches(ckpt["config"], per_map, calibration_split)
        small["calibration"] = {**calibrate_threshold(model.eval(), ds), "split": calibration_split,
                                "samples": len(ds)}  # fmt: skip
        small["threshold"] = small["calibration"]["threshold"]
    return save_checkpoint(small, out_path)


def main(argv: list[str]) -> None:
    """``TRAIN_CKPT OUT.pt [--no-calibrate]``; a damaged or wrong input is one ``error:`` line
    (exit status 2) and ``OUT.pt`` is not written."""
    args = [a for a in argv if not a.startswith("--")]
    if len(args) != 2:
        fail("usage: python -m dlc.train.export TRAIN_CKPT OUT.pt [--no-calibrate]")
    src, dst = args
    with reported():
        if load_checkpoint(src).get("model_name") == "DenoiseNet":
            saved = export_dnet(src, dst, calibrate="--no-calibrate" not in argv)
        else:
            saved = export_weights(src, dst)
    size = Path(dst).stat().st_size / 1e6
    print(f"wrote {dst} ({size:.2f} MB, {saved['model_name']}, epoch {saved['epoch']}, "
          f"calibration {saved.get('calibration')})")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
