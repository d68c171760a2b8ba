"""Denoising metrics by hand, and scripts/eval_denoise.py end to end on a tiny dataset."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_denoise_data import write_tiny_sequence

from dlc.eval.denoise_metrics import (
    MeshDistance,
    chamfer,
    prf,
    removal_counts,
    summarize,
    summary_table,
)

REPO = Path(__file__).resolve().parents[1]


def test_counts_prf_chamfer_by_hand():
    kept = np.array([True, False, False, True])
    noise = np.array([False, True, False, True])
    c = removal_counts(kept, noise)
    assert c == {"tp": 1, "fp": 1, "fn": 1, "tn": 1}
    assert prf(c) == pytest.approx({"precision": 0.5, "recall": 0.5, "f1": 0.5})
    assert prf({"tp": 0, "fp": 0, "fn": 3})["f1"] == 0.0
    a = np.array([[0.0, 0, 0], [1, 0, 0]])
    b = np.array([[0.0, 0, 0]])
    got = chamfer(a, b)
    assert got["to_clean"] == pytest.approx(0.5) and got["from_clean"] == pytest.approx(0.0)
    assert got["chamfer"] == pytest.approx(0.25)
    assert np.isnan(chamfer(a[:0], b)["chamfer"])


def test_mesh_distance_plane():
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    md = MeshDistance(v, np.array([[0, 1, 2], [0, 2, 3]]))
    d = md(np.array([[0, 0, 0.5], [0.2, -0.3, -2.0], [3, 0, 0]]))
    np.testing.assert_allclose(d, [0.5, 2.0, 2.0], atol=1e-5)


def test_summary_and_table():
    rec = {"tp": 2, "fp": 0, "fn": 2, "tn": 6, "chamfer": 0.1, "to_clean": 0.1,
           "from_clean": 0.1, "mesh_dist": 0.02, "n_points": 10, "n_kept": 8}  # fmt: skip
    recs = [{**rec, "seconds": 0.001}] * 2  # 1e-4 s per point -> 1000 ms per 10k
    s = summarize(recs)
    assert s["precision"] == 1.0 and s["recall"] == 0.5 and s["ms_per_10k"] == pytest.approx(1000.0)
    md = summary_table({"sor": s})
    assert (
        md.startswith("| method |")
        and "| sor | 1.000 | 0.500 | 0.667 | 10.00 | 2.00 | 80.0 | 1000.0 |" in md
    )


@pytest.mark.slow
def test_eval_script_end_to_end(tmp_path):
    import torch

    from dlc.checkpoint import atomic_save
    from dlc.models import DenoiseNet

    root = tmp_path / "syn"
    write_tiny_sequence(root, "00", frames=6)
    torch.manual_seed(0)
    m = DenoiseNet(widths=[8, 16, 32], lstm_hidden=16, head=[16])
    ck = tmp_path / "d.pt"
    atomic_save({"model_name": "DenoiseNet", "model_config": m.config_dict(),
                 "model": m.state_dict()}, ck)  # fmt: skip
    out = tmp_path / "eval"
    cmd = [sys.executable, str(REPO / "scripts" / "eval_denoise.py"), f"dataset.root={root}",
           "denoisers=[dnet,sor,dror,none]", f"dnet_checkpoint={ck}", "sequences=[00]",
           "maps_per_sequence=1", f"out_dir={out}", "progress=false"]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                       env={**os.environ, "OMP_NUM_THREADS": "1"})  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    res = json.loads((out / "results.json").read_text())["overall"]
    assert set(res) == {"dnet", "sor", "dror", "none"}
    assert res["none"]["recall"] == 0.0 and res["none"]["kept_frac"] == 1.0
    assert res["sor"]["recall"] > 0.2  # the tiny set's outliers are isolated points
    # clean points lie on the mesh (+ 1 cm noise), noise does not: removing noise helps
    assert res["none"]["mesh_dist"] > res["sor"]["mesh_dist"]
    assert (out / "denoise.png").stat().st_size > 1000
    assert "| dnet |" in (out / "results.md").read_text()
    assert len((out / "records.jsonl").read_text().splitlines()) == 4
