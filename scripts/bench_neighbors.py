"""Neighbour-search benchmark: our octree against kd-trees and brute force (issue 7).

    python scripts/bench_neighbors.py                       # 20 k / 100 k / 500 k + KITTI
    python scripts/bench_neighbors.py sizes=[20000] kitti=false dnet_e2e=false

Data: synthetic HDL-64E-shaped local maps (64 beams, +2..-24.8 deg, 2000 columns, ray cast
with Open3D's RaycastingScene in a street of boxes, poles and cars; consecutive scans 1.2 m
apart merged into the last scan's frame, randomly thinned to the size) and the real KITTI 00
scans in ../shared/data (one scan, and four merged with the ground-truth poses) when present.

Tasks, every point of the map is a query: (a) Denoise-Net's two-scale sampling (k_small
within r_small and k_large within r_large, max_candidates nearest candidates: the values of
configs/train/denoise/model/dnet.yaml), (b) kNN with k=knn_k, (c) radius search with r=radius
(all neighbour lists; on at most radius_max_queries queries, scaled to all).
Methods: ours (native octree), scipy cKDTree (workers=threads), pykdtree (OpenMP threads),
Open3D KDTreeFlann (a per-query Python loop: run on a subset and scaled), open3d.core.nns,
brute force (torch.cdist in chunks, threads fixed; a subset of queries, scaled). For the
kd-trees, (a) is their bounded kNN + the shared numpy sampling step of dlc.geometry.neighbors;
the "search only" column is the kNN part alone, the conservative comparison.

Writes ``results.json`` and ``results.md`` (tables + ratios to ours) into the run dir.
"""

from __future__ import annotations

import os
import sys

_THREADS = next((a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("threads=")), "2")
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = _THREADS  # before numpy/torch/pykdtree load their thread pools

import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import hydra  # noqa: E402
import numpy as np  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.progress import Progress  # noqa: E402
from rich.table import Table  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dlc.geometry.neighbors import KDTreeIndex, build, sample_from_candidates  # noqa: E402

SHARED = ROOT.parent / "shared" / "data" / "kitti00_first16"
TASKS = ("build", "a", "a_search", "b", "c")
TASK_NAMES = {
    "build": "build",
    "a": "(a) two-scale sampling",
    "a_search": "(a) search part only",
    "b": "(b) kNN",
    "c": "(c) radius",
}


# ---------------------------------------------------------------------------------- data
def street_scene(rng: np.random.Generator):
    """A straight street: ground, facades of boxes both sides, parked cars, poles (metres)."""
    import open3d as o3d

    meshes = []

    def box(x0, y0, z0, sx, sy, sz):
        m = o3d.geometry.TriangleMesh.create_box(sx, sy, sz)
        m.translate((x0, y0, z0))
        meshes.append(m)

    box(-150, -60, -1.83, 300, 120, 0.1)  # ground, top at z = -1.73 (sensor height)
    for side in (-1, 1):
        x = -140.0
        while x < 140:
            length = rng.uniform(8, 25)
            depth = rng.uniform(8, 15)
            y0 = side * rng.uniform(9, 13)
            box(x, y0 if side > 0 else y0 - depth, -1.73, length - 1.0, depth, rng.uniform(6, 22))
            x += length
        for x in np.arange(-120, 120, rng.uniform(9, 14)):
            if rng.random() < 0.6:
                box(x, side * 6.5 - 0.9, -1.73, 4.2, 1.8, 1.5)  # car
            if rng.random() < 0.4:
                pole = o3d.geometry.TriangleMesh.create_cylinder(0.15, 6.0)
                pole.translate((x + 2, side * 8.0, 1.27))
                meshes.append(pole)
    scene = o3d.t.geometry.RaycastingScene()
    for m in meshes:
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(m))
    return scene


def hdl64_rays(columns: int = 2000) -> np.ndarray:
    """Unit directions of one HDL-64E sweep (64 beams, +2 .. -24.8 degrees)."""
    el = np.deg2rad(np.linspace(2.0, -24.8, 64))
    az = np.linspace(-np.pi, np.pi, columns, endpoint=False)
    e, a = np.meshgrid(el, az, indexing="ij")
    return np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], -1).reshape(-1, 3)


