"""scripts/bench_neighbors.py end to end at its smallest settings: a simulator map, our octree
against every kd-tree peer (the pykdtree and nanoflann rows are the fastest it measures and must
stay in the table), every task timed, the report files; a missing peer names its install."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from scipy.spatial import cKDTree

from dlc.geometry.neighbors import octree

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts/bench_neighbors.py"
PEERS = ("pykdtree", "nanoflann")


def bench_module():
    spec = importlib.util.spec_from_file_location("bench_neighbors", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_default_table_has_the_fastest_kd_trees():
    methods = OmegaConf.load(REPO / "configs/bench_neighbors.yaml").methods
    assert {"octree", "ckdtree", *PEERS} <= set(methods)
    assert set(PEERS) <= set(bench_module().METHODS)


@pytest.mark.parametrize("peer", PEERS)
def test_peer_indices_agree_with_ckdtree(peer):
    bench = bench_module()
    index = {"pykdtree": bench.PyKDTreeIndex, "nanoflann": bench.NanoflannIndex}[peer]
    pts = np.random.default_rng(0).uniform(0, 1, (800, 3))
    idx, ref = index(pts), cKDTree(pts)
    d, i = idx.knn(pts[:50], 5)
    d_ref, _ = ref.query(pts[:50], 5)
    np.testing.assert_allclose(d, d_ref, atol=1e-9)
    d, i = idx._bounded_knn(pts[:50], 12, 0.1)
    d_ref, i_ref = ref.query(pts[:50], 12, distance_upper_bound=0.1)
    np.testing.assert_allclose(np.where(np.isinf(d), -1, d), np.where(np.isinf(d_ref), -1, d_ref))
    assert ((i == len(pts)) == (i_ref == len(pts))).all()
    picks = idx.sample_two_radii(pts[:50], (0.05, 0.1), (4, 4), 0)
    for r, p in zip((0.05, 0.1), picks, strict=True):  # inside the ball, or the nearest (itself)
        dist = np.linalg.norm(pts[p] - pts[:50, None], axis=2)
        assert ((dist <= r + 1e-12) | (p == np.arange(50)[:, None])).all()
    if peer == "nanoflann":
        got = idx.radius(pts[:20], 0.1)
        want = ref.query_ball_point(pts[:20], 0.1, return_sorted=True)
        assert all(sorted(g) == sorted(w) for g, w in zip(got, want, strict=True))


@pytest.mark.skipif(not octree.available(), reason="native octree not built (make setup)")
def test_bench_neighbors_smallest_run(tmp_path):
    cmd = [sys.executable, str(SCRIPT), "sizes=[3000]", "kitti=false", "dnet_e2e=true",
           "dnet_e2e_points=2000", "repeats=1", "threads=1",
           "methods=[octree,ckdtree,pykdtree,nanoflann]", "map.sensor.columns=256",
           "radius_max_queries=1000", f"out_dir={tmp_path}"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert out.returncode == 0, out.stderr[-2000:]
    report = json.loads((tmp_path / "results.json").read_text())
    (name, m), *rest = report["maps"].items()
    assert rest == [] and name == "synthetic HDL-64 local map 3 k" and m["points"] == 3000
    for method in ("octree", "ckdtree", "nanoflann"):
        assert all(v > 0 for v in m["seconds"][method].values()), m["seconds"][method]
    assert m["seconds"]["pykdtree"]["c"] is None  # pykdtree has no radius search
    assert all(m["seconds"]["pykdtree"][t] > 0 for t in ("build", "a", "a_search", "b"))
    assert m["scaled"]["ckdtree"] == ["c"]  # 3000 queries > radius_max_queries
    assert m["seconds"]["octree"]["a_search"] == m["seconds"]["octree"]["a"]  # one native pass
    peers = ("ckdtree", "pykdtree", "nanoflann")
    fastest = min(peers, key=lambda p: m["seconds"][p]["a"])
    assert m["fastest"]["a"] == fastest
    assert m["speedups"]["a_vs_fastest"] == pytest.approx(
        m["seconds"][fastest]["a"] / m["seconds"]["octree"]["a"]
    )
    search = min(peers, key=lambda p: m["seconds"][p]["a_search"])
    assert m["speedups"]["a_vs_fastest_search_only"] == pytest.approx(
        m["seconds"][search]["a_search"] / m["seconds"]["octree"]["a"]
    )
    e2e = report["dnet_end_to_end"]
    assert {"kdtree", "octree", *PEERS} <= set(e2e) and e2e["vs_fastest"]["peer"] != "octree"
    assert report["cpu_vector_isa"] == sorted(report["cpu_vector_isa"])
    md = (tmp_path / "results.md").read_text()
    for row in ("| octree |", "| pykdtree |", "| nanoflann |", "## Speed-ups of ours"):
        assert row in md
    assert "vector instruction sets (read at run time)" in md


def test_bench_neighbors_names_the_methods_it_has(tmp_path):
    cmd = [sys.executable, str(SCRIPT), "methods=[octree,flann9]", f"out_dir={tmp_path}"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode != 0 and "unknown methods ['flann9']" in out.stderr


def test_a_missing_peer_names_the_bench_extra(tmp_path):
    """pykdtree made unimportable: the run stops with the install command, not a table
    without its row."""
    argv = [str(SCRIPT), "sizes=[3000]", "kitti=false", "dnet_e2e=false", f"out_dir={tmp_path}"]
    code = ("import runpy, sys; sys.modules['pykdtree'] = None; "
            f"sys.argv = {argv!r}; runpy.run_path(sys.argv[0], run_name='__main__')")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, cwd=REPO)  # fmt: skip
    assert out.returncode == 2, out.stderr[-2000:]
    assert "method pykdtree needs pykdtree" in out.stderr
    assert "pip install -e .[bench]" in out.stderr
    assert not (tmp_path / "results.md").exists()
