"""The per-sensor loop-closure checks of scripts/bench_sensors.py: on simulated test sequences
of sensors other than the HDL-64 (``configs/suite/sensors_test.yaml``; nothing is trained or
calibrated on them), LC-Net against Scan Context at the per-sensor operating thresholds, and the
full pipeline's accepted loops.

Per test sequence:

- ``scripts/eval_loop_closure.py`` (keyframes every 2 m of ground truth; the operating
  threshold of each detector is its F1max threshold on the validation sequence of the
  sequence's sensor, ``sensor_val_sequences``): LC-Net's F1max at least ``min_f1max`` and
  above Scan Context's, and its F1 at the threshold at least ``min_f1_ratio`` x its F1max,
  opposite-direction revisits included;
- ``scripts/run_slam.py pipeline=full`` (``slam_overrides``): no accepted loop joins keyframes
  more than ``max_loop_distance_m`` apart (ground truth).

Both scripts run as subprocesses from the checkout (their logs beside their results under
``out_dir``); prints the checks with PASS / FAIL and writes ``results.json`` / ``results.md``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from dlc.errors import ConfigError, DataError
from dlc.eval.script_config import sequence_name
from dlc.io import KittiSequence
from dlc.loop.range_image import recorded_sensor_name
from dlc.markdown import markdown_table
from dlc.sim.config import suite_for_root
from dlc.slam.outputs import read_loops

REPO = Path(__file__).resolve().parents[2]


def run_script(name: str, args: Sequence[str], log: Path) -> None:
    """Run ``scripts/<name>.py args`` from the checkout; its output goes to ``log``.

    Raises:
        DataError: the script failed (names ``log`` and the last line of its output).
    """
    cmd = [sys.executable, str(REPO / "scripts" / f"{name}.py"), *args]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text(proc.stdout + proc.stderr)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["?"]
        raise DataError(log, f"{name} failed: {tail[0][:200]}")


def require_sequences(root: Path, sequences: Sequence[str], note: str = "") -> None:
    """Refuse test sequences missing under ``root``, naming the ``configs/suite`` option that
    writes them (``note`` is appended to the message).

    Raises:
        ConfigError: some of ``sequences`` have no folder under ``root/sequences``.
    """
    missing = [s for s in sequences if not (root / "sequences" / s).is_dir()]
    if missing:
        suite = suite_for_root(root)
        make = (f"python scripts/make_synthetic.py suite={suite}" if suite else
                "generate them (no configs/suite option writes there)")  # fmt: skip
        raise ConfigError(f"{root}/sequences lacks {missing}: {make}{note}")


def loop_eval_args(cfg: DictConfig, root: Path, sequences: Sequence[str], out: Path, *,
                   denoisers: Sequence[str] = ("none",),
                   extra: Sequence[str] = ()) -> list[str]:  # fmt: skip
    """eval_loop_closure's command line: ``cfg.loops`` on ``sequences`` with ``denoisers``,
    then ``extra`` and ``cfg.loop_eval_overrides`` (of a key given twice, the later wins)."""
    args = [f"dataset.root={root}", f"sequences=[{','.join(sequences)}]",
            f"loops=[{','.join(str(x) for x in cfg.loops)}]",
            f"denoisers=[{','.join(str(x) for x in denoisers)}]", "progress=false",
            f"out_dir={out}"]  # fmt: skip
    if cfg.lcnet_checkpoint:
        args.append(f"lcnet_checkpoint={Path(str(cfg.lcnet_checkpoint)).resolve()}")
    return [*args, *extra, *cfg.loop_eval_overrides]


def loop_eval(cfg: DictConfig, root: Path, sequences: list[str], out: Path) -> dict:
    """eval_loop_closure's ``results`` of ``cfg.loops`` on ``sequences`` (per-sensor
    thresholds)."""
    run_script("eval_loop_closure", loop_eval_args(cfg, root, sequences, out), out / "stdout.log")
    return json.loads((out / "results.json").read_text())["results"]


def slam_args(cfg: DictConfig, root: Path, sequence: str, out: Path,
              overrides: Sequence[str]) -> list[str]:  # fmt: skip
    """run_slam's command line: ``pipeline=full`` on ``root``'s ``sequence`` into ``out`` with
    ``overrides`` (and ``cfg.lcnet_checkpoint`` as LC-Net's weights when set)."""
    args = ["dataset=synthetic", f"dataset.root={root}", f"dataset.sequence='{sequence}'",
            "pipeline=full", f"out_dir={out}", "overwrite=true", "progress=false",
            "plots=false", *overrides]  # fmt: skip
    if cfg.lcnet_checkpoint:
        args.append(f"loop.checkpoint={Path(str(cfg.lcnet_checkpoint)).resolve()}")
    return args


def slam_loops(cfg: DictConfig, root: Path, sequence: str, out: Path) -> dict:
    """Accepted loops of a ``pipeline=full`` run and the farthest apart (ground truth, m)."""
    run_script("run_slam", slam_args(cfg, root, sequence, out, cfg.slam_overrides),
               out / "stdout.log")  # fmt: skip
    accepted = [r for r in read_loops(out / "loops.csv") if r.accepted]
    dists = [r.gt_distance_m for r in accepted if r.gt_distance_m is not None]
    far = [d for d in dists if d > float(cfg.targets.max_loop_distance_m)]
    return {"accepted": len(accepted), "max_distance_m": max(dists, default=0.0),
            "farther": len(far)}  # fmt: skip


def checks(per_sequence: Mapping[str, Mapping], targets: Mapping) -> list[dict]:
    """Pass / fail per test sequence and target (see the module docstring)."""
    out = []
    for s, r in per_sequence.items():
        who = f"{s} ({r['sensor']})"
        lc, sc = r["lcnet"], r["scancontext"]
        ratio = (lc.get("f1") or 0.0) / lc["f1_max"] if lc["f1_max"] else 0.0
        out += [
            {"sequence": who, "check": "LC-Net F1max", "value": lc["f1_max"],
             "target": f">= {targets.min_f1max}", "passed": lc["f1_max"] >= targets.min_f1max},
            {"sequence": who, "check": "LC-Net F1max above Scan Context's", "value": lc["f1_max"],
             "target": f"> {sc['f1_max']:.3f}", "passed": lc["f1_max"] > sc["f1_max"]},
            {"sequence": who, "check": "LC-Net F1 at the operating threshold / F1max",
             "value": ratio, "target": f">= {targets.min_f1_ratio}",
             "passed": ratio >= targets.min_f1_ratio},
        ]  # fmt: skip
        if "slam" in r:
            sl = r["slam"]
            out.append({"sequence": who, "check": "pipeline: accepted loops > "
                        f"{targets.max_loop_distance_m} m apart", "value": float(sl["farther"]),
                        "target": "0", "passed": sl["farther"] == 0})  # fmt: skip
    return out


def _f(x) -> str:
    return "n/a" if x is None else f"{x:.3f}"


def _recall(by_direction: Mapping, direction: str) -> str:
    """Recall@1 of one revisit direction, ``-`` when the sequence has none."""
    entry = by_direction.get(direction) or {}
    return _f(entry.get("recall_at_1")) if entry.get("loops") else "-"


def results_table(per_sequence: Mapping[str, Mapping]) -> str:
    """One row per test sequence: both detectors' F1max, LC-Net's P / R / F1 at its threshold
    and the pipeline's accepted loops."""
    header = ["sequence", "sensor", "validation", "LC-Net F1max", "LC-Net P / R / F1 @thr",
              "LC-Net R@1 same / opp.", "Scan Context F1max", "Scan Context F1 @thr",
              "pipeline loops accepted", "farthest [m]"]  # fmt: skip
    body = []
    for s, r in per_sequence.items():
        lc, sc, sl = r["lcnet"], r["scancontext"], r.get("slam", {})
        bd = lc.get("by_direction", {})
        body.append([
            s, r["sensor"], str(lc.get("val_sequence", "-")), _f(lc["f1_max"]),
            f"{_f(lc.get('precision'))} / {_f(lc.get('recall'))} / {_f(lc.get('f1'))}",
            f"{_recall(bd, 'same')} / {_recall(bd, 'opposite')}",
            _f(sc["f1_max"]), _f(sc.get("f1")), str(sl.get("accepted", "-")),
            f"{sl['max_distance_m']:.2f}" if sl else "-",
        ])  # fmt: skip
    return markdown_table(header, body)


def checks_table(results: Sequence[Mapping]) -> str:
    body = [[c["sequence"], c["check"], f"{c['value']:.3f}", c["target"],
             "PASS" if c["passed"] else "FAIL"] for c in results]  # fmt: skip
    return markdown_table(["sequence", "check", "value", "target", "result"], body)


def run(cfg: DictConfig) -> dict:
    """The checks of ``configs/bench_sensors.yaml``; returns what ``results.json`` holds."""
    root = Path(str(cfg.root)).resolve()
    sequences = [sequence_name(s) for s in cfg.sequences]
    require_sequences(root, sequences, " (and suite=sensors for the validation sequences)")
    if {"lcnet", "scancontext"} - {str(x) for x in cfg.loops}:
        raise ConfigError(f"loops={list(cfg.loops)} must hold lcnet and scancontext")
    out_dir = Path(str(cfg.out_dir)).resolve()
    print(f"loop-closure evaluation of {sequences} under {root} ...", flush=True)
    loops = loop_eval(cfg, root, sequences, out_dir / "loop_eval")
    per_sequence: dict[str, dict] = {}
    for s in sequences:
        per_sequence[s] = {"sensor": recorded_sensor_name(KittiSequence(root, s)) or "?",
                           **{m: loops[m][s] for m in ("lcnet", "scancontext")}}  # fmt: skip
        if cfg.slam:
            print(f"pipeline=full on {s} ...", flush=True)
            per_sequence[s]["slam"] = slam_loops(cfg, root, s, out_dir / "slam" / s)
    results = {"sequences": per_sequence, "checks": checks(per_sequence, cfg.targets),
               "config": OmegaConf.to_container(cfg, resolve=True)}  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(json.dumps(results, indent=2, default=float))
    text = "\n".join(["# Per-sensor loop-closure checks", "", results_table(per_sequence), "",
                      checks_table(results["checks"])])  # fmt: skip
    (out_dir / "results.md").write_text(text)
    print(text)
    passed = sum(c["passed"] for c in results["checks"])
    print(f"{passed}/{len(results['checks'])} checks pass; results in {out_dir}")
    return results