def hdl64_local_map(n_points: int, seed: int, step: float = 1.2) -> np.ndarray:
    """``float64 (n_points, 3)`` local map in the frame of its last scan (see module docs)."""
    import open3d as o3d

    rng = np.random.default_rng(seed)
    scene = street_scene(rng)
    dirs = hdl64_rays()
    clouds, total, i = [], 0, 0
    while total < n_points or i < 2:
        origin = np.array([-step * i, 0.0, 0.0])
        rays = np.hstack([np.broadcast_to(origin, dirs.shape), dirs]).astype(np.float32)
        t = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
        hit = np.isfinite(t) & (t < 120.0) & (t > 2.0)
        pts = origin + dirs[hit] * t[hit, None]
        pts += rng.normal(0, 0.01, pts.shape)  # range noise of a few cm
        clouds.append(pts)
        total += len(pts)
        i += 1
    cloud = np.concatenate(clouds)
    return cloud[rng.permutation(len(cloud))[:n_points]]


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


class Bench:
    """One method on one map: ``run(task) -> seconds`` (None when not supported)."""

    def __init__(self, name: str, pts: np.ndarray, cfg: DictConfig):
        self.name, self.pts, self.cfg = name, pts, cfg
        self.n = len(pts)
        self.radii = (float(cfg.dnet.r_small), float(cfg.dnet.r_large))
        self.ks = (int(cfg.dnet.k_small), int(cfg.dnet.k_large))
        self.cap = int(max(cfg.dnet.max_candidates, max(self.ks)))
        self.threads = int(cfg.threads)
        self.reps = int(cfg.repeats) if self.n <= 200_000 else 1
        self.scaled: set[str] = set()
        self.index = None

    def measure(self, task: str, fn: Callable[[np.ndarray], object], limit: int | None) -> float:
        q = self.pts
        if limit is not None and self.n > limit:
            q = self.pts[np.linspace(0, self.n - 1, limit).astype(np.int64)]
            self.scaled.add(task)
        t, _ = timed(lambda: fn(q), self.reps if len(q) == self.n else 1)
        return t * self.n / len(q)

    def run(self, task: str) -> float | None:
        return getattr(self, f"{self.name}_{task}", lambda: None)()

    # -- ours
    def octree_build(self):
        t, self.index = timed(lambda: build(self.pts, "octree", workers=self.threads), self.reps)
        return t

    def octree_a(self):
        idx, r, k, cap = self.index, self.radii, self.ks, self.cap
        self._a = self.measure("a", lambda q: idx.sample_two_radii(q, r, k, 0, cap), None)
        return self._a

    def octree_a_search(self):  # one native pass: the search is the whole task
        return self._a

    def octree_b(self):
        return self.measure("b", lambda q: self.index.knn(q, self.cfg.knn_k), None)

    def octree_c(self):
        lim = self.cfg.radius_max_queries
        return self.measure("c", lambda q: self.index.radius_csr(q, self.cfg.radius), lim)

    # -- scipy cKDTree (the interface's kdtree backend)
    def ckdtree_build(self):
        t, self.index = timed(lambda: KDTreeIndex(self.pts, workers=self.threads), self.reps)
        return t

    def ckdtree_a(self):
        idx, r, k, cap = self.index, self.radii, self.ks, self.cap
        return self.measure("a", lambda q: idx.sample_two_radii(q, r, k, 0, cap), None)

    def ckdtree_a_search(self):
        tree, cap, w = self.index.tree, self.cap, self.threads
        rl = max(self.radii)
        return self.measure(
            "a_search", lambda q: tree.query(q, cap, distance_upper_bound=rl, workers=w), None
        )

    def ckdtree_b(self):
        tree, k, w = self.index.tree, self.cfg.knn_k, self.threads
        return self.measure("b", lambda q: tree.query(q, k, workers=w), None)

    def ckdtree_c(self):
        tree, r, w = self.index.tree, self.cfg.radius, self.threads
        lim = self.cfg.radius_max_queries
        return self.measure("c", lambda q: tree.query_ball_point(q, r, workers=w), lim)

    # -- pykdtree (OpenMP, OMP_NUM_THREADS)
    def pykdtree_build(self):
        from pykdtree.kdtree import KDTree

        t, self.index = timed(lambda: KDTree(self.pts, leafsize=16), self.reps)
        return t

    def _pyk_query(self, q):
        return self.index.query(q, k=self.cap, distance_upper_bound=max(self.radii))

    def pykdtree_a(self):
        def run(q):
            d, i = self._pyk_query(q)
            rng = np.random.default_rng(0)
            return sample_knn_candidates(d, i, self.n, self.radii, self.ks, rng)

        return self.measure("a", run, None)

    def pykdtree_a_search(self):
        return self.measure("a_search", self._pyk_query, None)

    def pykdtree_b(self):
        return self.measure("b", lambda q: self.index.query(q, k=self.cfg.knn_k), None)

    # -- Open3D KDTreeFlann (per-query Python calls)
    def o3d_flann_build(self):
        import open3d as o3d

        def make():
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(self.pts))
            return o3d.geometry.KDTreeFlann(pc)

        t, self.index = timed(make, self.reps)
        return t

    def o3d_flann_a(self):
        lim, tree, rl, cap = self.cfg.o3d_flann_max_points, self.index, max(self.radii), self.cap

        def run(q):
            d = np.full((len(q), cap), np.inf)
            i = np.full((len(q), cap), self.n, dtype=np.int64)
            for j, p in enumerate(q):
                k, ii, dd = tree.search_hybrid_vector_3d(p, rl, cap)
                if k:
                    i[j, :k] = np.asarray(ii)
                    d[j, :k] = np.sqrt(np.asarray(dd))
            rng = np.random.default_rng(0)
            return sample_knn_candidates(d, i, self.n, self.radii, self.ks, rng)

        return self.measure("a", run, lim)

    def o3d_flann_a_search(self):
        lim, tree, rl, cap = self.cfg.o3d_flann_max_points, self.index, max(self.radii), self.cap
        return self.measure(
            "a_search", lambda q: [tree.search_hybrid_vector_3d(p, rl, cap) for p in q], lim
        )

    def o3d_flann_b(self):
        lim, tree, k = self.cfg.o3d_flann_max_points, self.index, self.cfg.knn_k
        return self.measure("b", lambda q: [tree.search_knn_vector_3d(p, k) for p in q], lim)

    def o3d_flann_c(self):
        lim = min(self.cfg.o3d_flann_max_points, self.cfg.radius_max_queries)
        tree, r = self.index, self.cfg.radius
        return self.measure("c", lambda q: [tree.search_radius_vector_3d(p, r) for p in q], lim)

    # -- open3d.core.nns
    def _o3d_nns(self, kind: str, **kw):
        import open3d.core as o3c

        nns = o3c.nns.NearestNeighborSearch(o3c.Tensor(self.pts))
        getattr(nns, f"{kind}_index")(**kw)
        return nns

    def o3d_nns_build(self):  # kNN index; the hybrid / radius indices are timed with a task
        t, self.index = timed(lambda: self._o3d_nns("knn"), self.reps)
        return t

    def o3d_nns_a(self):
        import open3d.core as o3c

        rl, cap = max(self.radii), self.cap

        def run(q):
            nns = self._o3d_nns("hybrid", radius=rl)
            i, d2, _ = nns.hybrid_search(o3c.Tensor(q), rl, cap)
            d = np.sqrt(np.maximum(d2.numpy(), 0))
            return sample_knn_candidates(
                d, i.numpy(), self.n, self.radii, self.ks, np.random.default_rng(0)
            )

        return self.measure("a", run, None)

    def o3d_nns_a_search(self):
        import open3d.core as o3c

        rl, cap = max(self.radii), self.cap

        def run(q):
            return self._o3d_nns("hybrid", radius=rl).hybrid_search(o3c.Tensor(q), rl, cap)

        return self.measure("a_search", run, None)

    def o3d_nns_b(self):
        import open3d.core as o3c

        k = self.cfg.knn_k
        return self.measure("b", lambda q: self.index.knn_search(o3c.Tensor(q), k), None)

    def o3d_nns_c(self):
        import open3d.core as o3c

        r = self.cfg.radius

        def run(q):
            return self._o3d_nns("fixed_radius", radius=r).fixed_radius_search(o3c.Tensor(q), r)

        return self.measure("c", run, self.cfg.radius_max_queries)

    # -- brute force: torch.cdist in chunks
    def brute_build(self):
        import torch

        t, self.index = timed(lambda: torch.from_numpy(self.pts), 1)
        return t

    def _chunks(self, q, fn, chunk: int = 1024):
        import torch

        with torch.no_grad():
            out = [fn(torch.from_numpy(q[s : s + chunk])) for s in range(0, len(q), chunk)]
        return out

    def brute_a(self):
        import torch

        pts, radii, ks = self.index, self.radii, self.ks
        gen = torch.Generator().manual_seed(0)

        def one(qc):
            d = torch.cdist(qc, pts)
            res = []
            for r, k in zip(radii, ks, strict=True):
                keys = torch.rand(d.shape, generator=gen, dtype=d.dtype)
                keys[d > r] = 2.0  # uniform inside the ball, outside last
                res.append(torch.topk(keys, k, largest=False).indices)
            return res

        return self.measure("a", lambda q: self._chunks(q, one), self.cfg.brute_queries)

    def brute_a_search(self):
        return None

    def brute_b(self):
        import torch

        pts, k = self.index, self.cfg.knn_k
        one = lambda qc: torch.topk(torch.cdist(qc, pts), k, largest=False)  # noqa: E731
        return self.measure("b", lambda q: self._chunks(q, one), self.cfg.brute_queries)

    def brute_c(self):
        import torch

        pts, r = self.index, self.cfg.radius
        one = lambda qc: torch.nonzero(torch.cdist(qc, pts) <= r)  # noqa: E731
        return self.measure("c", lambda q: self._chunks(q, one), self.cfg.brute_queries)


