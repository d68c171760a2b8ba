"""Neighbour-search benchmark: our octree against kd-trees and brute force.

    python scripts/bench_neighbors.py                       # 20 k / 100 k / 500 k + KITTI
    python scripts/bench_neighbors.py sizes=[20000] kitti=false dnet_e2e=false

Data: synthetic HDL-64E local maps from the simulator (:func:`dlc.sim.local_map`: the noisy
sweeps of the ``map`` sequence config, urban scene, 64 beams at 2000 columns, merged into the
last sweep's frame and thinned to the size) and the real KITTI 00 scans in ../shared/data (one
scan, and four merged with the ground-truth poses) when present.

Tasks, every point of the map is a query: (a) Denoise-Net's two-scale sampling (k_small
within r_small and k_large within r_large, max_candidates nearest candidates: the values of
configs/train/denoise/model/dnet.yaml), (b) kNN with k=knn_k, (c) radius search with r=radius
(all neighbour lists; on at most radius_max_queries queries, scaled to all).
Methods: ours (native octree), scipy cKDTree (workers=threads), pykdtree (OpenMP threads),
nanoflann (through ``napf``, std::thread workers=threads), Open3D KDTreeFlann (a per-query
Python loop: run on a subset and scaled), open3d.core.nns, brute force (torch.cdist in chunks,
threads fixed; a subset of queries, scaled). pykdtree and napf are the ``bench`` extra of
pyproject.toml (``pip install -e .[bench]``, which ``make setup`` runs); a listed method whose
package is missing stops the run with that command instead of leaving its row out. For the
kd-trees, (a) is their bounded kNN + the shared numpy sampling step of dlc.geometry.neighbors
(the ``NeighborIndex`` interface); the "search only" column is the bounded kNN alone, the
conservative comparison. pykdtree has no radius search, so its (c) is n/a. OMP_NUM_THREADS and
friends are set to ``threads`` before torch, Open3D and pykdtree load (inside ``main``).

Writes ``results.json`` and ``results.md`` (tables, ratios to ours, the fastest kd-tree per
task, the CPU's vector instruction sets read at run time) into the run dir.
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.progress import Progress

from dlc.cli import script_main
from dlc.errors import ConfigError
from dlc.geometry.neighbors import (
    KDTreeIndex,
    NeighborIndex,
    build,
    register_backend,
    sample_from_candidates,
)
from dlc.markdown import markdown_table

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "kitti00_first16"
TASKS = ("build", "a", "a_search", "b", "c")
TASK_NAMES = {"build": "build", "a": "(a) two-scale sampling", "a_search": "(a) search part only",
              "b": "(b) kNN", "c": "(c) radius"}  # fmt: skip
#: methods whose package is the ``bench`` extra of pyproject.toml: name -> module
PEER_MODULES = {"pykdtree": "pykdtree.kdtree", "nanoflann": "napf"}
SPEEDUPS = {
    "a_vs_fastest": "(a) vs fastest",
    "a_vs_fastest_search_only": "(a) vs fastest search-only",
    "a_vs_brute": "(a) vs brute",
    "b_vs_fastest": "(b) vs fastest",
    "c_vs_fastest": "(c) vs fastest",
    "c_vs_brute": "(c) vs brute",
}


# ---------------------------------------------------------------------------------- data
def synthetic_map(cfg: DictConfig, n_points: int) -> np.ndarray:
    """``float64 (n_points, 3)`` simulator local map of the ``map`` config (see module docs)."""
    from dlc.sim import local_map

    sim = OmegaConf.to_container(cfg.map, resolve=True)
    return local_map(sim, n_points, int(sim.pop("max_frames")), threads=int(cfg.threads))


def kitti_local_map(n_scans: int) -> np.ndarray:
    """The first ``n_scans`` KITTI 00 scans merged into the frame of the last one."""
    from dlc.io.kitti import KittiSequence

    seq = KittiSequence(SHARED, "00")
    ref = np.linalg.inv(seq.poses[n_scans - 1])
    parts = []
    for i in range(n_scans):
        xyz = seq[i].points[:, :3].astype(np.float64)
        t = ref @ seq.poses[i]
        parts.append(xyz @ t[:3, :3].T + t[:3, 3])
    return np.concatenate(parts)


# ------------------------------------------------------------------------------- methods
def timed(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Best wall time (s) of ``repeats`` calls, and the last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def sample_knn_candidates(d, i, n, radii, ks, rng):
    """The shared numpy sampling step on (Q, C) bounded-kNN candidates (missing: i >= n)."""
    i = np.asarray(i, dtype=np.int64)
    d = np.asarray(d, dtype=np.float64)
    miss = (i < 0) | (i >= n)
    d = np.where(miss, np.inf, d)
    nearest = np.where(miss[:, 0], 0, i[:, 0])
    return [
        sample_from_candidates(i, d <= r, k, nearest, rng) for r, k in zip(radii, ks, strict=True)
    ]


Tasks = dict[str, tuple[Callable[[np.ndarray], object], int | None]]


class Bench:
    """One method on one map: :meth:`run` times the build and every task (seconds)."""

    def __init__(self, name: str, pts: np.ndarray, cfg: DictConfig):
        self.name, self.pts, self.cfg = name, pts, cfg
        self.n = len(pts)
        self.radii = (float(cfg.dnet.r_small), float(cfg.dnet.r_large))
        self.ks = (int(cfg.dnet.k_small), int(cfg.dnet.k_large))
        self.cap = int(max(cfg.dnet.max_candidates, max(self.ks)))
        self.threads = int(cfg.threads)
        self.reps = int(cfg.repeats) if self.n <= 200_000 else 1
        self.scaled: set[str] = set()

    def measure(self, task: str, fn: Callable[[np.ndarray], object], limit: int | None) -> float:
        """Best time of ``fn`` over all points as queries, or over ``limit`` of them, scaled."""
        q = self.pts
        if limit is not None and self.n > limit:
            q = self.pts[np.linspace(0, self.n - 1, limit).astype(np.int64)]
            self.scaled.add(task)
        t, _ = timed(lambda: fn(q), self.reps if len(q) == self.n else 1)
        return t * self.n / len(q)

    def run(self) -> dict[str, float | None]:
        """``{task: seconds}`` over :data:`TASKS` (None where the method has no such task)."""
        make, tasks = METHODS[self.name]
        t_build, index = timed(lambda: make(self), 1 if self.name == "brute" else self.reps)
        out: dict[str, float | None] = dict.fromkeys(TASKS)
        out["build"] = t_build
        for task, (fn, limit) in tasks(self, index).items():
            out[task] = self.measure(task, fn, limit)
        if self.name == "octree":  # one native pass: the search is the whole task
            out["a_search"] = out["a"]
        return out


def octree_tasks(b: Bench, idx) -> Tasks:
    r, k, cap = b.radii, b.ks, b.cap
    return {
        "a": (lambda q: idx.sample_two_radii(q, r, k, 0, cap), None),
        "b": (lambda q: idx.knn(q, b.cfg.knn_k), None),
        "c": (lambda q: idx.radius_csr(q, b.cfg.radius), b.cfg.radius_max_queries),
    }


def ckdtree_tasks(b: Bench, idx) -> Tasks:
    """scipy cKDTree, the interface's kdtree backend: (a) through it, the rest on its tree."""
    tree, w, cap, rl = idx.tree, b.threads, b.cap, max(b.radii)
    return {
        "a": (lambda q: idx.sample_two_radii(q, b.radii, b.ks, 0, cap), None),
        "a_search": (lambda q: tree.query(q, cap, distance_upper_bound=rl, workers=w), None),
        "b": (lambda q: tree.query(q, b.cfg.knn_k, workers=w), None),
        "c": (
            lambda q: tree.query_ball_point(q, b.cfg.radius, workers=w),
            b.cfg.radius_max_queries,
        ),  # fmt: skip
    }


