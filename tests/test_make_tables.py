"""scripts/make_tables.py on two tiny runs: the right cells, their sources, skipped rows;
Table III's map-quality cells; the demo's command lines."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from map_fixtures import ABOVE, EXPECTED, NEAR, ON, rigid, trajectory, write_map, write_plane
from omegaconf import OmegaConf
from slam_fixtures import tiny_synthetic

from dlc.geometry.se3 import transform_points
from dlc.io import KittiSequence
from dlc.io.kitti import write_calib, write_poses, write_scan, write_times
from dlc.sim.generate import TR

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
        "odo_untimed": {"script": "run_slam", "overrides": ["pipeline=odometry", "sensor=vlp16"]},
    }
    cfg.tables = {
        "I": {"Ours": "odo", "KISS-ICP": "kiss"},
        "II": {"Ours": "odo"},
        "III": {
            "none": "odo",
            "ablation": "needs_ckpt",
            "later": "skipped",
            "again": "odo_untimed",
        },
    }
    loop_eval = tmp_path / "loop_eval"
    loop_eval.mkdir()
    (loop_eval / "table.md").write_text("| method | P 00 |\n|---|---|\n| LC-Net | 0.5 |\n")
    cfg.sensor = "vlp16"
    cfg.common_overrides = ["progress=false", f"odometry.replay_cache={tmp_path / 'odometry'}"]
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
        assert not metrics["odometry_replayed"]  # Table I's runs register every scan
    metrics_odo = json.loads((runs / "00" / "odo" / "metrics.json").read_text())
    # each run recorded what a later call must find unchanged to reuse it (dlc.eval.run_reuse)
    odo_inputs = json.loads((runs / "00" / "odo" / "inputs.json").read_text())
    assert str((REPO / "checkpoints" / "lc_net.pt").resolve()) in odo_inputs["weights"]
    assert json.loads((runs / "00" / "kiss" / "inputs.json").read_text())["weights"] == {}
    # outside Table I a run replays the odometry that Table I's run of the sequence saved
    replayed = json.loads((runs / "00" / "odo_untimed" / "metrics.json").read_text())
    assert replayed["odometry_replayed"] and replayed["ms_per_frame_median"] is None
    assert replayed["ate_rmse_m"] == metrics_odo["ate_rmse_m"]
    assert "needs checkpoints/none_such.pt" in text and "skipped (skip=skipped)" in text
    none_row = next(line for line in text.splitlines() if line.startswith("| none |"))
    assert none_row.endswith("| n/a | n/a |")  # pipeline=odometry writes no map.ply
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
    from dlc.eval.paper_tables import skip_entry

    demo = OmegaConf.load(config_dir() / "demo.yaml")
    assert list(demo.sequences) == ["80", "98"]  # the clear urban sequence and it in snow
    seq_list = "[80,98]"
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        tables = compose("make_tables", overrides=tables_overrides(demo, tmp_path, seq_list))
        loop = compose("eval_loop_closure", overrides=loop_eval_overrides(demo, tmp_path, seq_list))
        den = compose("eval_denoise", overrides=denoise_overrides(demo, tmp_path, seq_list, REPO))
    assert list(tables.sequences) == [80, 98]
    assert {k.split("@")[0] for k in tables.skip} <= set(tables.configs)
    # on the snowy 98 the runs the clear 80 already shows are skipped, Table III's filters run
    # there only: ten SLAM runs in all
    assert {"ours_wo_loop@98", "kiss_icp@98", "kiss_slam@98"} <= set(tables.skip)
    assert {"den_dror@80", "den_sor@80", "den_ror@80"} <= set(tables.skip)
    kept = {
        "80": ["ours_full", "ours_wo_denoising", "ours_wo_loop", "kiss_icp", "kiss_slam"],
        "98": ["ours_full", "ours_wo_denoising", "den_dror", "den_sor", "den_ror"],
    }
    assert not any(skip_entry(tables.skip, s, k) for s, names in kept.items() for k in names)
    runs = [
        (s, k)
        for s in ("80", "98")
        for k in tables.configs
        if k in {*kept["80"], *kept["98"]} and not skip_entry(tables.skip, s, k)
    ]
    assert len(runs) == 10
    # Table IV in full, on both sequences: each detector without and with the real-time D-Net
    assert list(loop.sequences) == [80, 98]
    assert list(loop.loops) == ["lcnet", "scancontext"] and list(loop.denoisers) == ["none", "dnet"]
    assert loop.out_dir == tables.loop_eval_dir == str((tmp_path / "runs/loop_closure").resolve())
    assert loop.val_sequence == "19" and loop.synthetic_val_root.endswith("synthetic_loop")
    assert list(den.denoisers) == ["dnet", "dnet_full", "sor", "ror", "dror", "none"]
    assert "den_dnet_full" in tables.skip  # the paper-size D-Net's SLAM run: make_tables
    present = {k for k, v in demo.ablations.items() if (REPO / v).is_file()}
    assert set(den.dnet_variants or {}) == present
    assert den.out_dir == str((tmp_path / "denoise").resolve())


def kitti_layout(root: Path, name: str, gt: np.ndarray, mesh: bool) -> KittiSequence:
    """A KITTI-layout sequence as the simulator writes it (camera-frame poses via its ``Tr``),
    one tiny scan per pose, with the plane mesh or without any (as real data)."""
    seq_dir = root / "sequences" / name
    (seq_dir / "velodyne").mkdir(parents=True)
    for i in range(len(gt)):
        write_scan(seq_dir / "velodyne" / f"{i:06d}.bin", np.ones((8, 4), np.float32))
    write_calib(seq_dir / "calib.txt", TR)
    write_times(seq_dir / "times.txt", np.arange(len(gt)) * 0.1)
    (root / "poses").mkdir(exist_ok=True)
    write_poses(root / "poses" / f"{name}.txt", gt, TR)
    if mesh:
        write_plane(seq_dir)
    return KittiSequence(root, name)


def test_table_three_map_quality_cells(tmp_path):
    """Table III's map noise / map-mesh cells from a run's map.ply and camera-frame poses
    (in a frame the alignment to ground truth undoes); n/a without map.ply or mesh.ply."""
    from dlc.eval.paper_tables import TABLE_III_COLUMNS, table_three

    gt = trajectory()
    seqs = {"00": kitti_layout(tmp_path / "data", "00", gt, mesh=True),
            "01": kitti_layout(tmp_path / "data", "01", gt, mesh=False)}  # fmt: skip
    est_T_world = rigid([5.0, 0.0, -40.0], [2.0, 1.0, -0.5])
    run = tmp_path / "runs" / "00" / "den_dror"
    write_map(run, transform_points(est_T_world, np.array(ON + NEAR + ABOVE)))
    write_poses(run / "poses_kitti.txt", est_T_world[None] @ gt, TR)  # as a run writes them
    no_map = tmp_path / "runs" / "00" / "no_map"
    no_map.mkdir(parents=True)
    metrics = {"ate_rmse_m": 0.0123, "t_err_pct": 0.5}
    runs = {"den_dror": run, "no_map": no_map}
    results = {(s, name): (path, None, metrics) for s in seqs for name, path in runs.items()}
    cfg = OmegaConf.create({"tables": {"III": {"DROR": "den_dror", "w/o map": "no_map"}}})
    table = table_three(cfg, ["00", "01"], results, seqs)
    assert table.header[1:5] == [f"{c} 00" for c in TABLE_III_COLUMNS]
    noise, mean_cm = f"{100 * EXPECTED[1]:.1f}", f"{100 * EXPECTED[2]:.1f}"  # 33.3 %, 36.7 cm
    assert table.rows[0] == ["DROR", "1.2", "0.50", noise, mean_cm, "1.2", "0.50", "n/a", "n/a"]
    assert table.rows[1] == ["w/o map", "1.2", "0.50", "n/a", "n/a", "1.2", "0.50", "n/a", "n/a"]
    assert table.sources[("DROR", "map noise [%] 00")] == str(run)
    assert table.sources[("DROR", "map-mesh [cm] 01")] == str(run)
    assert "0.3 m" in table.notes[-1] and "n/a without mesh.ply" in table.notes[-1]


def test_skip_entries_for_every_sequence_or_one():
    from dlc.eval.paper_tables import skip_entry

    skip = ["abl_no_geo", "kiss_slam@98"]
    assert skip_entry(skip, "80", "abl_no_geo") == "abl_no_geo"
    assert skip_entry(skip, "98", "kiss_slam") == "kiss_slam@98"
    assert skip_entry(skip, "80", "kiss_slam") is None


def test_runs_outside_table_one_run_in_parallel_table_one_alone(tmp_path, monkeypatch):
    """With parallel=2 the configurations without a timing column overlap; Table I's (its
    ms/frame) never share the machine with another run."""
    import threading
    import time

    import pytest

    from dlc.errors import ConfigError
    from dlc.eval import paper_tables

    spans, lock = {}, threading.Lock()

    def fake_run(cfg, scripts, sequence, name):
        start = time.perf_counter()
        time.sleep(0.2)
        out = tmp_path / sequence / name
        out.mkdir(parents=True)
        (out / "metrics.json").write_text(json.dumps({"status": "ok"}))
        with lock:
            spans[(sequence, name)] = (start, time.perf_counter())
        return out, None

    monkeypatch.setattr(paper_tables, "run_configuration", fake_run)
    cfg = OmegaConf.create({
        "parallel": 2,
        "configs": {n: {"script": "run_slam", "overrides": []} for n in "abcd"},
        "tables": {"I": {"A": "a"}, "II": {"A": "a"}, "III": {"B": "b", "C": "c", "D": "d"}},
    })  # fmt: skip
    results = paper_tables.collect_runs(cfg, REPO / "scripts", ["00", "01"])
    assert set(results) == {(s, n) for s in ("00", "01") for n in "abcd"}
    assert all(problem is None for _, problem, _ in results.values())

    def overlaps(x, y):
        return spans[x][0] < spans[y][1] and spans[y][0] < spans[x][1]

    for timed in [("00", "a"), ("01", "a")]:
        assert not any(overlaps(timed, other) for other in spans if other != timed)
    untimed = [job for job in spans if job[1] != "a"]
    assert any(overlaps(x, y) for x in untimed for y in untimed if x != y)
    cfg.parallel = 0
    with pytest.raises(ConfigError, match="parallel=0"):
        paper_tables.collect_runs(cfg, REPO / "scripts", ["00"])