# ------------------------------------------------------------------------------ reporting
def fmt(t: float | None) -> str:
    if t is None:
        return "n/a"
    return f"{t * 1e3:.1f} ms" if t < 10 else f"{t:.1f} s"


def markdown_table(name: str, n: int, res: dict[str, dict], scaled: dict[str, set]) -> str:
    ours = res["octree"]
    lines = [f"### {name} ({n:,} points, every point a query)", ""]
    head = "| method | " + " | ".join(TASK_NAMES[t] for t in TASKS) + " |"
    lines += [head, "|" + "---|" * (len(TASKS) + 1)]
    for m, r in res.items():
        cells = []
        for t in TASKS:
            v = r.get(t)
            cell = fmt(v)
            if v is not None and m != "octree" and ours.get(t):
                cell += f" ({v / ours[t]:.1f}x)"
            if t in scaled.get(m, set()):
                cell += "*"
            cells.append(cell)
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines.append("")
    return "\n".join(lines)


def speedups(res: dict[str, dict]) -> dict[str, float]:
    ours = res["octree"]
    out = {}
    for t in ("a", "b", "c"):
        alts = [r[t] for m, r in res.items() if m not in ("octree", "brute") and r.get(t)]
        if alts and ours.get(t):
            out[f"{t}_vs_fastest"] = min(alts) / ours[t]
        if res.get("brute", {}).get(t) and ours.get(t):
            out[f"{t}_vs_brute"] = res["brute"][t] / ours[t]
    alts = [r.get("a_search") for m, r in res.items() if m not in ("octree", "brute")]
    alts = [a for a in alts if a]
    if alts and ours.get("a"):
        out["a_vs_fastest_search_only"] = min(alts) / ours["a"]
    return out