class PyKDTreeIndex(NeighborIndex):
    """pykdtree behind the neighbour interface (its OpenMP pool: ``OMP_NUM_THREADS``)."""

    def __init__(self, points: np.ndarray, leafsize: int = 16):
        from pykdtree.kdtree import KDTree

        self.points = np.ascontiguousarray(points[:, :3], dtype=np.float64)
        self.tree = KDTree(self.points, leafsize=leafsize)

    def _query(self, queries: np.ndarray, k: int, bound: float | None):
        q = np.ascontiguousarray(queries[:, :3], dtype=np.float64)
        d, i = self.tree.query(q, k=k, distance_upper_bound=bound)
        return np.asarray(d).reshape(len(q), k), np.asarray(i, np.int64).reshape(len(q), k)

    def knn(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        return self._query(queries, self._knn_count(k), None)

    def _bounded_knn(self, queries: np.ndarray, k: int, r: float) -> tuple[np.ndarray, np.ndarray]:
        return self._query(queries, k, r)  # missing: inf and len(points), as the interface's


class NanoflannIndex(NeighborIndex):
    """nanoflann (the ``napf`` binding) behind the neighbour interface, ``workers`` threads.
    napf takes and returns squared distances; missing neighbours become inf / len(points)."""

    def __init__(self, points: np.ndarray, workers: int = 1, leaf_size: int = 10):
        import napf

        self.points = np.ascontiguousarray(points[:, :3], dtype=np.float64)
        self.workers, self.leaf_size = int(workers), int(leaf_size)
        self.tree = napf.KDT(self.points, metric=2, leaf_size=leaf_size, nthread=self.workers)

    def _make_subindex(self, points: np.ndarray) -> NeighborIndex:
        return NanoflannIndex(points, self.workers, self.leaf_size)

    def knn(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        d2, i = self.tree.knn_search(queries[:, :3], self._knn_count(k), self.workers)
        return np.sqrt(d2), np.asarray(i, np.int64)

    def _bounded_knn(self, queries: np.ndarray, k: int, r: float) -> tuple[np.ndarray, np.ndarray]:
        i, d2 = self.tree.rknn_search(queries[:, :3], r * r, k, self.workers)
        i, d2 = np.asarray(i, np.int64), np.asarray(d2)
        miss = (i >= len(self)) | (d2 < 0) | (d2 > r * r)  # napf fills the missing with -max
        return np.sqrt(np.where(miss, np.inf, d2)), np.where(miss, len(self), i)

    def radius(self, queries: np.ndarray, r: float) -> list[np.ndarray]:
        ids, _ = self.tree.radius_search(queries[:, :3], r * r, True, self.workers)
        return [np.asarray(x, dtype=np.int64) for x in ids]


def peer_tasks(b: Bench, idx: NeighborIndex) -> Tasks:
    """A kd-tree peer through the interface: (a) as the kdtree backend runs it, its bounded
    kNN alone as the search part, (b) kNN, (c) radius lists where the library has them."""
    cap, rl = b.cap, max(b.radii)
    tasks: Tasks = {
        "a": (lambda q: idx.sample_two_radii(q, b.radii, b.ks, 0, cap), None),
        "a_search": (lambda q: idx._bounded_knn(q, cap, rl), None),
        "b": (lambda q: idx.knn(q, b.cfg.knn_k), None),
    }
    if type(idx).radius is not NeighborIndex.radius:
        tasks["c"] = (lambda q: idx.radius(q, b.cfg.radius), b.cfg.radius_max_queries)
    return tasks


def o3d_flann_index(b: Bench):
    import open3d as o3d

    return o3d.geometry.KDTreeFlann(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(b.pts)))


def o3d_flann_tasks(b: Bench, tree) -> Tasks:
    """Open3D KDTreeFlann: per-query Python calls, on a subset of the queries."""
    lim, rl, cap, k, r = b.cfg.o3d_flann_max_points, max(b.radii), b.cap, b.cfg.knn_k, b.cfg.radius

    def sample(q):
        d = np.full((len(q), cap), np.inf)
        i = np.full((len(q), cap), b.n, dtype=np.int64)
        for j, p in enumerate(q):
            found, ii, dd = tree.search_hybrid_vector_3d(p, rl, cap)
            if found:
                i[j, :found] = np.asarray(ii)
                d[j, :found] = np.sqrt(np.asarray(dd))
        return sample_knn_candidates(d, i, b.n, b.radii, b.ks, np.random.default_rng(0))

    return {
        "a": (sample, lim),
        "a_search": (lambda q: [tree.search_hybrid_vector_3d(p, rl, cap) for p in q], lim),
        "b": (lambda q: [tree.search_knn_vector_3d(p, k) for p in q], lim),
        "c": (
            lambda q: [tree.search_radius_vector_3d(p, r) for p in q],
            min(lim, b.cfg.radius_max_queries),
        ),  # fmt: skip
    }


def o3d_nns(b: Bench, kind: str = "knn", **kw):
    """An ``open3d.core.nns`` index of the map (the kNN one is the build; the hybrid and radius
    indices are built inside the timed tasks)."""
    import open3d.core as o3c

    nns = o3c.nns.NearestNeighborSearch(o3c.Tensor(b.pts))
    getattr(nns, f"{kind}_index")(**kw)
    return nns


def o3d_nns_tasks(b: Bench, nns) -> Tasks:
    import open3d.core as o3c

    rl, cap, r = max(b.radii), b.cap, b.cfg.radius

    def search(q):
        return o3d_nns(b, "hybrid", radius=rl).hybrid_search(o3c.Tensor(q), rl, cap)

    def sample(q):
        i, d2, _ = search(q)
        d = np.sqrt(np.maximum(d2.numpy(), 0))
        return sample_knn_candidates(d, i.numpy(), b.n, b.radii, b.ks, np.random.default_rng(0))

    def radius(q):
        return o3d_nns(b, "fixed_radius", radius=r).fixed_radius_search(o3c.Tensor(q), r)

    return {
        "a": (sample, None),
        "a_search": (search, None),
        "b": (lambda q: nns.knn_search(o3c.Tensor(q), b.cfg.knn_k), None),
        "c": (radius, b.cfg.radius_max_queries),
    }


def brute_index(b: Bench):
    import torch

    return torch.from_numpy(b.pts)


def brute_tasks(b: Bench, pts) -> Tasks:
    """torch.cdist in chunks of 1024 queries, on a subset of the queries."""
    import torch

    gen = torch.Generator().manual_seed(0)

    def chunks(fn):
        def run(q):
            with torch.no_grad():
                return [fn(torch.from_numpy(q[s : s + 1024])) for s in range(0, len(q), 1024)]

        return run

    def sample(qc):
        d = torch.cdist(qc, pts)
        res = []
        for r, k in zip(b.radii, b.ks, strict=True):
            keys = torch.rand(d.shape, generator=gen, dtype=d.dtype)
            keys[d > r] = 2.0  # uniform inside the ball, outside last
            res.append(torch.topk(keys, k, largest=False).indices)
        return res

    lim = b.cfg.brute_queries
    return {
        "a": (chunks(sample), lim),
        "b": (chunks(lambda qc: torch.topk(torch.cdist(qc, pts), b.cfg.knn_k, largest=False)), lim),
        "c": (chunks(lambda qc: torch.nonzero(torch.cdist(qc, pts) <= b.cfg.radius)), lim),
    }


#: method name -> (index builder, its tasks)
METHODS: dict[str, tuple[Callable[[Bench], object], Callable[[Bench, object], Tasks]]] = {
    "octree": (lambda b: build(b.pts, "octree", workers=b.threads), octree_tasks),
    "ckdtree": (lambda b: KDTreeIndex(b.pts, workers=b.threads), ckdtree_tasks),
    "pykdtree": (lambda b: PyKDTreeIndex(b.pts), peer_tasks),
    "nanoflann": (lambda b: NanoflannIndex(b.pts, workers=b.threads), peer_tasks),
    "o3d_flann": (o3d_flann_index, o3d_flann_tasks),
    "o3d_nns": (o3d_nns, o3d_nns_tasks),
    "brute": (brute_index, brute_tasks),
}


# ------------------------------------------------------------------------------ reporting
def fmt(t: float | None) -> str:
    if t is None:
        return "n/a"
    return f"{t * 1e3:.1f} ms" if t < 10 else f"{t:.1f} s"


def cells(res: dict[str, dict], scaled: dict[str, set], method: str) -> list[str]:
    """Times of one method per task, with the ratio to ours and ``*`` where scaled."""
    ours, r = res["octree"], res[method]
    out = []
    for t in TASKS:
        cell = fmt(r.get(t))
        if r.get(t) is not None and method != "octree" and ours.get(t):
            cell += f" ({r[t] / ours[t]:.1f}x)"
        out.append(cell + ("*" if t in scaled.get(method, set()) else ""))
    return out


def map_markdown(name: str, n: int, res: dict[str, dict], scaled: dict[str, set]) -> str:
    rows = [[m, *cells(res, scaled, m)] for m in res]
    header = ["method", *(TASK_NAMES[t] for t in TASKS)]
    return f"### {name} ({n:,} points, every point a query)\n\n{markdown_table(header, rows)}"


def fastest_peers(res: dict[str, dict]) -> dict[str, str]:
    """The fastest method other than ours and brute force, per task (where one has it)."""
    out = {}
    for t in ("a", "a_search", "b", "c"):
        alts = {m: r[t] for m, r in res.items() if m not in ("octree", "brute") and r.get(t)}
        if alts:
            out[t] = min(alts, key=alts.get)
    return out


def speedups(res: dict[str, dict]) -> dict[str, float]:
    """Ours against the fastest peer (:func:`fastest_peers`) and brute force, as time ratios."""
    ours, peer = res["octree"], fastest_peers(res)
    out = {}
    for t in ("a", "b", "c"):
        if t in peer and ours.get(t):
            out[f"{t}_vs_fastest"] = res[peer[t]][t] / ours[t]
        if res.get("brute", {}).get(t) and ours.get(t):
            out[f"{t}_vs_brute"] = res["brute"][t] / ours[t]
    if "a_search" in peer and ours.get("a"):
        out["a_vs_fastest_search_only"] = res[peer["a_search"]]["a_search"] / ours["a"]
    return out


def speedup_markdown(maps: dict[str, dict]) -> str:
    def cell(r: dict, key: str) -> str:
        if key not in r["speedups"]:
            return "n/a"
        task = key.split("_vs_")[0] + ("_search" if key.endswith("search_only") else "")
        peer = r["fastest"].get(task) if "fastest" in key else None
        return f"{r['speedups'][key]:.1f}x" + (f" ({peer})" if peer else "")

    rows = [[name, *(cell(r, k) for k in SPEEDUPS)] for name, r in maps.items()]
    return (
        "## Speed-ups of ours\n\nTime of the fastest peer (named) or of brute force over ours.\n\n"
        + markdown_table(["map", *SPEEDUPS.values()], rows)
    )


def dnet_end_to_end(cfg: DictConfig, pts: np.ndarray) -> dict[str, dict[str, float]]:
    """Denoise-Net ``predict`` on a map, with each backend (untrained weights: timing only):
    the kdtree and octree backends, and each kd-tree peer in ``methods``, registered as a
    backend for this run. One untimed pass first, so that no backend pays torch's warm-up."""
    import torch

    from dlc.models import DenoiseNet, DenoiseNetConfig

    register_backend("pykdtree", PyKDTreeIndex)
    register_backend("nanoflann", functools.partial(NanoflannIndex, workers=int(cfg.threads)))
    xyz = pts.astype(np.float32)
    cloud = np.c_[xyz, np.zeros(len(xyz), np.float32)]
    out = {}
    backends = ("kdtree", "octree", *(m for m in cfg.methods if m in PEER_MODULES))
    for backend in (backends[0], *backends):
        model_cfg = DenoiseNetConfig.from_any(
            {**OmegaConf.to_container(cfg.dnet, resolve=True), "backend": backend}
        )
        torch.manual_seed(0)
        net = DenoiseNet(model_cfg)
        t0 = time.perf_counter()
        nb = net.sample_neighbors(xyz, 0)
        t_nb = time.perf_counter() - t0
        t0 = time.perf_counter()
        net.predict(cloud, neighbors=nb)
        t_net = time.perf_counter() - t0
        out[backend] = {"neighbours_s": t_nb, "network_s": t_net, "total_s": t_nb + t_net}
    return out


def e2e_vs_fastest(e2e: dict[str, dict[str, float]]) -> dict[str, float | str]:
    """Ours end to end against the other backend with the fastest neighbour sampling (the
    network's part is the same for all): that backend and the time ratios."""
    peer = min((b for b in e2e if b != "octree"), key=lambda b: e2e[b]["neighbours_s"])
    ours = e2e["octree"]
    return {"peer": peer, "neighbours": e2e[peer]["neighbours_s"] / ours["neighbours_s"],
            "total": e2e[peer]["total_s"] / ours["total_s"]}  # fmt: skip


def e2e_markdown(n: int, e2e: dict[str, dict[str, float]]) -> str:
    rows = [
        [b, *(fmt(r[k]) for k in ("neighbours_s", "network_s", "total_s"))] for b, r in e2e.items()
    ]
    table = markdown_table(["backend", "neighbours", "network", "total"], rows)
    vs = e2e_vs_fastest(e2e)
    return (
        f"### Denoise-Net predict() end to end ({n:,} points, synthetic map)\n\n{table}\n"
        f"Ours against the fastest other neighbour sampling ({vs['peer']}): neighbours "
        f"{vs['neighbours']:.1f}x, total {vs['total']:.1f}x.\n"
    )


def require_peers(methods) -> None:
    """Stop, naming the install command, when a listed kd-tree peer's package is missing."""
    for m in methods:
        if m in PEER_MODULES:
            try:
                importlib.import_module(PEER_MODULES[m])
            except ImportError as err:
                raise ConfigError(
                    f"method {m} needs {PEER_MODULES[m].split('.')[0]}, which is not installed "
                    f"({err}): pip install -e .[bench] (make setup installs it), or leave it "
                    "out of methods="
                ) from err


# ----------------------------------------------------------------------------------- main
def map_sources(cfg: DictConfig) -> list[tuple[str, Callable[[], np.ndarray]]]:
    """``(title, loader)`` of every map to benchmark: the synthetic sizes, then KITTI."""
    unknown = sorted(set(cfg.methods) - set(METHODS))
    if unknown:
        raise ConfigError(f"unknown methods {unknown}; available: {sorted(METHODS)}")
    maps = [
        (f"synthetic HDL-64 local map {n // 1000} k", lambda n=n: synthetic_map(cfg, int(n)))
        for n in cfg.sizes
    ]
    if cfg.kitti and SHARED.is_dir():
        maps += [
            (f"KITTI 00, {s} scan(s)", lambda s=s: kitti_local_map(s)) for s in cfg.kitti_scans
        ]
    return maps


def bench_map(cfg: DictConfig, name: str, pts: np.ndarray, bar: Progress, job) -> dict:
    """Every method on one map: seconds per task, the scaled tasks, the fastest peer per task
    and the speed-ups."""
    res, scaled = {}, {}
    for m in cfg.methods:
        bar.update(job, description=f"{name}: {m}")
        b = Bench(m, pts, cfg)
        res[m] = b.run()
        scaled[m] = b.scaled
        bar.advance(job)
    return {"points": len(pts), "seconds": res, "scaled": scaled,
            "fastest": fastest_peers(res), "speedups": speedups(res)}  # fmt: skip


def preamble(cfg: DictConfig, report: dict) -> str:
    load = report["load_before"]
    return (
        "# Neighbour search benchmark\n\n"
        f"CPU: {report['machine']}; vector instruction sets (read at run time): "
        f"{', '.join(report['cpu_vector_isa']) or 'none reported'}.\n\n"
        f"Threads: {cfg.threads}. Radii (a): {cfg.dnet.r_small} / {cfg.dnet.r_large} m, "
        f"k {cfg.dnet.k_small} / {cfg.dnet.k_large}, {cfg.dnet.max_candidates} nearest "
        f"candidates; (b) k={cfg.knn_k}; (c) r={cfg.radius} m. Best of {cfg.repeats} "
        "(1 above 200 k points). `(N.Nx)`: time relative to ours. `*`: measured on a subset "
        "of the queries and scaled to all of them. Load average before: "
        + ", ".join(f"{x:.2f}" for x in load)
        + f" on {os.cpu_count()} cores.\n"
    )


def main(cfg: DictConfig) -> None:
    """Run every method on every map source; write ``results.json`` / ``results.md``."""
    maps = map_sources(cfg)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(cfg.threads)  # torch, Open3D, pykdtree load below, with these pools
    require_peers(cfg.methods)
    import torch

    from dlc.device import cpu_model, vector_isa

    torch.set_num_threads(int(cfg.threads))
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    console = Console(soft_wrap=True)
    report = {
        "machine": f"{cpu_model() or platform.machine()}, {os.cpu_count()} cores",
        "cpu_vector_isa": vector_isa(),
        "load_before": os.getloadavg(),
        "threads": int(cfg.threads),
        "dnet": OmegaConf.to_container(cfg.dnet, resolve=True),
        "maps": {},
    }
    md = [preamble(cfg, report)]
    with Progress(console=console, transient=True) as bar:
        job = bar.add_task("benchmark", total=len(maps) * len(cfg.methods))
        for name, make in maps:
            pts = make()
            r = bench_map(cfg, name, pts, bar, job)
            md.append(map_markdown(name, len(pts), r["seconds"], r["scaled"]))
            console.print(md[-1], highlight=False)
            report["maps"][name] = {**r, "scaled": {m: sorted(s) for m, s in r["scaled"].items()}}
            (out_dir / "results.json").write_text(json.dumps(report, indent=2))
    if cfg.dnet_e2e:
        pts = synthetic_map(cfg, int(cfg.dnet_e2e_points))
        e2e = dnet_end_to_end(cfg, pts)
        report["dnet_end_to_end"] = {"points": len(pts), **e2e, "vs_fastest": e2e_vs_fastest(e2e)}
        md.append(e2e_markdown(len(pts), e2e))
    report["load_after"] = os.getloadavg()
    md.append(speedup_markdown(report["maps"]))
    md.append(f"Load average after: {', '.join(f'{x:.2f}' for x in report['load_after'])}\n")
    (out_dir / "results.json").write_text(json.dumps(report, indent=2))
    (out_dir / "results.md").write_text("\n".join(md))
    console.print(md[-2] + md[-1])
    console.print(f"results: {out_dir / 'results.md'}")


if __name__ == "__main__":
    script_main("bench_neighbors", main)
