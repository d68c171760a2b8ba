"""Inference checkpoints from training ones: ``python -m dlc.train.export TRAIN_CKPT OUT.pt``.

D-Net (``model_name: DenoiseNet``) also gets its outlier threshold calibrated on the run's
validation data (:func:`export_dnet`: max F1 on the validation patches, or for a distilled
run the teacher's removal share on the validation maps; per data source too, where the run
pooled several: ``operating_points``); any other network is exported as is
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


def run_data(config: Mapping):
    """The ``data`` node of a ``train.py denoise`` run's resolved ``config``, instantiated."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    return instantiate(OmegaConf.create(dict(config)).data, _convert_="all")


def calibration_patches(config: Mapping, maps: list, per_map: int = 8) -> DenoisePatches:
    """Patches of ``maps`` (a run's validation maps) for a ``train.py denoise`` run (its
    resolved ``config``) with uniformly random centres: the class balance of whole local maps,
    not the noise-enriched one of training."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    data = run_data(config)
    mcfg = instantiate(OmegaConf.create(dict(config)).model, _convert_="all")
    pcfg = patch_config(data.patch)
    pcfg.noise_centre_prob = 0.0
    return DenoisePatches(maps, mcfg, pcfg, per_map, data.cache_dir, seed=CALIBRATION_SEED,
                          fixed=True)  # fmt: skip


def calibrate_to_teacher(model: DenoiseNet, config: Mapping,
                         groups: Mapping[str, list]) -> dict[str, dict]:  # fmt: skip
    """Per group ``name -> maps`` (whole validation maps, as the pipeline runs it): the
    threshold at which a distilled D-Net removes the same fraction of those maps as its
    teacher (``config.data.teacher``) at the teacher's own threshold (its operating point of
    that name where it has one). Chosen on validation over max-F1: the student then keeps the
    teacher's operating point, and with it its distance of the kept points to the surfaces.
    Both networks run once per map, whatever the groups it is in. Returns per group
    ``{"rule", "threshold", "removed", "teacher_removed", "f1", "maps"}``."""
    import numpy as np

    from dlc.data.denoise_dataset import LocalMapCache
    from dlc.denoise.dnet import DNetDenoiser
    from dlc.io.labels import is_noise

    data = run_data(config)
    cache = LocalMapCache(data.cache_dir)
    teacher = DNetDenoiser(data.teacher, runtime="torch", chunk=4096)
    student = DNetDenoiser(model=model, runtime="torch", chunk=4096)
    scored = {}  # map key -> (student logits, teacher logits, noise mask)
    out = {}
    for name, maps in groups.items():
        for key, build_fn in maps:
            if key not in scored:
                local_map = cache.get(key, build_fn)[0]
                pts = local_map.points
                s_logit = student.network(pts, model.sample_neighbors(pts[:, :3], 0))["logit"]
                scored[key] = (s_logit, teacher(pts).score, is_noise(local_map.labels))
        rows = [scored[key] for key, _ in maps]
        logits, t_logits, noise = (np.concatenate([r[i] for r in rows]) for i in range(3))
        share = float(np.mean(t_logits > teacher.operating_points.get(name, teacher.threshold)))
        threshold = float(np.quantile(logits, 1.0 - share))
        removed = logits > threshold
        f1 = 2 * float((removed & noise).sum()) / max(float(removed.sum() + noise.sum()), 1.0)
        out[name] = {"rule": "teacher_removal", "threshold": threshold,
                     "removed": float(removed.mean()), "teacher_removed": share, "f1": f1,
                     "maps": len(maps)}  # fmt: skip
    return out


def calibrate_operating_points(model: DenoiseNet, config: Mapping, split: str = "val",
                               per_map: int = 8) -> dict:  # fmt: skip
    """Operating points of a trained D-Net on its run's ``split`` maps: the calibration (rule,
    threshold, scores) on all of them (``"all"``), and on each data source's own maps where
    the run pooled several (named by their roots: ``synthetic_pipeline``, ...). The rule is
    max F1 on :func:`calibration_patches`, or for a distilled run (``data.teacher``) the
    teacher's removal share (:func:`calibrate_to_teacher`)."""
    by_source = run_data(config).maps_by_source(split)
    groups = {"all": [m for maps in by_source.values() for m in maps]}
    if len(by_source) > 1:
        groups.update({name: maps for name, maps in by_source.items() if maps})
    if (config.get("data") or {}).get("teacher"):
        return calibrate_to_teacher(model, config, groups)
    out = {}
    for name, maps in groups.items():
        ds = calibration_patches(config, maps, per_map)
        out[name] = {**calibrate_threshold(model, ds), "samples": len(ds)}
    return out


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
    ``calibrate`` the outlier ``threshold`` is set on all of the run's ``calibration_split``
    maps (validation by default; never test data) by :func:`calibrate_operating_points`; a
    run that pooled several sources also gets ``operating_points`` (source name ->
    threshold, ``all`` included), each chosen on that source's maps alone
    (``denoiser.operating_point``).
    Returns what was saved."""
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
    elif calibrate and ckpt.get("config"):
        points = calibrate_operating_points(model.eval(), ckpt["config"], calibration_split,
                                            per_map)  # fmt: skip
        small["calibration"] = {**points["all"], "split": calibration_split}
        small["threshold"] = points["all"]["threshold"]
        if len(points) > 1:
            small["operating_points"] = {name: cal["threshold"] for name, cal in points.items()}
            small["calibration"]["sources"] = points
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
