"""``make demo``: the main job on the embedded synthetic default, end to end
(``scripts/demo.py``, ``configs/demo.yaml``).

1. generate the ``suite=demo`` sequences it runs (the clear urban 80 and 98, the same world and
   drive in heavy falling snow) unless they are already there;
2. generate LC-Net's validation sequence (``validation``: ``datasets/synthetic_loop/19``, whose
   F1max thresholds are Table IV's operating points) unless it is already there;
3. evaluate loop closure for Table IV (``scripts/eval_loop_closure.py``): LC-Net and Scan
   Context, each on the raw keyframes and on the real-time D-Net's (``denoiser=dnet``), on
   every demo sequence;
4. run the full system (Denoise-Net + LC-Net + GTSAM), its ablations and the baselines
   (KISS-ICP, KISS-SLAM) on them with the shipped checkpoints, and print Tables I-IV
   (``scripts/make_tables.py``; to keep the time budget the SLAM runs of the D-Net loss
   ablations and of the paper-size D-Net are skipped, and on a sequence of ``skip_on`` the
   configurations it names: their cells say so);
5. evaluate the denoisers, and the loss-ablation checkpoints that are present, on its local
   maps (``scripts/eval_denoise.py``: table, before/after PNGs).

Finished runs and the loop-closure evaluation are reused while their overrides, checkpoint
files, configs, code and sequence files are unchanged (:mod:`dlc.eval.run_reuse`), so a second
``make demo`` only prints. A step that fails, or a table
run that did not finish with ``status: ok``, stops the demo with one line naming the step and
exit status 1. Ends with where every output went.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf
from rich.console import Console

from dlc.config_path import config_dir
from dlc.errors import ConfigError
from dlc.eval.paper_tables import skip_entry
from dlc.eval.run_reuse import kitti_data, record_inputs, run_inputs, same_inputs
from dlc.sim import base_config, generate_sequence, generate_suite, sequence_config

console = Console()


class StepFailed(SystemExit):
    """A demo step failed: ``error: demo step <title> failed: <reason>``, exit status 1."""

    def __init__(self, title: str, reason: str):
        super().__init__(f"error: demo step {title!r} failed: {reason}")


def run_step(title: str, args: list[str], repo: Path) -> float:
    """Run ``python args...`` from ``repo`` under a rule titled ``title``; seconds taken.

    Raises:
        StepFailed: the command exited non-zero (its own error line is printed above).
    """
    console.rule(title)
    t0 = time.perf_counter()
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, *args], cwd=repo, env=env)
    if proc.returncode != 0:
        raise StepFailed(title, f"{' '.join(args)} exited with {proc.returncode}")
    return time.perf_counter() - t0


def ensure_validation_sequence(cfg: DictConfig, threads: int) -> bool:
    """Generate ``cfg.validation`` (root, sequence and the :func:`dlc.sim.sequence_config`
    entry it was made with) unless its folder exists; True when it was generated."""
    val = OmegaConf.to_container(cfg.validation, resolve=True)
    root, name = Path(val.pop("root")), str(val.pop("sequence"))
    if (root / "sequences" / name).is_dir():
        return False
    seq_cfg = sequence_config(base_config(), val)
    generate_sequence(seq_cfg, root, name, threads=threads)
    return True


def loop_eval_overrides(cfg: DictConfig, out: Path, seq_list: str) -> list[str]:
    """``scripts/eval_loop_closure.py`` arguments for Table IV: the demo sequences, thresholds
    from the validation sequence, into ``out/runs/loop_closure``."""
    return [
        "dataset=synthetic",
        f"dataset.root={Path(cfg.dataset_root).resolve()}",
        f"sequences={seq_list}",
        f"synthetic_val_root={Path(cfg.validation.root).resolve()}",
        f"val_sequence='{cfg.validation.sequence}'",
        "loops=[lcnet,scancontext]",
        "denoisers=[none,dnet]",  # the real-time D-Net: Table IV with and without it
        f"out_dir={(out / 'runs' / 'loop_closure').resolve()}",
        "progress=false",
    ]


def loop_eval_inputs(cfg: DictConfig, overrides: list[str], repo: Path) -> dict:
    """What step 3's evaluation depends on (:func:`dlc.eval.run_reuse.run_inputs`): its
    overrides, the checkpoints, configs and code, and the files of the demo sequences and of
    the validation sequence."""
    data = [p for s in cfg.sequences for p in kitti_data(cfg.dataset_root, str(s))]
    data += kitti_data(cfg.validation.root, str(cfg.validation.sequence))
    return run_inputs("eval_loop_closure", overrides, repo, data=data)


def tables_overrides(cfg: DictConfig, out: Path, seq_list: str) -> list[str]:
    """``scripts/make_tables.py`` arguments: the demo sequences, Table IV from step 3's
    evaluation, the skipped SLAM runs (:func:`skipped_configurations`), how many of the runs
    outside Table I go at once (``parallel``)."""
    table_configs = set(OmegaConf.load(config_dir() / "make_tables.yaml").configs)
    return [
        f"dataset_root={cfg.dataset_root}",
        f"sequences={seq_list}",
        f"runs_dir={(out / 'runs').resolve()}",
        f"out_dir={(out / 'tables').resolve()}",
        f"loop_eval_dir={(out / 'runs' / 'loop_closure').resolve()}",
        f"skip=[{','.join(skipped_configurations(cfg, table_configs))}]",
        f"parallel={int(cfg.parallel)}",
    ]


def skipped_configurations(cfg: DictConfig, table_configs: set[str]) -> list[str]:
    """make_tables' ``skip`` entries of the demo: the loss ablations' and ``slow_runs``' SLAM
    runs, and ``NAME@SEQUENCE`` for the configurations ``skip_on`` names on a demo sequence."""
    skip = [k for k in [*cfg.ablations, *cfg.slow_runs] if k in table_configs]
    sequences = {str(s) for s in cfg.sequences}
    for sequence, names in (cfg.get("skip_on") or {}).items():
        if str(sequence) in sequences:
            skip += [f"{k}@{sequence}" for k in names if k in table_configs]
    return skip


def unfinished_runs(cfg: DictConfig, out: Path, sequences: list[str]) -> list[str]:
    """``<config> on <sequence>`` for every run Tables I-III need, not skipped, whose folder
    does not hold a finished run (``metrics.json`` with ``status: ok``)."""
    tables = OmegaConf.load(config_dir() / "make_tables.yaml")
    skipped = skipped_configurations(cfg, set(tables.configs))
    needed = sorted({n for t in ("I", "II", "III") for n in tables.tables[t].values()})
    return [
        f"{name} on {s} (see {out / 'runs' / s / name / 'stdout.log'})"
        for s in sequences
        for name in needed
        if not skip_entry(skipped, s, name) and not run_ok(out / "runs" / s / name)
    ]


def loop_eval_done(path: Path, sequences: list[str]) -> bool:
    """Whether the loop-closure evaluation in ``path`` finished (``table.md``) and covered
    every one of ``sequences`` (its ``results.json``), so step 3 can reuse it."""
    results = path / "results.json"
    if not ((path / "table.md").is_file() and results.is_file()):
        return False
    return set(sequences) <= {str(s) for s in json.loads(results.read_text()).get("sequences", [])}


def run_ok(path: Path) -> bool:
    """Whether the run folder ``path`` has a ``metrics.json`` with ``status: ok``."""
    metrics = path / "metrics.json"
    return metrics.is_file() and json.loads(metrics.read_text()).get("status") == "ok"


def denoise_overrides(cfg: DictConfig, out: Path, seq_list: str, repo: Path) -> list[str]:
    """``scripts/eval_denoise.py`` arguments: every denoiser plus the ablation checkpoints
    that are present."""
    present = {k: v for k, v in cfg.ablations.items() if (repo / v).is_file()}
    variants = ",".join(f"{k}:'{v}'" for k, v in present.items())
    return [
        f"dataset.root={cfg.dataset_root}",
        f"sequences={seq_list}",
        "denoisers=[dnet,dnet_full,sor,ror,dror,none]",
        f"out_dir={(out / 'denoise').resolve()}",
        "progress=false",
        "maps_per_sequence=2",
        f"dnet_variants={{{variants}}}",
    ]


def generate_data(cfg: DictConfig) -> dict[str, float]:
    """Steps 1 and 2: the demo sequences and the validation sequence; seconds per step."""
    console.rule("1/5 synthetic demo sequences")
    t0 = time.perf_counter()
    generate_suite("demo", base_config(), root=cfg.dataset_root, threads=int(cfg.threads),
                   only=[str(s) for s in cfg.sequences])  # fmt: skip
    times = {"generate": time.perf_counter() - t0}
    console.rule("2/5 LC-Net validation sequence (Table IV thresholds)")
    t0 = time.perf_counter()
    made = ensure_validation_sequence(cfg, int(cfg.threads))
    where = Path(cfg.validation.root) / "sequences" / str(cfg.validation.sequence)
    console.print(f"{'generated' if made else 'found'} {where}")
    times["validation"] = time.perf_counter() - t0
    return times


def run(cfg: DictConfig, scripts: Path) -> dict[str, float]:
    """The steps of the module docstring; ``scripts`` is the checkout's ``scripts/`` folder
    (steps run from its parent). Returns seconds per step.

    Raises:
        ConfigError: a shipped checkpoint is missing.
        StepFailed: a step failed, or a run Tables I-III need did not finish.
    """
    repo = scripts.parent
    t_start = time.perf_counter()
    missing = [c for c in cfg.checkpoints if not (repo / c).is_file()]
    if missing:
        raise ConfigError(f"shipped checkpoints missing: {missing} (see checkpoints/README.md)")
    out = Path(cfg.out_dir)
    sequences = [str(s) for s in cfg.sequences]
    seq_list = "[" + ",".join(sequences) + "]"
    times = generate_data(cfg)
    title = "3/5 loop-closure evaluation (Table IV)"
    loop_dir = out / "runs" / "loop_closure"
    overrides = loop_eval_overrides(cfg, out, seq_list)
    inputs = loop_eval_inputs(cfg, overrides, repo)
    if loop_eval_done(loop_dir, sequences) and same_inputs(loop_dir, inputs):
        console.rule(title)
        console.print(f"found {loop_dir / 'table.md'} (same inputs)")
    else:
        script = str(scripts / "eval_loop_closure.py")
        times["loop"] = run_step(title, [script, *overrides], repo)
        record_inputs(loop_dir, inputs)
    title = "4/5 full system, baselines, Tables I-IV"
    script = str(scripts / "make_tables.py")
    times["tables"] = run_step(title, [script, *tables_overrides(cfg, out, seq_list)], repo)
    unfinished = unfinished_runs(cfg, out, sequences)
    if unfinished:
        raise StepFailed(title, f"runs without status ok: {'; '.join(unfinished)}")
    script = str(scripts / "eval_denoise.py")
    times["denoise"] = run_step(
        "5/5 denoising evaluation", [script, *denoise_overrides(cfg, out, seq_list, repo)], repo
    )
    print_outputs(cfg, out, sequences)
    total = time.perf_counter() - t_start
    console.print(
        "time: "
        + ", ".join(f"{k} {v:.0f} s" for k, v in times.items())
        + f"; total {total / 60:.1f} min"
    )
    return times


def print_outputs(cfg: DictConfig, out: Path, sequences: list[str]) -> None:
    """Where every output of the demo went."""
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
