"""scripts/bench_neighbors.py end to end at its smallest settings: a simulator map, two
methods, every task timed, and the report files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from dlc.geometry.neighbors import octree

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(not octree.available(), reason="native octree not built (make setup)")
def test_bench_neighbors_smallest_run(tmp_path):
    cmd = [sys.executable, str(REPO / "scripts/bench_neighbors.py"), "sizes=[3000]",
           "kitti=false", "dnet_e2e=false", "repeats=1", "threads=1", "methods=[octree,ckdtree]",
           "map.sensor.columns=256", "radius_max_queries=1000", f"out_dir={tmp_path}"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert out.returncode == 0, out.stderr[-2000:]
    report = json.loads((tmp_path / "results.json").read_text())
    (name, m), *rest = report["maps"].items()
    assert rest == [] and name == "synthetic HDL-64 local map 3 k" and m["points"] == 3000
    for method in ("octree", "ckdtree"):
        assert all(v > 0 for v in m["seconds"][method].values()), m["seconds"][method]
    assert m["scaled"]["ckdtree"] == ["c"]  # 3000 queries > radius_max_queries
    assert m["seconds"]["octree"]["a_search"] == m["seconds"]["octree"]["a"]  # one native pass
    assert m["speedups"]["a_vs_fastest"] == pytest.approx(
        m["seconds"]["ckdtree"]["a"] / m["seconds"]["octree"]["a"]
    )
    md = (tmp_path / "results.md").read_text()
    assert "| octree |" in md and "## Speed-ups of ours" in md


def test_bench_neighbors_names_the_methods_it_has(tmp_path):
    cmd = [sys.executable, str(REPO / "scripts/bench_neighbors.py"), "methods=[octree,pykdtree]",
           f"out_dir={tmp_path}"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode != 0 and "unknown methods ['pykdtree']" in out.stderr
