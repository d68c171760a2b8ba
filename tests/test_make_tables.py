"""scripts/make_tables.py on two tiny runs: the right cells, their sources, skipped rows."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from omegaconf import OmegaConf
from slam_fixtures import tiny_synthetic

REPO = Path(__file__).resolve().parents[1]


def test_tables_from_two_tiny_runs(tmp_path_factory, tmp_path):
    root = tiny_synthetic(tmp_path_factory.getbasetemp())
    cfg = OmegaConf.load(REPO / "configs" / "make_tables.yaml")
    cfg.configs = {
        "odo": {"script": "run_slam", "overrides": ["pipeline=odometry", "sensor=vlp16"]},
        "kiss": {"script": "run_baseline", "overrides": ["method=kiss_icp"]},
        "needs_ckpt": {
            "script": "run_slam",
            "requires": "checkpoints/none_such.pt",
            "overrides": [],
        },  # fmt: skip
        "skipped": {"script": "run_slam", "overrides": ["pipeline=odometry"]},
    }
    cfg.tables = {
        "I": {"Ours": "odo", "KISS-ICP": "kiss"},
        "II": {"Ours": "odo"},
        "III": {"none": "odo", "ablation": "needs_ckpt", "later": "skipped"},
    }
    loop_eval = tmp_path / "loop_eval"
    loop_eval.mkdir()
    (loop_eval / "table.md").write_text("| method | P 00 |\n|---|---|\n| LC-Net | 0.5 |\n")
    cfg.sensor = "vlp16"
    (tmp_path / "conf").mkdir()
    OmegaConf.save(cfg, tmp_path / "conf" / "tables.yaml")
    runs, out = tmp_path / "runs", tmp_path / "summary"
    cmd = [sys.executable, str(REPO / "scripts" / "make_tables.py"),
           "--config-path", str(tmp_path / "conf"), "--config-name", "tables",
           f"dataset_root={root}", "sequences=[00]", f"runs_dir={runs}", f"out_dir={out}",
           f"loop_eval_dir={loop_eval}", "skip=[skipped]"]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "2", "MPLBACKEND": "Agg"}
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    text = (out / "tables.md").read_text()
    for name in ("odo", "kiss"):
        metrics = json.loads((runs / "00" / name / "metrics.json").read_text())
        assert metrics["status"] == "ok"
        label = {"odo": "Ours", "kiss": "KISS-ICP"}[name]
        ate_cm = f"{100 * metrics['ate_rmse_m']:.1f}"
        row = next(line for line in text.splitlines() if line.startswith(f"| {label} | 00 |"))
        assert ate_cm in row and f"{metrics['ms_per_frame_median']:.1f}" in row
    assert "needs checkpoints/none_such.pt" in text and "skipped (skip=skipped)" in text
    assert "| LC-Net | 0.5 |" in text
    cells = json.loads((out / "cells.json").read_text())
    table_one = next(v for k, v in cells.items() if k.startswith("Table I:"))
    assert table_one["Ours | ATE [cm]"] == str(runs / "00" / "odo")
    assert cells["Table IV"] == str(loop_eval)


def test_demo_hands_each_script_overrides_it_accepts(tmp_path):
    """The command lines the demo builds compose with the scripts' configs, method lists
    included (eval_loop_closure -> make_tables' Table IV, make_tables, eval_denoise)."""
    from hydra import compose, initialize_config_dir

    from dlc.config_path import config_dir
    from dlc.eval.demo import denoise_overrides, loop_eval_overrides, tables_overrides

    demo = OmegaConf.load(config_dir() / "demo.yaml")
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        tables = compose("make_tables", overrides=tables_overrides(demo, tmp_path, "[80]"))
        loop = compose("eval_loop_closure", overrides=loop_eval_overrides(demo, tmp_path, "[80]"))
        den = compose("eval_denoise", overrides=denoise_overrides(demo, tmp_path, "[80]", REPO))
    assert list(tables.sequences) == [80] and set(tables.skip) <= set(tables.configs)
    # Table IV in full: each detector without and with the real-time D-Net
    assert list(loop.loops) == ["lcnet", "scancontext"] and list(loop.denoisers) == ["none", "dnet"]
    assert loop.out_dir == tables.loop_eval_dir == str((tmp_path / "runs/loop_closure").resolve())
    assert loop.val_sequence == "19" and loop.synthetic_val_root.endswith("synthetic_loop")
    assert list(den.denoisers) == ["dnet", "dnet_full", "sor", "ror", "dror", "none"]
    assert "den_dnet_full" in tables.skip  # the paper-size D-Net's SLAM run: make_tables
    present = {k for k, v in demo.ablations.items() if (REPO / v).is_file()}
    assert set(den.dnet_variants or {}) == present
    assert den.out_dir == str((tmp_path / "denoise").resolve())
