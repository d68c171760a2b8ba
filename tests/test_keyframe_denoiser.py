"""The single-scan operating point of D-Net (scripts/calibrate_keyframe_denoiser.py,
dlc.eval.keyframe_denoiser) and its use by eval_loop_closure's keyframes."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from test_loop_eval import _write_sequence

from dlc.checkpoint import load_checkpoint
from dlc.eval.keyframe_denoiser import choose
from dlc.eval.loop_closure import build_denoiser
from dlc.eval.script_config import compose_script

ROOT = Path(__file__).resolve().parents[1]
LITE = ROOT / "checkpoints" / "denoise_net_lite.pt"


def test_the_best_mean_wins_and_ties_take_the_smaller_offset():
    rows = [{"offset": 0.0, "mean": 0.90}, {"offset": 1.0, "mean": 0.95},
            {"offset": 2.0, "mean": 0.95}, {"offset": 3.0, "mean": 0.94}]  # fmt: skip
    assert choose(rows)["offset"] == 1.0


def test_loop_keyframes_are_cleaned_at_the_single_scan_operating_point():
    """eval_loop_closure's default denoiser_overrides load the shipped real-time D-Net at its
    single_scan threshold, above (keeping more than) its local-map one."""
    cfg = compose_script("eval_loop_closure", [])
    dnet = build_denoiser("dnet", cfg.denoiser_overrides.get("dnet"))
    ckpt = load_checkpoint(LITE)
    assert dnet.threshold == pytest.approx(ckpt["operating_points"]["single_scan"])
    assert dnet.threshold > ckpt["threshold"]
    assert build_denoiser("dnet").threshold == pytest.approx(ckpt["threshold"])


def test_calibration_end_to_end_writes_the_best_offset(tmp_path):
    """Two candidate offsets on a tiny sequence with revisits: every candidate is scored by a
    real eval_loop_closure run, the best mean is written into the checkpoint as its
    operating point, with the record, and the rewritten file loads."""
    _write_sequence(tmp_path, "00", seed=1)
    ckpt = tmp_path / "dnet.pt"
    shutil.copy(LITE, ckpt)
    out = tmp_path / "calib"
    cmd = [sys.executable, str(ROOT / "scripts" / "calibrate_keyframe_denoiser.py"),
           f"checkpoint={ckpt}", f"root={tmp_path}", "sequences=[00]", "offsets=[0,60]",
           "loops=[scancontext]", f"out_dir={out}",
           "loop_eval_overrides=['keyframes.min_distance=3.0','sensor=vlp16',"
           "'cache_dir=null']"]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    record = json.loads((out / "results.json").read_text())
    rows = record["candidates"]
    assert [r["offset"] for r in rows] == [0.0, 60.0]
    for r in rows:  # each candidate's own run
        run = json.loads((out / f"offset_{r['offset']:g}" / "results.json").read_text())
        assert r["f1max"]["00"] == run["results"]["scancontext+dnet"]["00"]["f1_max"]
    assert record["offset"] == choose(rows)["offset"]
    # each run's own command line builds D-Net at that candidate's threshold
    run_args = yaml.safe_load((out / "offset_60" / ".hydra" / "overrides.yaml").read_text())
    sub = compose_script("eval_loop_closure", run_args)
    built = build_denoiser("dnet", sub.denoiser_overrides.dnet)
    assert built.threshold == pytest.approx(rows[1]["threshold"])
    written = load_checkpoint(ckpt)
    base = load_checkpoint(LITE)["threshold"]
    assert written["threshold"] == base  # the map threshold stays
    assert written["operating_points"]["single_scan"] == pytest.approx(base + record["offset"])
    assert written["calibration"]["single_scan"]["sequences"] == ["00"]
    assert "(chosen)" in (out / "results.md").read_text()


def test_a_file_that_is_not_a_dnet_is_refused(tmp_path):
    cmd = [sys.executable, str(ROOT / "scripts" / "calibrate_keyframe_denoiser.py"),
           f"checkpoint={ROOT / 'checkpoints' / 'lc_net.pt'}", f"out_dir={tmp_path}"]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert res.returncode == 2 and "not an exported D-Net" in res.stderr
