"""The noisy-scene benchmark of scripts/bench_noise.py: loop closing in falling snow / rain and
in glass-dense scenes, on the test sequences of ``configs/suite/noise_test.yaml`` (nothing is
trained, calibrated or chosen on them), with D-Net against the classical filters.

Each sequence's noise is read from its ``meta.yaml`` (:func:`sequence_noise`): the weather rate
(P(particle) per ray that meets a surface; snow and rain differ only in their parameters) and
whether the scene is glass-dense (a glass probability raised above the scene's default,
``configs/scene/<scene>.yaml``). A sequence with either is *noisy*, else *clear*.

- **Detector level**: ``scripts/eval_loop_closure.py`` (keyframes every 2 m of ground truth)
  with ``loops`` on raw keyframes and on each of ``denoisers``' keyframes: F1max and recall@1
  per (detector, denoiser), which need no operating threshold (``val_sequence=none``).
- **System level**: ``scripts/run_slam.py pipeline=full loop=lcnet denoiser=<d>`` per
  ``slam_denoisers`` into ``out_dir/slam/<sequence>/<d>``: loops accepted, true and false
  (keyframes more than ``revisit.tolerance_m`` apart by ground truth), revisits linked
  (:func:`dlc.eval.slam_loops.loop_closure_counts`, Table II's count), ATE and the map's noise
  share and distance to the mesh (:func:`dlc.eval.map_quality.map_quality`).

Checks, on every noisy sequence: LC-Net's F1max on raw keyframes at least Scan Context's; on
D-Net keyframes at least ``min_dnet_f1max`` and above LC-Net on every classical filter's; D-Net
in the pipeline links at least as many revisits as every classical filter, and accepts no false
loop. On a clear sequence: LC-Net on D-Net keyframes within ``max_clear_change`` of LC-Net on
raw ones. A check whose inputs were not run (a shorter ``denoisers`` list) is left out.

Both scripts run as subprocesses from the checkout (logs beside their results); with
``run=missing`` a finished run of the same command line, checkpoint files, configs, code and
sequence files is reused (:mod:`dlc.eval.run_reuse`). Writes ``results.json``, ``results.md``
and ``noise_rates.png`` (revisits linked and ATE against the weather rate, over sequences of one
world at several rates).
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from dlc.cache import cache_key
from dlc.config_path import config_dir
from dlc.errors import ConfigError, DataError
from dlc.eval.loop_closure import build_denoiser, method_label
from dlc.eval.map_quality import map_quality
from dlc.eval.paper_tables import finished
from dlc.eval.removal_by_range import kept_by_range, kept_table
from dlc.eval.run_reuse import kitti_data, record_inputs, run_inputs, same_inputs
from dlc.eval.script_config import compose_script, sequence_name
from dlc.eval.sensor_checks import (
    REPO,
    checks_table,
    loop_eval_args,
    require_sequences,
    run_script,
    slam_args,
)
from dlc.eval.slam_loops import loop_closure_counts
from dlc.io import KittiSequence
from dlc.markdown import markdown_table


# -- the noise of a sequence -------------------------------------------------------------------
def glass_dense(scene_config: Mapping) -> bool:
    """Whether a simulated scene (its resolved ``scene_config`` of meta.yaml) raises a glass
    probability (``*glass*_prob``) above the default of ``configs/scene/<name>.yaml``."""
    path = config_dir() / "scene" / f"{scene_config.get('name', '')}.yaml"
    if not path.is_file():
        return False
    defaults = OmegaConf.to_container(OmegaConf.load(path))
    return any(float(v) > float(defaults[k]) for k, v in scene_config.items()
               if "glass" in k and k.endswith("_prob") and k in defaults)  # fmt: skip


def sequence_noise(seq: KittiSequence) -> dict:
    """The noise of a simulated sequence, from its ``meta.yaml``: ``weather_rate`` (0 without
    weather), ``glass_dense``, ``noisy`` (either), ``kind`` (a label), ``sensor``, ``scene``,
    ``seed`` and ``world`` (a key shared by sequences of one world and route, whatever their
    weather).

    Raises:
        DataError: the sequence has no ``meta.yaml`` (not the simulator's).
    """
    meta = seq.meta
    if "scene_config" not in meta:
        raise DataError(seq.path / "meta.yaml", "missing or not the simulator's: the noise "
                        "benchmark reads each sequence's noise from it")  # fmt: skip
    noise = meta.get("noise") or {}
    weather = (noise.get("weather") or {}) if noise.get("enabled", True) else {}
    rate = float(weather.get("rate") or 0.0)
    dense = glass_dense(meta["scene_config"])
    kind = ", ".join([f"weather {rate:g}"] * (rate > 0) + ["glass-dense"] * dense) or "clear"
    world = cache_key(seed=meta.get("seed"), scene=meta["scene_config"],
                      sensor=meta.get("sensor_config"), route=meta.get("route"))  # fmt: skip
    return {"sensor": str(meta.get("sensor", "?")), "scene": str(meta.get("scene", "?")),
            "seed": meta.get("seed"), "weather_rate": rate, "glass_dense": dense,
            "noisy": rate > 0 or dense, "kind": kind, "world": world}  # fmt: skip


# -- running the scripts -----------------------------------------------------------------------
def detector_level(cfg: DictConfig, root: Path, sequences: list[str], out: Path) -> dict:
    """eval_loop_closure's ``results`` (method label -> sequence -> metrics) of ``cfg.loops`` x
    ``cfg.denoisers``, reused from ``out`` when it finished with the same command line and
    ``cfg.run`` is ``missing``."""
    args = loop_eval_args(cfg, root, sequences, out, denoisers=[str(d) for d in cfg.denoisers],
                          extra=[f"val_sequence={cfg.val_sequence}"])  # fmt: skip
    results = out / "results.json"
    data = [path for name in sequences for path in kitti_data(root, sequence_name(name))]
    inputs = run_inputs("eval_loop_closure", args, REPO, data=data)
    if cfg.run == "missing" and results.is_file() and same_inputs(out, inputs):
        content = json.loads(results.read_text())
        if "partial" not in content:  # written at the end of a finished evaluation
            print(f"detector level: reusing {out}", flush=True)
            return content["results"]
    t0 = time.perf_counter()
    run_script("eval_loop_closure", args, out / "stdout.log")
    record_inputs(out, inputs)
    print(f"detector level: done in {time.perf_counter() - t0:.0f} s", flush=True)
    return json.loads(results.read_text())["results"]


def system_run(cfg: DictConfig, seq: KittiSequence, denoiser: str, out: Path) -> dict:
    """One ``pipeline=full`` run with ``denoiser`` (run unless a finished one of the same
    command line is in ``out`` and ``cfg.run`` is ``missing``) and its scores: loops accepted /
    true / false, revisits linked of all, ATE (m), the map's noise share and mean distance to
    the mesh (m)."""
    overrides = [*cfg.slam_overrides, f"denoiser={denoiser}"]
    args = slam_args(cfg, seq.root, seq.name, out, overrides)
    inputs = run_inputs("run_slam", args, REPO, data=kitti_data(seq.root, seq.name))
    if cfg.run == "missing" and finished(out, len(seq)) and same_inputs(out, inputs):
        print(f"  {seq.name} denoiser={denoiser}: reusing {out}", flush=True)
    else:
        print(f"  {seq.name} denoiser={denoiser}: run_slam ...", flush=True)
        t0 = time.perf_counter()
        run_script("run_slam", args, out / "stdout.log")
        record_inputs(out, inputs)
        print(f"  {seq.name} denoiser={denoiser}: done in {time.perf_counter() - t0:.0f} s",
              flush=True)  # fmt: skip
    rv = cfg.revisit
    counts = loop_closure_counts(out, seq.poses, seq.times, rv.max_distance_m, rv.min_time_gap_s,
                                 rv.tolerance_m)  # fmt: skip
    quality = map_quality(out, seq)
    metrics = json.loads((out / "metrics.json").read_text())
    return {"accepted": counts["accepted"], "true": counts["accepted"] - counts["false"],
            "false": counts["false"],
            "revisits_linked": counts["success"], "revisits": counts["revisits"],
            "ate_rmse_m": metrics.get("ate_rmse_m"), "map_noise_share": quality.noise_share,
            "map_mean_distance_m": quality.mean_distance_m, "run_dir": str(out)}  # fmt: skip


# -- checks ------------------------------------------------------------------------------------
def _check(who: str, check: str, value: float, target: str, passed: bool) -> dict:
    return {"sequence": who, "check": check, "value": float(value), "target": target,
            "passed": bool(passed)}  # fmt: skip


def _noisy_checks(who: str, f1: Mapping[str, float], slam: Mapping[str, Mapping],
                  targets: Mapping, classical: Sequence[str]) -> list[dict]:  # fmt: skip
    out = []
    lc, dn = f1.get("lcnet"), f1.get(method_label("lcnet", "dnet"))
    if lc is not None and "scancontext" in f1:
        out.append(_check(who, "LC-Net F1max on raw keyframes >= Scan Context's", lc,
                          f">= {f1['scancontext']:.3f}", lc >= f1["scancontext"]))  # fmt: skip
    filters = {c: f1[method_label("lcnet", c)] for c in classical
               if method_label("lcnet", c) in f1}  # fmt: skip
    if dn is not None:
        floor = float(targets.min_dnet_f1max)
        out.append(_check(who, "LC-Net F1max on D-Net keyframes", dn, f">= {floor}", dn >= floor))
    if dn is not None and filters:
        best = max(filters, key=filters.__getitem__)
        out.append(_check(who, "LC-Net F1max on D-Net keyframes above every classical filter's",
                          dn, f"> {filters[best]:.3f} ({best})", dn > filters[best]))  # fmt: skip
    if "dnet" in slam:
        linked = {c: slam[c]["revisits_linked"] for c in classical if c in slam}
        if linked:
            best = max(linked, key=linked.__getitem__)
            mine, most = slam["dnet"]["revisits_linked"], linked[best]
            out.append(_check(who, "pipeline: revisits D-Net links >= every classical filter's",
                              mine, f">= {most} ({best})", mine >= most))  # fmt: skip
        false = slam["dnet"]["false"]
        out.append(_check(who, "pipeline: false loops with D-Net", false, "0", false == 0))
    return out


def checks(per_sequence: Mapping[str, Mapping], targets: Mapping,
           classical: Sequence[str]) -> list[dict]:  # fmt: skip
    """Pass / fail per sequence and rule (the module docstring); ``per_sequence[s]`` holds
    ``sensor``, ``noise`` (:func:`sequence_noise`), ``detectors`` (method label -> ``f1_max``,
    ``recall_at_1``) and optionally ``slam`` (denoiser -> :func:`system_run`'s scores)."""
    out = []
    for s, r in per_sequence.items():
        who = f"{s} ({r['sensor']}, {r['noise']['kind']})"
        f1 = {label: m["f1_max"] for label, m in r["detectors"].items()}
        if r["noise"]["noisy"]:
            out += _noisy_checks(who, f1, r.get("slam") or {}, targets, classical)
            continue
        dn = method_label("lcnet", "dnet")
        if "lcnet" in f1 and dn in f1:
            change = abs(f1[dn] - f1["lcnet"])
            out.append(_check(who, "clear: |LC-Net F1max on D-Net - on raw keyframes|", change,
                              f"<= {targets.max_clear_change}",
                              change <= targets.max_clear_change))  # fmt: skip
    return out


# -- report ------------------------------------------------------------------------------------
def _num(x: float | None, digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def sequences_table(per_sequence: Mapping[str, Mapping]) -> str:
    """One row per sequence: sensor, scene, noise (from meta.yaml) and how it is judged."""
    body = [[s, r["sensor"], r["noise"]["scene"], r["noise"]["kind"],
             f"{r['noise']['weather_rate']:g}", "yes" if r["noise"]["glass_dense"] else "no",
             "noisy" if r["noise"]["noisy"] else "clear"]
            for s, r in per_sequence.items()]  # fmt: skip
    header = ["sequence", "sensor", "scene", "noise", "weather rate", "glass-dense", "judged as"]
    return markdown_table(header, body, "lllllll")


def detector_table(detectors: Mapping[str, Mapping]) -> str:
    """Rows detector+denoiser, columns F1max and recall@1 (one sequence)."""
    body = [[label, _num(m["f1_max"]), _num(m["recall_at_1"])] for label, m in detectors.items()]
    return markdown_table(["detector+denoiser", "F1max", "R@1"], body, "lrr")


def system_table(per_sequence: Mapping[str, Mapping]) -> str:
    """One row per sequence and pipeline denoiser."""
    header = ["sequence", "denoiser", "loops accepted", "true", "false", "revisits linked",
              "ATE [m]", "map noise share", "map-to-mesh mean [m]"]  # fmt: skip
    body = [[s, d, str(m["accepted"]), str(m["true"]), str(m["false"]),
             f"{m['revisits_linked']} / {m['revisits']}", _num(m["ate_rmse_m"]),
             _num(m["map_noise_share"]), _num(m["map_mean_distance_m"])]
            for s, r in per_sequence.items() for d, m in (r.get("slam") or {}).items()]  # fmt: skip
    return markdown_table(header, body, "llrrrrrrr")


def rate_series(per_sequence: Mapping[str, Mapping], level: str = "slam") -> dict[str, list[str]]:
    """Sequences of one world at two or more weather rates (world label -> sequences by
    rate), among those with results at ``level`` (``slam``: the pipeline ran; ``detectors``:
    the detector level)."""
    worlds: dict[str, list[str]] = {}
    for s, r in per_sequence.items():
        if r.get(level):
            worlds.setdefault(r["noise"]["world"], []).append(s)
    out = {}
    for group in worlds.values():
        group.sort(key=lambda s: per_sequence[s]["noise"]["weather_rate"])
        if len({per_sequence[s]["noise"]["weather_rate"] for s in group}) >= 2:
            n = per_sequence[group[0]]["noise"]
            out[f"{n['scene']}, {n['sensor']}, seed {n['seed']}"] = group
    return out


def _rate_lines(ax, per_sequence: Mapping[str, Mapping], series: Mapping[str, list[str]],
                level: str, value) -> None:  # fmt: skip
    """One line per method of ``level`` (and world) on ``ax``: ``value(result)`` against the
    weather rate."""
    for world, group in series.items():
        methods = dict.fromkeys(m for s in group for m in per_sequence[s][level])
        for m in methods:
            runs = [(per_sequence[s]["noise"]["weather_rate"], per_sequence[s][level][m])
                    for s in group if m in per_sequence[s][level]]  # fmt: skip
            label = m if len(series) == 1 else f"{m} ({world})"
            ax.plot([r for r, _ in runs], [value(x) for _, x in runs], "o-", label=label)


def plot_noise_rates(path: Path, per_sequence: Mapping[str, Mapping]) -> Path | None:
    """Panels against the weather rate, over the sequences of one world at several rates:
    LC-Net's F1max per denoiser of its keyframes (the detector level), and where the pipeline
    ran on them, one line per denoiser, the fraction of revisits linked and the ATE (m). None
    (nothing written) without a world at two or more rates."""
    detector = rate_series(per_sequence, "detectors")
    system = rate_series(per_sequence)
    if not detector and not system:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lcnet = {s: {m: v for m, v in r["detectors"].items() if m.startswith("lcnet")}
             for s, r in per_sequence.items()}  # fmt: skip
    view = {s: {**r, "detectors": lcnet[s]} for s, r in per_sequence.items()}
    panels = (1 if detector else 0) + (2 if system else 0)
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 4), dpi=120, squeeze=False)
    axes = list(axes[0])
    rate = "weather rate (P(particle) per ray)"

    def nan(x):
        return float("nan") if x is None else x

    if detector:
        ax = axes.pop(0)
        _rate_lines(ax, view, detector, "detectors", lambda m: nan(m["f1_max"]))
        ax.set(xlabel=rate, ylabel="F1max", ylim=(0, 1.05))
        ax.set_title(f"LC-Net on each denoiser's keyframes\n{next(iter(detector))}", fontsize=10)
    if system:
        ax_link, ax_ate = axes
        _rate_lines(
            ax_link,
            per_sequence,
            system,
            "slam",
            lambda m: m["revisits_linked"] / m["revisits"] if m["revisits"] else nan(None),
        )
        _rate_lines(ax_ate, per_sequence, system, "slam", lambda m: nan(m["ate_rmse_m"]))
        title = next(iter(system)) if len(system) == 1 else f"{len(system)} worlds"
        ax_link.set(xlabel=rate, ylabel="revisits linked (fraction)", ylim=(0, 1.05))
        ax_link.set_title(f"pipeline=full: revisits linked\n{title}", fontsize=10)
        ax_ate.set(xlabel=rate, ylabel="ATE [m]")
        ax_ate.set_title(f"pipeline=full: ATE\n{title}", fontsize=10)
    for ax in fig.axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def removal_level(cfg: DictConfig, seqs: Mapping[str, KittiSequence],
                  per_sequence: dict[str, dict]) -> None:  # fmt: skip
    """Per sequence, what each of ``cfg.denoisers`` keeps of its keyframes' real and noise
    points by range band (every ``cfg.removal.every``-th keyframe), into ``"removal"``. Each
    denoiser is built as the detector level builds it (eval_loop_closure's
    ``denoiser_overrides`` under ``cfg.loop_eval_overrides``: D-Net at its single-scan
    operating point)."""
    loop_cfg = compose_script("eval_loop_closure", [str(o) for o in cfg.loop_eval_overrides])
    overrides = loop_cfg.get("denoiser_overrides") or {}
    built = {str(d): build_denoiser(str(d), overrides.get(str(d)))
             for d in cfg.denoisers if str(d) != "none"}  # fmt: skip
    print(f"removal by range: {list(built)}, every {cfg.removal.every}th keyframe", flush=True)
    for s, seq in seqs.items():
        per_sequence[s]["removal"] = kept_by_range(seq, built, int(cfg.removal.every))


def report(per_sequence: Mapping[str, Mapping], checked: Sequence[Mapping]) -> str:
    """``results.md``: the sequences, a detector table per sequence, the system table and the
    checks."""
    parts = ["# Noisy-scene benchmark", "", sequences_table(per_sequence), "## Detector level",
             "", "F1max and recall@1 on ground-truth keyframes every 2 m, raw (the detector's "
             "name alone) and denoised (+denoiser).", ""]  # fmt: skip
    for s, r in per_sequence.items():
        parts += [f"### {s} ({r['sensor']}, {r['noise']['kind']})", "",
                  detector_table(r["detectors"])]  # fmt: skip
    if any(r.get("removal") for r in per_sequence.values()):
        parts += ["## What each denoiser keeps, by range", "",
                  "Share of the keyframe scans' real and noise points kept (simulator labels).",
                  ""]  # fmt: skip
        for s, r in per_sequence.items():
            if r.get("removal"):
                parts += [f"### {s} ({r['sensor']}, {r['noise']['kind']})", "",
                          kept_table(r["removal"])]  # fmt: skip
    if any(r.get("slam") for r in per_sequence.values()):
        parts += ["## System level (pipeline=full, loop=lcnet)", "", system_table(per_sequence)]
    parts += ["## Checks", "", checks_table(checked)]
    return "\n".join(parts)


def run(cfg: DictConfig) -> dict:
    """The benchmark of ``configs/bench_noise.yaml``; returns what ``results.json`` holds."""
    root = Path(str(cfg.root)).resolve()
    sequences = [sequence_name(s) for s in cfg.sequences]
    require_sequences(root, sequences)
    if cfg.run not in ("missing", "all"):
        raise ConfigError(f"run={cfg.run!r}: use missing (reuse finished runs) or all")
    if {"lcnet", "scancontext"} - {str(x) for x in cfg.loops}:
        raise ConfigError(f"loops={list(cfg.loops)} must hold lcnet and scancontext")
    seqs = {s: KittiSequence(root, s) for s in sequences}
    for seq in seqs.values():
        if seq.poses is None:
            raise ConfigError(f"{seq.path}: the noise benchmark needs ground-truth poses")
    noise = {s: sequence_noise(seq) for s, seq in seqs.items()}
    for s in sequences:
        print(f"{s}: {noise[s]['sensor']} {noise[s]['scene']}, {noise[s]['kind']}", flush=True)
    out_dir = Path(str(cfg.out_dir)).resolve()
    print(f"detector level: eval_loop_closure loops={list(cfg.loops)} "
          f"denoisers={list(cfg.denoisers)} on {sequences} ...", flush=True)  # fmt: skip
    loops = detector_level(cfg, root, sequences, out_dir / "loop_eval")
    per_sequence: dict[str, dict] = {}
    for s in sequences:
        detectors = {label: {"f1_max": m[s]["f1_max"], "recall_at_1": m[s]["recall_at_1"]}
                     for label, m in loops.items() if s in m}  # fmt: skip
        per_sequence[s] = {"sensor": noise[s]["sensor"], "noise": noise[s], "detectors": detectors}
    if cfg.removal:
        removal_level(cfg, seqs, per_sequence)
    if cfg.slam:
        denoisers = [str(d) for d in cfg.slam_denoisers]
        slam_seqs = sequences if cfg.slam_sequences is None else [
            s for s in (sequence_name(x) for x in cfg.slam_sequences) if s in seqs]  # fmt: skip
        print(f"system level: run_slam denoiser={denoisers} on {slam_seqs} ...", flush=True)
        for s in slam_seqs:
            per_sequence[s]["slam"] = {d: system_run(cfg, seqs[s], d, out_dir / "slam" / s / d)
                                       for d in denoisers}  # fmt: skip
    checked = checks(per_sequence, cfg.targets, [str(c) for c in cfg.classical])
    out_dir.mkdir(parents=True, exist_ok=True)
    png = plot_noise_rates(out_dir / "noise_rates.png", per_sequence)
    results = {"sequences": per_sequence, "checks": checked,
               "noise_rates_png": str(png) if png else None,
               "config": OmegaConf.to_container(cfg, resolve=True)}  # fmt: skip
    (out_dir / "results.json").write_text(json.dumps(results, indent=2, default=float))
    text = report(per_sequence, checked)
    (out_dir / "results.md").write_text(text)
    print(text)
    if png is None:
        print("noise_rates.png: no world at two or more weather rates among the sequences")
    passed = sum(c["passed"] for c in checked)
    print(f"{passed}/{len(checked)} checks pass; results in {out_dir}")
    return results
