"""The paper's Tables I-IV on the synthetic suite, from runs it starts or finds
(``scripts/make_tables.py``, ``configs/make_tables.yaml``).

Each configuration runs once per sequence into ``runs_dir/<sequence>/<config>/``
(``scripts/run_slam.py`` or ``scripts/run_baseline.py``, as subprocesses from the checkout);
Table IV comes from ``scripts/eval_loop_closure.py``. :func:`make_tables` writes ``tables.md``
(or ``tables.tex``) and ``cells.json`` (every cell -> the run directory it came from).
Table III adds the quality of each run's ``map.ply`` against the simulator's ``mesh.ply``
(:mod:`dlc.eval.map_quality`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from omegaconf import DictConfig
from rich.console import Console

from dlc.errors import ConfigError
from dlc.eval.map_quality import NOISE_DISTANCE_M, map_quality
from dlc.eval.odometry import errors_by_length, kitti_segment_errors
from dlc.eval.run_reuse import kitti_data, record_inputs, run_inputs, same_inputs
from dlc.eval.script_config import sequence_name
from dlc.eval.slam_loops import loop_closure_counts
from dlc.eval.tables import Table, fmt_number
from dlc.io import KittiSequence
from dlc.io.kitti import read_poses

console = Console()
#: ``configs.<name>.script`` -> the script that runs it
RUN_SCRIPTS = {"run_slam": "run_slam.py", "run_baseline": "run_baseline.py"}
#: Table III's columns per sequence: localisation error, then map quality
TABLE_III_COLUMNS = ("ATE [cm]", "t_err [%]", "map noise [%]", "map-mesh [cm]")


def finished(path: Path, frames: int) -> bool:
    """Whether ``path`` holds a finished run to reuse: its ``metrics.json`` says ``status: ok``
    and ``poses_kitti.txt`` has one pose per frame of the sequence (``frames``)."""
    metrics, poses = path / "metrics.json", path / "poses_kitti.txt"
    if not (metrics.is_file() and poses.is_file()):
        return False
    try:
        status = json.loads(metrics.read_text()).get("status")
    except json.JSONDecodeError:
        return False
    with open(poses) as f:
        return status == "ok" and sum(1 for line in f if line.strip()) == frames


def run_configuration(
    cfg: DictConfig, scripts: Path, sequence: str, name: str
) -> tuple[Path, str | None]:
    """Run configuration ``name`` on ``sequence`` unless a finished run of the same inputs is
    there (:mod:`dlc.eval.run_reuse`); returns (dir, problem)."""
    repo = scripts.parent
    spec = cfg.configs[name]
    out = Path(cfg.runs_dir) / sequence / name
    args = run_arguments(cfg, sequence, spec, out, timed=name in timed_configurations(cfg))
    inputs = run_inputs(spec.script, args, repo, weights=spec.script == "run_slam",
                        data=kitti_data(cfg.dataset_root, sequence_name(sequence)))  # fmt: skip
    done = finished(out, len(KittiSequence(cfg.dataset_root, sequence)))
    if cfg.run == "none":
        return out, None if done else "not run (run=none)"
    if done and cfg.run == "missing" and same_inputs(out, inputs):
        return out, None
    if entry := skip_entry(cfg.skip or [], sequence, name):
        return out, f"skipped (skip={entry}); run scripts/make_tables.py without it"
    required = spec.get("requires")  # optional per configuration
    if required and not (repo / required).is_file() and not Path(required).is_file():
        return out, f"needs {required}"
    script = RUN_SCRIPTS.get(spec.script)
    if script is None:
        raise ConfigError(f"configs.{name}.script={spec.script!r}: use run_slam or run_baseline")
    args = [sys.executable, str(scripts / script), *args]
    console.print(f"[bold]run[/] {name} on {sequence} -> {out}")
    t0 = time.perf_counter()
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(args, cwd=repo, env=env, capture_output=True, text=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "stdout.log").write_text(proc.stdout + proc.stderr)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["?"]
        return out, f"failed ({tail[0][:120]}); see {out / 'stdout.log'}"
    record_inputs(out, inputs)
    console.print(f"    done in {time.perf_counter() - t0:.0f} s")
    return out, None


def timed_configurations(cfg: DictConfig) -> set[str]:
    """The configurations of Table I, whose ms/frame is reported: they run alone and register
    every scan."""
    return set(cfg.tables.I.values())


def run_arguments(
    cfg: DictConfig, sequence: str, spec: DictConfig, out: Path, timed: bool = True
) -> list[str]:
    """The overrides configuration ``spec`` runs ``sequence`` with into ``out``; ``timed``: its
    ms/frame is reported (Table I), so with ``replay_odometry`` it registers every scan and
    saves the odometry, which the untimed runs of the sequence replay."""
    args = [
        "dataset=synthetic",
        f"dataset.root={Path(cfg.dataset_root).resolve()}",
        f"dataset.sequence='{sequence}'",
        f"out_dir={out.resolve()}",
        "overwrite=true",  # the folder holds no run to reuse: replace what an earlier one left
        *spec.overrides,
        *cfg.common_overrides,
    ]
    if spec.script == "run_slam":
        args.append(f"sensor={cfg.sensor}")
        if cfg.get("replay_odometry"):
            args.append(f"odometry.replay={'record' if timed else 'true'}")
    return [str(a) for a in args]


def skip_entry(skip: Iterable[str], sequence: str, name: str) -> str | None:
    """The entry of ``skip`` that keeps configuration ``name`` from running on ``sequence``:
    ``name`` (every sequence) or ``name@sequence`` (that one only); None when none does."""
    entries = set(skip)
    return next((e for e in (name, f"{name}@{sequence}") if e in entries), None)


def segment_error_cm(path: Path, sequence: KittiSequence, length_m: float = 200.0):
    """Mean translational error of ``length_m`` segments in cm (the paper's "cm per 200 m")."""
    est = read_poses(path / "poses_kitti.txt", sequence.tr)
    if sequence.poses is None or len(est) != len(sequence.poses):
        return None
    by_length = errors_by_length(kitti_segment_errors(est, sequence.poses, lengths=(length_m,)))
    if length_m not in by_length:
        return None
    return by_length[length_m][0] / 100.0 * length_m * 100.0  # % of 200 m -> cm


def table_one(cfg, sequences, results, seqs) -> Table:
    table = Table(
        "Table I: localisation error and time per frame",
        ["method", "sequence", "ms/frame", "ATE [cm]", "t_err [%]", "cm per 200 m"],
    )
    for label, name in cfg.tables.I.items():
        for s in sequences:
            path, problem, metrics = results[(s, name)]
            if problem:
                table.add_row([label, s, "n/a", "n/a", "n/a", "n/a"])
                table.notes.append(f"{label} on {s}: {problem}")
                continue
            cells = [
                label,
                s,
                fmt_number(metrics.get("ms_per_frame_median"), 1),
                fmt_number(metrics.get("ate_rmse_m"), 1, 100.0),
                fmt_number(metrics.get("t_err_pct"), 2),
                fmt_number(segment_error_cm(path, seqs[s]), 1),
            ]
            table.add_row(cells, dict.fromkeys(table.header[2:], str(path)))
    return table


def table_two(cfg, sequences, results, seqs) -> Table:
    header = ["method"] + [
        f"{kind} {s}" for s in sequences for kind in ("success", "failure", "false")
    ]
    table = Table("Table II: loop closure success / failure (accepted false loops apart)", header)
    rv = cfg.revisit
    for label, name in cfg.tables.II.items():
        cells, sources = [label], {}
        for s in sequences:
            path, problem, _ = results[(s, name)]
            if problem:
                cells += ["n/a"] * 3
                table.notes.append(f"{label} on {s}: {problem}")
                continue
            seq = seqs[s]
            counts = loop_closure_counts(
                path, seq.poses, seq.times, rv.max_distance_m, rv.min_time_gap_s, rv.tolerance_m
            )
            cells += [str(counts["success"]), str(counts["failure"]), str(counts["false"])]
            sources.update({f"{k} {s}": str(path) for k in ("success", "failure", "false")})
        table.add_row(cells, sources)
    table.notes.append(
        "success/failure: ground-truth revisits (keyframes within "
        f"{rv.max_distance_m} m of one more than {rv.min_time_gap_s} s older) "
        "linked / not linked by an accepted loop; false: accepted loops between "
        f"keyframes more than {rv.tolerance_m} m apart"
    )
    return table


def map_quality_cells(path: Path, sequence: KittiSequence) -> list[str]:
    """Table III's map-quality cells of the run in ``path``: the share of its ``map.ply``
    points farther than :data:`~dlc.eval.map_quality.NOISE_DISTANCE_M` from the sequence's
    ``mesh.ply`` (%) and their mean distance to it (cm); "n/a" without a mesh (real data),
    a map or ground-truth poses."""
    needed = (sequence.path / "mesh.ply", path / "map.ply")
    if sequence.poses is None or not all(p.is_file() for p in needed):
        return ["n/a", "n/a"]
    quality = map_quality(path, sequence)
    if quality.points == 0:
        return ["n/a", "n/a"]
    return [
        fmt_number(quality.noise_share, 1, 100.0),
        fmt_number(quality.mean_distance_m, 1, 100.0),
    ]


def table_three(cfg, sequences, results, seqs) -> Table:
    header = ["denoiser"] + [f"{m} {s}" for s in sequences for m in TABLE_III_COLUMNS]
    title = "Table III: localisation error and map quality by denoiser and Denoise-Net loss"
    table = Table(title, header)
    for label, name in cfg.tables.III.items():
        cells, sources = [label], {}
        for s in sequences:
            path, problem, metrics = results[(s, name)]
            if problem:
                cells += ["n/a"] * len(TABLE_III_COLUMNS)
                table.notes.append(f"{label} on {s}: {problem}")
                continue
            cells += [
                fmt_number(metrics.get("ate_rmse_m"), 1, 100.0),
                fmt_number(metrics.get("t_err_pct"), 2),
                *map_quality_cells(path, seqs[s]),
            ]
            sources.update({f"{m} {s}": str(path) for m in TABLE_III_COLUMNS})
        table.add_row(cells, sources)
    table.notes.append(
        f"map noise: share of the run's map.ply points farther than {NOISE_DISTANCE_M} m from "
        "the simulator's mesh.ply (snow, glass ghosts, outliers the denoiser left), the map "
        "moved by the trajectory's alignment to ground truth that ATE uses; map-mesh: mean "
        "distance of all map points to the mesh; n/a without mesh.ply (real data) or map.ply"
    )
    return table


def table_four(cfg: DictConfig, scripts: Path) -> tuple[str, str | None]:
    """Table IV text from an LC-Net evaluation run (running it when ``loop_eval_dir`` is null)."""
    if cfg.loop_eval_dir:
        path = Path(cfg.loop_eval_dir)
    else:
        path = Path(cfg.runs_dir) / "loop_closure"
        if not (path / "table.md").is_file() and cfg.run != "none":
            args = [
                sys.executable,
                str(scripts / "eval_loop_closure.py"),
                f"dataset.root={Path(cfg.dataset_root).resolve()}",
                f"out_dir={path.resolve()}",
                "progress=false",
                *cfg.loop_eval_overrides,
            ]
            console.print(f"[bold]run[/] loop-closure evaluation -> {path}")
            proc = subprocess.run(args, cwd=scripts.parent, capture_output=True, text=True)
            path.mkdir(parents=True, exist_ok=True)
            (path / "stdout.log").write_text(proc.stdout + proc.stderr)
    if not (path / "table.md").is_file():
        return f"### Table IV: loop precision / recall\n\nn/a (no evaluation in {path})\n", None
    text = (path / "table.md").read_text()
    return "### Table IV: loop precision / recall (LC-Net evaluation)\n\n" + text, str(path)


def collect_runs(cfg: DictConfig, scripts: Path, sequences: list[str]) -> dict:
    """``(sequence, configuration) -> (run dir, problem or None, metrics)`` for every
    configuration the tables refer to, running those that are missing.

    Table I's configurations (its ms/frame column) run one at a time; the others, whose
    cells hold no timing, run ``cfg.parallel`` at a time after them. A run's figures do not
    depend on its speed (the keyframe worker never skips work unless ``max_backlog`` says).
    """
    needed = sorted({n for t in ("I", "II", "III") for n in cfg.tables[t].values()})
    for name in needed:
        if name not in cfg.configs:
            raise ConfigError(f"tables refer to configuration {name!r}, not in configs")
    parallel = int(cfg.get("parallel", 1))
    if parallel < 1:
        raise ConfigError(f"parallel={parallel}: runs at once, at least 1")
    timed = timed_configurations(cfg)
    jobs = [(s, name) for s in sequences for name in needed]
    results = {job: run_result(*run_configuration(cfg, scripts, *job))
               for job in jobs if job[1] in timed}  # fmt: skip
    untimed = [job for job in jobs if job[1] not in timed]
    with ThreadPoolExecutor(parallel) as pool:  # threads: each run is its own process
        futures = {job: pool.submit(run_configuration, cfg, scripts, *job) for job in untimed}
        results |= {job: run_result(*future.result()) for job, future in futures.items()}
    return results


def run_result(path: Path, problem: str | None) -> tuple[Path, str | None, dict]:
    """A run's ``(dir, problem, metrics)``: a finished run whose ``metrics.json`` does not say
    ``status: ok`` is a problem too."""
    metrics = {} if problem else json.loads((path / "metrics.json").read_text())
    if not problem and metrics.get("status") != "ok":
        problem = f"run status {metrics.get('status')}"
    return path, problem, metrics


def make_tables(cfg: DictConfig, scripts: Path) -> str:
    """Tables I-IV of ``configs/make_tables.yaml`` into ``cfg.out_dir``, printed; returns
    their text. ``scripts`` is the checkout's ``scripts/`` folder (runs start from its parent).
    """
    out_dir = Path(cfg.out_dir).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    if cfg.run not in ("missing", "all", "none"):
        raise ConfigError(f"run={cfg.run!r}: use missing, all or none")
    sequences = [sequence_name(s) for s in cfg.sequences]
    seqs = {s: KittiSequence(cfg.dataset_root, s) for s in sequences}
    results = collect_runs(cfg, scripts, sequences)
    tables = [
        table_one(cfg, sequences, results, seqs),
        table_two(cfg, sequences, results, seqs),
        table_three(cfg, sequences, results, seqs),
    ]
    four, four_source = table_four(cfg, scripts)
    body = "\n".join(t.render(cfg.format) for t in tables)
    body += "\n" + (four if cfg.format == "markdown" else f"% Table IV: see {four_source}\n")
    suffix = "md" if cfg.format == "markdown" else "tex"
    (out_dir / f"tables.{suffix}").write_text(body)
    cells = {t.title: {f"{r} | {c}": src for (r, c), src in t.sources.items()} for t in tables}
    cells["Table IV"] = four_source
    (out_dir / "cells.json").write_text(json.dumps(cells, indent=1))
    print(body)
    console.print(f"tables: {out_dir / f'tables.{suffix}'}; cell sources: {out_dir / 'cells.json'}")
    return body
