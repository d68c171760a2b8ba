"""SLAM benchmarks: harness overhead over bare KISS-ICP, and the full system over odometry.

- :func:`bench_odometry` (``scripts/bench_odometry.py``): bare ``KissICP.register_frame``
  (:class:`dlc.slam.baselines.BareKissICP` in a plain read -> correct -> register loop) vs the
  harness (``pipeline=odometry`` through the run loop, with keyframes, per-stage timing and
  streamed outputs), stepped alternately frame by frame (so load changes on a shared machine
  hit both), over ``repeats`` rounds; the fastest round of each counts. Target: harness
  <= 1.05 x bare.
- :func:`bench_slam` (``scripts/bench_slam.py``): ``pipeline=odometry`` vs ``pipeline=full``
  on the same first frames. Per pipeline: the median per-scan time of the scan path
  (``timing.csv``), wall time per frame including the keyframe worker, the rate (Hz), the
  worker's median ms per keyframe, its latency (hand-over to done) and the fraction of
  keyframes it denoised. Target: full / odometry <= 1.3x at >= 10 Hz (the paper's full
  system costs 1.73x its LIO-SAM front end).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.table import Table

from dlc.config_path import config_dir
from dlc.eval.run import run_and_score, score_run
from dlc.io.frame import FirstFrames, Sequence
from dlc.slam.baselines import BareKissICP, kiss_settings
from dlc.slam.odometry import correct_scan, resolve_scan_correction
from dlc.slam.pipeline import build_pipeline, with_recorded_sensor
from dlc.slam.run_loop import Pipeline


def interleaved_round(harness: Pipeline, bare: BareKissICP, sequence: Sequence,
                      out_dir: Path) -> tuple[float, float]:  # fmt: skip
    """Seconds of the bare loop and of the harness over the same frames, alternating per frame
    (which one goes first alternates too); the bare loop applies the harness's scan
    correction. The harness's final files and ``metrics.json`` count to its time."""
    run = harness.start(sequence, out_dir, progress=False)

    def bare_step(i: int) -> None:
        frame = sequence[i]
        bare.register(frame, correct_scan(frame.points, harness.scan_correction))

    t_bare = t_harness = 0.0
    for i in range(len(sequence)):
        order = (bare_step, run.step) if i % 2 == 0 else (run.step, bare_step)
        for step in order:
            start = time.perf_counter()
            step(i)
            elapsed = time.perf_counter() - start
            if step is bare_step:
                t_bare += elapsed
            else:
                t_harness += elapsed
    start = time.perf_counter()
    run.finish()
    score_run(run.close(), sequence, out_dir, plots=False)
    t_harness += time.perf_counter() - start
    return t_bare, t_harness


def read_column(path: Path, column: str) -> np.ndarray:
    """The non-empty cells of ``column`` in the CSV at ``path`` (empty without the file)."""
    if not path.is_file():
        return np.zeros(0)
    with open(path, newline="") as f:
        return np.array([float(r[column]) for r in csv.DictReader(f) if r[column] != ""])