def dnet_end_to_end(cfg: DictConfig, pts: np.ndarray) -> dict[str, dict[str, float]]:
    """Denoise-Net ``predict`` on a map, with each backend (untrained weights: timing only)."""
    import torch

    from dlc.models import DenoiseNet, DenoiseNetConfig

    torch.set_num_threads(int(cfg.threads))
    xyz = pts.astype(np.float32)
    cloud = np.c_[xyz, np.zeros(len(xyz), np.float32)]
    out = {}
    for backend in ("kdtree", "octree"):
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


@hydra.main(config_path="../configs", config_name="bench_neighbors", version_base="1.3")
def main(cfg: DictConfig) -> None:
    import torch

    torch.set_num_threads(int(cfg.threads))
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    console = Console()
    maps: list[tuple[str, Callable[[], np.ndarray]]] = [
        (f"synthetic HDL-64 local map {n // 1000} k", lambda n=n: hdl64_local_map(n, cfg.seed))
        for n in cfg.sizes
    ]
    if cfg.kitti and SHARED.is_dir():
        for s in cfg.kitti_scans:
            maps.append((f"KITTI 00, {s} scan(s)", lambda s=s: kitti_local_map(s)))
    load = os.getloadavg()
    report = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "load_before": load,
        "threads": int(cfg.threads),
        "dnet": OmegaConf.to_container(cfg.dnet, resolve=True),
        "maps": {},
    }
    md = [
        "# Neighbour search benchmark (issue 7)",
        "",
        f"Threads: {cfg.threads}. Radii (a): {cfg.dnet.r_small} / {cfg.dnet.r_large} m, "
        f"k {cfg.dnet.k_small} / {cfg.dnet.k_large}, {cfg.dnet.max_candidates} nearest "
        f"candidates; (b) k={cfg.knn_k}; (c) r={cfg.radius} m. Best of {cfg.repeats} "
        "(1 above 200 k points). `(N.Nx)`: time relative to ours. `*`: measured on a subset "
        "of the queries and scaled to all of them. Load average before: "
        + ", ".join(f"{x:.2f}" for x in load)
        + f" on {os.cpu_count()} cores.",
        "",
    ]
    with Progress(console=console, transient=True) as bar:
        job = bar.add_task("benchmark", total=len(maps) * len(cfg.methods))
        for name, make in maps:
            pts = make()
            res, scaled = {}, {}
            for m in cfg.methods:
                bar.update(job, description=f"{name}: {m}")
                b = Bench(m, pts, cfg)
                res[m] = {t: b.run(t) for t in TASKS}
                scaled[m] = b.scaled
                bar.advance(job)
            report["maps"][name] = {
                "points": len(pts),
                "seconds": res,
                "scaled": {m: sorted(s) for m, s in scaled.items()},
                "speedups": speedups(res),
            }
            md.append(markdown_table(name, len(pts), res, scaled))
            table = Table(title=f"{name} ({len(pts):,} points)")
            table.add_column("method")
            for t in TASKS:
                table.add_column(TASK_NAMES[t], justify="right")
            for m, r in res.items():
                ratio = [
                    fmt(r[t])
                    + (f" {r[t] / res['octree'][t]:.1f}x" if r[t] and res["octree"][t] else "")
                    + ("*" if t in scaled[m] else "")
                    for t in TASKS
                ]
                table.add_row(m, *ratio)
            console.print(table)
            (out_dir / "results.json").write_text(json.dumps(report, indent=2))
    if cfg.dnet_e2e:
        pts = hdl64_local_map(int(cfg.dnet_e2e_points), cfg.seed)
        e2e = dnet_end_to_end(cfg, pts)
        report["dnet_end_to_end"] = {"points": len(pts), **e2e}
        md += [
            f"### Denoise-Net predict() end to end ({len(pts):,} points, synthetic map)",
            "",
            "| backend | neighbours | network | total |",
            "|---|---|---|---|",
        ]
        for backend, r in e2e.items():
            md.append(
                f"| {backend} | {fmt(r['neighbours_s'])} | {fmt(r['network_s'])} | "
                f"{fmt(r['total_s'])} |"
            )
        md.append("")
    report["load_after"] = os.getloadavg()
    md += ["## Speed-ups of ours", "", "| map | " + " | ".join(
        ["(a) vs fastest", "(a) vs fastest search-only", "(a) vs brute", "(b) vs fastest",
         "(c) vs fastest", "(c) vs brute"]) + " |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, r in report["maps"].items():
        s = r["speedups"]
        keys = ("a_vs_fastest", "a_vs_fastest_search_only", "a_vs_brute", "b_vs_fastest",
                "c_vs_fastest", "c_vs_brute")  # fmt: skip
        md.append(
            f"| {name} | " + " | ".join(f"{s[k]:.1f}x" if k in s else "n/a" for k in keys) + " |"
        )
    md += ["", f"Load average after: {', '.join(f'{x:.2f}' for x in report['load_after'])}", ""]
    (out_dir / "results.json").write_text(json.dumps(report, indent=2))
    (out_dir / "results.md").write_text("\n".join(md))
    console.print("\n".join(md[-(len(report["maps"]) + 6) :]))
    console.print(f"results: {out_dir / 'results.md'}")


if __name__ == "__main__":
    main()
