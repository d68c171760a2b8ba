"""The single-scan operating point of a D-Net checkpoint (scripts/calibrate_keyframe_denoiser.py).

D-Net's threshold is calibrated on multi-scan local maps. The loop detector's keyframes are
single scans, sparse beyond 20 m, where at that threshold D-Net removes real far structure
along with the noise (``dlc.eval.removal_by_range``). This chooses the threshold the keyframes
are cleaned at, on validation sequences only: eval_loop_closure with the checkpoint at its map
threshold plus each offset, LC-Net's F1max per sequence, the best mean wins (ties: the smaller
offset). The choice goes into the checkpoint as ``operating_points[name]``, with the record in
``calibration[name]``; eval_loop_closure's ``denoiser_overrides`` selects it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf

from dlc.checkpoint import load_checkpoint, save_checkpoint
from dlc.errors import ConfigError
from dlc.eval.loop_closure import method_label
from dlc.eval.sensor_checks import loop_eval_args, require_sequences, run_script
from dlc.markdown import markdown_table


def candidate_f1max(cfg: DictConfig, checkpoint: Path, threshold: float, out: Path) -> dict:
    """LC-Net F1max per validation sequence on keyframes cleaned by ``cfg.denoiser`` loaded
    from ``checkpoint`` at outlier ``threshold``."""
    dn = str(cfg.denoiser)
    root = Path(to_absolute_path(str(cfg.root)))
    sequences = [str(s) for s in cfg.sequences]
    node = f"++denoiser_overrides.{dn}"
    extra = ["val_sequence=none", f"{node}.checkpoint={checkpoint}",
             f"{node}.threshold={threshold!r}", f"{node}.operating_point=null"]  # fmt: skip
    args = loop_eval_args(cfg, root, sequences, out, denoisers=[dn], extra=extra)
    run_script("eval_loop_closure", args, out / "stdout.log")
    results = json.loads((out / "results.json").read_text())["results"]
    label = method_label(str(cfg.loops[0]), dn)
    return {s: float(results[label][s]["f1_max"]) for s in sequences}


def choose(rows: list[dict]) -> dict:
    """The row with the best ``mean`` F1max; of equal ones, the smallest ``offset``."""
    return max(rows, key=lambda r: (round(r["mean"], 6), -r["offset"]))


def run(cfg: DictConfig) -> dict:
    """Score every offset, pick one, write the checkpoint; prints the table and writes
    ``results.json`` / ``results.md`` under ``cfg.out_dir``."""
    if not cfg.offsets:
        raise ConfigError("offsets=[]: give at least one threshold offset (logits)")
    source = Path(to_absolute_path(str(cfg.checkpoint)))
    ckpt = load_checkpoint(source)  # refuses a missing or damaged file with one line
    if ckpt.get("model_name") != "DenoiseNet" or "threshold" not in ckpt:
        raise ConfigError(f"checkpoint={cfg.checkpoint}: not an exported D-Net (python -m "
                          "dlc.train.export TRAIN_CKPT OUT.pt writes one)")  # fmt: skip
    require_sequences(Path(to_absolute_path(str(cfg.root))), [str(s) for s in cfg.sequences])
    base = float(ckpt["threshold"])
    out_dir = Path(to_absolute_path(str(cfg.out_dir)))
    rows = []
    for offset in (float(o) for o in cfg.offsets):
        f1 = candidate_f1max(cfg, source, base + offset, out_dir / f"offset_{offset:g}")
        rows.append({"offset": offset, "threshold": base + offset, "f1max": f1,
                     "mean": float(np.mean(list(f1.values())))})  # fmt: skip
        print(f"offset {offset:+g}: mean LC-Net F1max {rows[-1]['mean']:.3f}", flush=True)
    best = choose(rows)
    record = {"rule": "best mean LC-Net F1max on validation keyframes", "map_threshold": base,
              "offset": best["offset"], "threshold": best["threshold"],
              "root": str(cfg.root), "sequences": [str(s) for s in cfg.sequences],
              "candidates": rows}  # fmt: skip
    name = str(cfg.name)
    ckpt.pop("sha256", None)  # save_checkpoint hashes the new content
    ckpt["operating_points"] = {**(ckpt.get("operating_points") or {}), name: best["threshold"]}
    ckpt["calibration"] = {**(ckpt.get("calibration") or {}), name: record}
    target = Path(to_absolute_path(str(cfg.output))) if cfg.output else source
    save_checkpoint(ckpt, target)
    seqs = record["sequences"]
    table = markdown_table(
        ["offset", "threshold", *seqs, "mean"],
        [[f"{r['offset']:+g}", f"{r['threshold']:.3f}", *(f"{r['f1max'][s]:.3f}" for s in seqs),
          f"{r['mean']:.3f}" + (" (chosen)" if r is best else "")] for r in rows],
    )  # fmt: skip
    summary = (f"{name} operating point of {source.name}: threshold {best['threshold']:.3f} "
               f"(map threshold {base:.3f} {best['offset']:+g}) -> {target}")  # fmt: skip
    (out_dir / "results.md").write_text(
        f"# Single-scan operating point\n\nLC-Net F1max on {cfg.root} keyframes cleaned by "
        f"{cfg.denoiser} at each threshold.\n\n{table}\n\n{summary}\n"
    )
    (out_dir / "results.json").write_text(json.dumps(
        {**record, "checkpoint": str(source), "output": str(target),
         "config": OmegaConf.to_container(cfg, resolve=True)}, indent=2))  # fmt: skip
    print(table, summary, sep="\n", flush=True)
    return record