def bench_odometry(cfg: DictConfig, dataset_choice: str | None = None) -> dict:
    """The ``bench_odometry`` job over the first ``cfg.frames`` frames; prints the table,
    writes ``bench.json`` into ``cfg.out_dir`` and returns it."""
    out_dir = Path(cfg.out_dir)
    cfg.odometry.max_num_threads = int(cfg.threads)
    sequence = FirstFrames(instantiate(cfg.dataset), cfg.frames)
    n = len(sequence)
    cfg = with_recorded_sensor(cfg, sequence)
    settings = kiss_settings(OmegaConf.to_container(cfg.odometry, resolve=True), sequence)
    correction = resolve_scan_correction(
        cfg.scan_correction, dataset_choice, sequence, OmegaConf.select(cfg, "sensor.name")
    )
    console = Console()
    console.print(
        f"bench_odometry: {n} frames of {sequence.path}, {cfg.threads} thread(s), "
        f"correction={correction}, {cfg.repeats} round(s) each"
    )
    for i in range(min(n, 3)):  # warm the page cache and imports
        sequence[i]
    bare, harness, extra = [], [], []
    for r in range(int(cfg.repeats)):
        harness_pipeline = build_pipeline(cfg, sequence, dataset_choice)
        round_dir = out_dir / f"round{r}"
        t_bare, t_harness = interleaved_round(
            harness_pipeline, BareKissICP(settings), sequence, round_dir
        )
        bare.append(t_bare)
        harness.append(t_harness)
        timing = round_dir / "timing.csv"
        extra += list(read_column(timing, "keyframes") + read_column(timing, "write"))
        console.print(
            f"round {r}: bare {t_bare / n * 1e3:.2f} ms/frame, "
            f"harness {t_harness / n * 1e3:.2f} ms/frame, ratio {t_harness / t_bare:.3f}"
        )
    bare_ms, harness_ms = min(bare) / n * 1e3, min(harness) / n * 1e3
    ratio = sum(harness) / sum(bare)  # all rounds together: steadier than the fastest alone
    extra_ms = float(np.mean(extra)) if extra else float("nan")
    table = Table(title="KISS-ICP: bare vs harness (pipeline=odometry)")
    for col in ("loop", "ms/frame", "Hz"):
        table.add_column(col, justify="right")
    table.add_row("bare KissICP.register_frame", f"{bare_ms:.2f}", f"{1e3 / bare_ms:.1f}")
    table.add_row("harness pipeline=odometry", f"{harness_ms:.2f}", f"{1e3 / harness_ms:.1f}")
    table.add_row("ratio harness / bare (all rounds)", f"{ratio:.3f}", "")
    table.add_row("harness-only stages (keyframes + write)", f"{extra_ms:.2f}", "")
    console.print(table)
    verdict = "within" if ratio <= 1.05 else "ABOVE"
    console.print(f"harness overhead {100 * (ratio - 1):+.1f} % ({verdict} the 5 % target)")
    result = {
        "frames": n,
        "threads": int(cfg.threads),
        "bare_ms_per_frame": bare_ms,
        "harness_ms_per_frame": harness_ms,
        "ratio": ratio,
        "harness_only_stages_ms_per_frame": extra_ms,
        "bare_rounds_s": bare,
        "harness_rounds_s": harness,
    }
    (out_dir / "bench.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def measure(cfg: DictConfig, sequence: Sequence, pipeline_name: str, out_dir: Path,
            dataset_choice: str | None) -> dict:  # fmt: skip
    """One run of ``pipeline=<pipeline_name>`` (odometry | the config's full) and its times."""
    run_cfg = OmegaConf.merge(cfg, {"out_dir": str(out_dir)})
    if pipeline_name == "odometry":
        run_cfg.pipeline = OmegaConf.load(config_dir() / "pipeline" / "odometry.yaml")
    pipeline = build_pipeline(run_cfg, sequence, dataset_choice)
    t0 = time.perf_counter()
    metrics = run_and_score(pipeline, sequence, out_dir, progress=False, plots=False,
                            realtime=bool(cfg.realtime))  # fmt: skip
    wall = time.perf_counter() - t0
    timing = out_dir / "keyframe_timing.csv"
    keyframe_ms = read_column(timing, "total")
    latency = read_column(timing, "latency_ms")
    denoised = read_column(timing, "denoised")
    return {
        "pipeline": pipeline_name,
        "scan_path_ms": float(np.median(read_column(out_dir / "timing.csv", "total"))),
        "wall_ms_per_frame": 1e3 * wall / len(sequence),
        "hz": len(sequence) / wall,
        "keyframe_worker_ms": float(np.median(keyframe_ms)) if len(keyframe_ms) else None,
        "keyframe_latency_ms_median": float(np.median(latency)) if len(latency) else None,
        "keyframe_latency_ms_max": float(np.max(latency)) if len(latency) else None,
        "denoised_fraction": float(np.mean(denoised)) if len(denoised) else None,
        "keyframes": metrics.get("keyframes"),
        "ate_rmse_m": metrics.get("ate_rmse_m"),
    }


