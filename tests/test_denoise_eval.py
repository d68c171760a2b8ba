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
    DISTANCE_KEYS,
    LabelMap,
    MeshDistance,
    chamfer,
    class_recall_table,
    class_removal,
    prf,
    removal_counts,
    summarize,
    summary_table,
)
from dlc.io.kitti import write_labels, write_scan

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


def test_removed_share_per_noise_class_by_hand():
    lm = LabelMap("dlc", {1: "ghost", 2: "outlier", 4: "weather"})
    labels = np.array([0, 1, 1, 1, 2, 0], np.uint32) | np.uint32(7 << 16)  # upper bits: ignored
    kept = np.array([True, False, True, True, False, False])
    got = class_removal(kept, labels, lm)
    assert got == {"ghost": [1, 3], "outlier": [1, 1], "weather": [0, 0]}
    base = {"tp": 0, "fp": 0, "fn": 0, "tn": 0, "n_points": 6, "n_kept": 3, "seconds": 0.0}
    s = summarize([{**base, "class_removed": got},
                   {**base, "class_removed": {"ghost": [3, 3], "outlier": [0, 1],
                                              "weather": [0, 0]}}])  # fmt: skip
    assert s["class_recall"] == {"ghost": 4 / 6, "outlier": 0.5, "weather": None}
    table = class_recall_table({"dnet": s})
    assert "| ghost removed [%] | outlier removed [%] | weather removed [%] |" in table
    assert "| dnet | 66.7 | 50.0 | n/a |" in table
    assert class_recall_table({"sor": summarize([base])}) is None  # records without classes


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
    assert s["real_kept"] == 1.0  # no real point removed
    assert (
        md.startswith("| method |")
        and "| sor | 1.000 | 0.500 | 0.667 | 100.0 | 10.00 | 2.00 | 80.0 | 1000.0 |" in md
    )
    # labels only (real data): the distances are absent, not 0
    labels_only = {k: v for k, v in rec.items() if k not in DISTANCE_KEYS}
    s = summarize([{**labels_only, "fp": 3, "tn": 3, "seconds": 0.001}])
    assert s["chamfer"] is None and s["mesh_dist"] is None and s["real_kept"] == 0.5
    assert "| ror | 1.000 | 0.500 | 0.667 | 50.0 | n/a | n/a | 80.0 |" in summary_table(
        {"ror": {**s, "precision": 1.0, "recall": 0.5, "f1": 2 / 3}}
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


def compose_eval(overrides: list[str]):
    """``configs/eval_denoise.yaml`` as Hydra composes it for the script."""
    from hydra import compose, initialize_config_dir

    from dlc.config_path import config_dir

    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        return compose("eval_denoise", overrides=overrides)


def test_labels_only_sequence_with_fewer_keyframes(tmp_path):
    """A labelled real-style sequence (no clean/, no mesh) with 1 keyframe map, 3 asked."""
    import shutil

    from dlc.eval.denoising import evaluate

    root = tmp_path / "real"
    write_tiny_sequence(root, "00", frames=6)  # keyframes at 0 and 2 m: one map (frames 1-4)
    shutil.rmtree(root / "sequences" / "00" / "clean")
    (root / "sequences" / "00" / "mesh.ply").unlink()
    out = tmp_path / "eval"
    cfg = compose_eval([f"dataset.root={root}", "sequences=[00]", "denoisers=[sor,none]",
                        f"out_dir={out}", "progress=false", "maps_per_sequence=3"])  # fmt: skip
    res = evaluate(cfg)
    assert (
        res["overall"]["sor"]["maps"] == 1 and "fewer than maps_per_sequence=3" in res["notes"][0]
    )
    sor, none = res["overall"]["sor"], res["overall"]["none"]
    assert sor["recall"] > 0.2 and sor["chamfer"] is None and sor["mesh_dist"] is None
    assert none["real_kept"] == 1.0 and none["recall"] == 0.0
    md = (out / "results.md").read_text()
    assert "fewer than maps_per_sequence=3" in md and "| n/a | n/a |" in md
    assert res["intensity_scale"] == {"00": 1.0}
    assert (out / "denoise.png").stat().st_size > 1000


def write_snow_scan(folder: Path, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A WADS-like labelled scan (0-255 intensities): a ground plane (40) and a wall of
    accumulated snow (111), with isolated falling snow (110) in the air."""
    rng = np.random.default_rng(seed)
    ground = np.c_[rng.uniform(-5, 5, (3000, 2)), np.full(3000, -1.7)]
    wall = np.c_[np.full(1500, 4.0), rng.uniform(-5, 5, 1500), rng.uniform(-1.7, 1.0, 1500)]
    snow = rng.uniform([-5, -5, -1.0], [5, 5, 3.0], (150, 3))
    xyz = np.r_[ground, wall, snow]
    pts = np.c_[xyz, rng.integers(0, 256, len(xyz))].astype(np.float32)
    labels = np.r_[np.full(3000, 40), np.full(1500, 111), np.full(150, 110)].astype(np.uint32)
    folder.mkdir(parents=True, exist_ok=True)
    write_scan(folder / "scan.bin", pts)
    write_labels(folder / "scan.label", labels)
    return pts, labels


def test_single_labelled_scan_in_a_folder(tmp_path):
    """dataset=generic: the scan is its own map, labels from scan.label, label_map=wads, and
    the 0-255 intensities divided by the inferred 255 (raw: kept)."""
    from dlc.eval.denoising import evaluate

    write_snow_scan(tmp_path / "snow")
    base = ["dataset=generic", f"dataset.path={tmp_path / 'snow'}", "label_map=wads",
            "denoisers=[ror,none]", "progress=false", "png=false", "voxel_m=0.01"]  # fmt: skip
    res = evaluate(compose_eval([*base, f"out_dir={tmp_path / 'auto'}"]))
    ror, none = res["overall"]["ror"], res["overall"]["none"]
    assert res["intensity_scale"] == {"snow": 255.0} and ror["maps"] == 1
    assert none["tp"] + none["fn"] == 150  # falling snow only: 111 is a real surface
    assert ror["recall"] > 0.8 and ror["real_kept"] > 0.9  # isolated flakes, dense surfaces
    assert ror["class_recall"] == {"falling snow": pytest.approx(ror["recall"])}
    assert none["class_recall"] == {"falling snow": 0.0}
    assert "| falling snow removed [%] |" in (tmp_path / "auto" / "results.md").read_text()
    raw = evaluate(compose_eval([*base, f"out_dir={tmp_path / 'raw'}", "intensity_scale=raw"]))
    assert raw["intensity_scale"] == {"snow": "raw"}


def test_eval_maps_intensity_and_missing_labels(tmp_path):
    from dlc.errors import DataError
    from dlc.eval.denoise_maps import intensity_scale, labelled_local_map, map_windows
    from dlc.io import GenericFolderSequence

    pts, labels = write_snow_scan(tmp_path / "snow")
    seq = GenericFolderSequence(tmp_path / "snow", intensity_scale="raw")  # the eval scales
    assert map_windows(seq, None, 2.0) == [(0, 1)]  # no poses: each scan alone
    scale = intensity_scale("auto", seq[0].points)
    got, lab, clean = labelled_local_map(seq, 0, 1, scale)
    assert scale == 255.0 and clean is None
    np.testing.assert_allclose(got[:, 3], pts[:, 3] / 255, rtol=1e-6)
    np.testing.assert_array_equal(lab, labels)
    raw, _, _ = labelled_local_map(seq, 0, 1, intensity_scale("raw", seq[0].points))
    np.testing.assert_array_equal(raw[:, 3], pts[:, 3])
    (tmp_path / "snow" / "scan.label").unlink()
    with pytest.raises(DataError, match="needs labels"):
        labelled_local_map(seq, 0, 1, scale)
