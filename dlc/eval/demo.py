"""``make demo``: the main job on the embedded synthetic default, end to end
(``scripts/demo.py``, ``configs/demo.yaml``).

1. generate ``suite=demo`` (one short sequence per scene) unless it is already there;
2. run the full system (Denoise-Net + LC-Net + GTSAM), its ablations and the baselines
   (KISS-ICP, KISS-SLAM) on it with the shipped checkpoints, and print Tables I-IV
   (``scripts/make_tables.py``; the SLAM runs of the D-Net loss ablations are skipped to keep
   the time budget);
3. evaluate the denoisers, and the loss-ablation checkpoints that are present, on its local
   maps (``scripts/eval_denoise.py``: table, before/after PNGs).

Finished runs are reused, so a second ``make demo`` only prints. Ends with where every
output went.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf
from rich.console import Console

from dlc.config_path import config_dir
from dlc.errors import ConfigError

console = Console()


def step(title: str, args: list[str], repo: Path) -> float:
    """Run ``python args...`` from ``repo`` under a rule titled ``title``; seconds taken."""
    console.rule(title)
    t0 = time.perf_counter()
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, *args], cwd=repo, env=env)
    if proc.returncode != 0:
        raise SystemExit(f"demo step failed: {' '.join(args)} (exit {proc.returncode})")
    return time.perf_counter() - t0


def tables_overrides(cfg: DictConfig, out: Path, seq_list: str) -> list[str]:
    """``scripts/make_tables.py`` arguments: the demo sequences, Table IV's loop evaluation,
    the loss ablations' SLAM rows skipped."""
    table_configs = set(OmegaConf.load(config_dir() / "make_tables.yaml").configs)
    return [
        f"dataset_root={cfg.dataset_root}",
        f"sequences={seq_list}",
        f"runs_dir={(out / 'runs').resolve()}",
        f"out_dir={(out / 'tables').resolve()}",
        f"loop_eval_overrides=['dataset=synthetic','sequences={seq_list}',"
        "'loops=[lcnet,scancontext]','denoisers=[none]']",
        f"skip=[{','.join(k for k in cfg.ablations if k in table_configs)}]",
    ]


def denoise_overrides(cfg: DictConfig, out: Path, seq_list: str, repo: Path) -> list[str]:
    """``scripts/eval_denoise.py`` arguments: every denoiser plus the ablation checkpoints
    that are present."""
    present = {k: v for k, v in cfg.ablations.items() if (repo / v).is_file()}
    variants = ",".join(f"{k}:'{v}'" for k, v in present.items())
    return [
        f"dataset.root={cfg.dataset_root}",
        f"sequences={seq_list}",
        "denoisers=[dnet,sor,ror,dror,none]",
        f"out_dir={(out / 'denoise').resolve()}",
        "progress=false",
        "maps_per_sequence=2",
        f"dnet_variants={{{variants}}}",
    ]


def run(cfg: DictConfig, scripts: Path) -> dict[str, float]:
    """The three steps of the module docstring; ``scripts`` is the checkout's ``scripts/``
    folder (steps run from its parent). Returns seconds per step."""
    from dlc.sim import base_config, generate_suite

    repo = scripts.parent
    t_start = time.perf_counter()
    missing = [c for c in cfg.checkpoints if not (repo / c).is_file()]
    if missing:
        raise ConfigError(f"shipped checkpoints missing: {missing} (see checkpoints/README.md)")
    out = Path(cfg.out_dir)
    sequences = [str(s) for s in cfg.sequences]
    seq_list = "[" + ",".join(sequences) + "]"
    console.rule("1/3 synthetic demo suite")
    t0 = time.perf_counter()
    generate_suite("demo", base_config(), root=cfg.dataset_root, threads=int(cfg.threads))
    times = {"generate": time.perf_counter() - t0}
    times["tables"] = step(
        "2/3 full system, baselines, Tables I-IV",
        [str(scripts / "make_tables.py"), *tables_overrides(cfg, out, seq_list)],
        repo,
    )
    times["denoise"] = step(
        "3/3 denoising evaluation",
        [str(scripts / "eval_denoise.py"), *denoise_overrides(cfg, out, seq_list, repo)],
        repo,
    )
    console.rule("outputs")
    console.print(
        f"data:            {cfg.dataset_root}/sequences/{{{','.join(sequences)}}} "
        "(overview.png, scan_labels.png per sequence)"
    )
    console.print(
        f"runs:            {out / 'runs'}/<sequence>/<config>/ (trajectory.png, "
        "loops.csv, map.ply, metrics.json)"
    )
    console.print(f"tables:          {out / 'tables' / 'tables.md'} (+ cells.json)")
    console.print(f"loop closure:    {out / 'runs' / 'loop_closure'} (table.md, PR curves)")
    console.print(f"denoising:       {out / 'denoise'} (table, before/after PNGs)")
    total = time.perf_counter() - t_start
    console.print(
        "time: "
        + ", ".join(f"{k} {v:.0f} s" for k, v in times.items())
        + f"; total {total / 60:.1f} min"
    )
    return times