def bench_slam(cfg: DictConfig, dataset_choice: str | None = None) -> dict:
    """The ``bench_slam`` job: ``repeats`` rounds of (odometry, full), the fastest of each
    counts; prints the table, writes ``bench_slam.json`` into ``cfg.out_dir``, returns it."""
    out_dir = Path(cfg.out_dir)
    torch.set_num_threads(int(cfg.threads))
    cfg.odometry.max_num_threads = int(cfg.threads)
    OmegaConf.update(cfg, "pipeline.stages.0.max_backlog", cfg.max_backlog)
    sequence = FirstFrames(instantiate(cfg.dataset), cfg.frames)
    best: dict[str, dict] = {}
    for round_ in range(int(cfg.repeats)):
        for name in ("odometry", "full"):
            result = measure(cfg, sequence, name, out_dir / f"{name}_{round_}", dataset_choice)
            if name not in best or result["wall_ms_per_frame"] < best[name]["wall_ms_per_frame"]:
                best[name] = result
    odo, full = best["odometry"], best["full"]
    ratios = {
        "scan_path_ratio": full["scan_path_ms"] / odo["scan_path_ms"],
        "wall_ratio": full["wall_ms_per_frame"] / odo["wall_ms_per_frame"],
    }
    title = (f"bench_slam: {sequence.name}, {len(sequence)} frames, {cfg.threads} threads, "
             "denoiser / loop from the config")  # fmt: skip
    Console().print(_slam_table(title, (odo, full)))
    Console().print(
        f"full / odometry: scan path {ratios['scan_path_ratio']:.2f}x, "
        f"wall {ratios['wall_ratio']:.2f}x (target <= 1.3x at >= 10 Hz)"
    )
    checks = realtime_checks(full, ratios["wall_ratio"], cfg.targets)
    for line in checks_lines(checks):
        Console().print(line)
    summary = {**best, **ratios, "checks": checks}
    (out_dir / "bench_slam.json").write_text(json.dumps(summary, indent=1))
    return summary


def realtime_checks(full: dict, wall_ratio: float, targets) -> dict[str, dict]:
    """The keyframe stage keeps up with the sensor (the real-time D-Net's targets): wall time
    against odometry's, the fraction of keyframes denoised and the median keyframe latency, each
    ``{value, target, ok}``."""
    latency = full["keyframe_latency_ms_median"]
    denoised = full["denoised_fraction"]
    return {
        "wall_ratio": {"value": wall_ratio, "target": f"<= {targets.max_wall_ratio}",
                       "ok": wall_ratio <= targets.max_wall_ratio},
        "denoised_fraction": {"value": denoised, "target": f">= {targets.min_denoised}",
                              "ok": denoised is not None and denoised >= targets.min_denoised},
        "latency_ms_median": {"value": latency, "target": f"<= {targets.max_latency_ms}",
                              "ok": latency is not None and latency <= targets.max_latency_ms},
    }  # fmt: skip


def checks_lines(checks: dict[str, dict]) -> list[str]:
    """One ``PASS`` / ``FAIL`` line per check."""

    def shown(value: float | None) -> str:
        return "n/a" if value is None else f"{value:.3g}"

    return [
        f"{'PASS' if c['ok'] else 'FAIL'} {name}: {shown(c['value'])} (target {c['target']})"
        for name, c in checks.items()
    ]


def _slam_table(title: str, rows: tuple[dict, ...]) -> Table:
    table = Table(title=title)
    latency = "keyframe latency ms (median / max)"
    columns = ("pipeline", "scan path ms (median)", "wall ms/frame", "Hz", "keyframe ms",
               latency, "denoised", "keyframes", "ATE [m]")  # fmt: skip
    for col in columns:
        table.add_column(col, justify="right")

    def cell(value, fmt: str = ".1f") -> str:
        return "-" if value is None else format(value, fmt)

    for r in rows:
        table.add_row(
            r["pipeline"],
            cell(r["scan_path_ms"]),
            cell(r["wall_ms_per_frame"]),
            cell(r["hz"]),
            cell(r["keyframe_worker_ms"]),
            f"{cell(r['keyframe_latency_ms_median'], '.0f')} / "
            f"{cell(r['keyframe_latency_ms_max'], '.0f')}",
            cell(r["denoised_fraction"], ".0%"),
            str(r["keyframes"]),
            cell(r["ate_rmse_m"], ".3f"),
        )
    return table
