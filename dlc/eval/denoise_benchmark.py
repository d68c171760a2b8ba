"""D-Net inference against the classical filters on one 20 k-point local map
(``scripts/bench_denoise.py``, ``configs/bench_denoise.yaml``).

In one process with torch threads set to ``threads``: D-Net ms and points/s (neighbour
sampling and network separately), SOR/ROR/DROR ms on the same cloud, the model's FLOPs per
point, this machine's fp32 matmul peak measured in the same run, and the efficiency ratio
achieved FLOP/s / peak (network forward). ``json`` writes the figures to a file.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from hydra.utils import to_absolute_path
from omegaconf import DictConfig


def matmul_peak(threads: int, n: int = 1024, reps: int = 20) -> float:
    """Best fp32 GEMM throughput (FLOP/s) over a few square sizes."""
    best = 0.0
    for size in (n, 2 * n):
        a, b = torch.randn(size, size), torch.randn(size, size)
        a @ b
        for _ in range(3):
            t = time.perf_counter()
            for _ in range(max(1, reps // (size // n) ** 3)):
                a @ b
            dt = (time.perf_counter() - t) / max(1, reps // (size // n) ** 3)
            best = max(best, 2 * size**3 / dt)
    return best


def benchmark_cloud(n: int, root: Path, seed: int = 0) -> tuple[np.ndarray, str]:
    """A 20 k-point local map: a keyframe map of the synthetic suite under ``root`` (0.2 m
    voxels) when it exists, else a generated street (ground, two facades, clutter) with a
    few outliers."""
    for seq in ("00", "10", "19"):
        if (root / "sequences" / seq / "velodyne").is_dir():
            from dlc.data.denoise_dataset import local_map_windows, sequence_local_map
            from dlc.geometry.voxel import voxel_downsample_indices
            from dlc.io import KittiSequence

            s = KittiSequence(root, seq)  # a keyframe local map as pipeline=full builds it
            windows = local_map_windows(s, keyframe_distance_m=2.0)
            pts, _, _ = sequence_local_map(s, *windows[min(len(windows) - 1, 10)])
            pts = pts[voxel_downsample_indices(pts, 0.2)]
            rng = np.random.default_rng(seed)
            return pts[rng.choice(len(pts), min(n, len(pts)), replace=False)], f"{root}/{seq}"
    rng = np.random.default_rng(seed)
    k = n // 4
    g = np.c_[rng.uniform(-30, 30, 2 * k), rng.uniform(-8, 8, 2 * k), np.full(2 * k, -1.7)]
    w = np.c_[rng.uniform(-30, 30, k), np.full(k, 8.0), rng.uniform(-1.7, 6, k)]
    w2 = w * [1, -1, 1]
    pts = np.r_[g, w, w2][:n]
    pts[: n // 50] *= rng.uniform(0.2, 0.9, (n // 50, 1))
    return np.c_[pts, rng.uniform(0, 1, n)].astype(np.float32), "generated street"


def time_dnet(model, pts: np.ndarray, chunk: int, reps: int, bf16: bool) -> dict:
    """D-Net ms: neighbour sampling once, the network's best of ``reps``; bf16 when asked."""
    t = time.perf_counter()
    nbrs = model.sample_neighbors(pts[:, :3], 0)
    t_nbr = time.perf_counter() - t
    model.predict(  # warm-up
        pts[:2048], chunk=chunk,
        neighbors=(nbrs[0][:2048] % 2048, nbrs[1][:2048] % 2048, nbrs[2][:2048]),
    )  # fmt: skip
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        out32 = model.predict(pts, chunk=chunk, neighbors=nbrs)
        times.append(time.perf_counter() - t)
    res = {"t_nbr": t_nbr, "t_net": min(times)}
    if bf16:
        t = time.perf_counter()
        out16 = model.predict(pts, chunk=chunk, neighbors=nbrs, dtype=torch.bfloat16)
        res["dnet_network_bf16_ms"] = 1e3 * (time.perf_counter() - t)
        res["bf16_outlier_agreement"] = float(np.mean((out16["logit"] > 0) == (out32["logit"] > 0)))
        res["bf16_max_disp_diff_m"] = float(np.abs(out16["disp"] - out32["disp"]).max())
    return res


def run(cfg: DictConfig) -> dict:
    """The benchmark of the module docstring; prints and returns the figures."""
    from dlc.denoise import DROR, ROR, SOR
    from dlc.denoise.dnet import DNetDenoiser
    from dlc.models import DenoiseNet

    torch.set_num_threads(int(cfg.threads))
    pts, source = benchmark_cloud(int(cfg.points), Path(to_absolute_path(cfg.root)))
    n = len(pts)
    if Path(cfg.checkpoint).is_file():
        model, src = DNetDenoiser(cfg.checkpoint).model, str(cfg.checkpoint)
    else:
        torch.manual_seed(0)
        model, src = DenoiseNet().eval(), "random weights (no checkpoint)"
    peak = matmul_peak(int(cfg.threads))
    timed = time_dnet(model, pts, int(cfg.chunk), int(cfg.reps), bool(cfg.bf16))
    t_nbr, t_net = timed.pop("t_nbr"), timed.pop("t_net")
    flops = model.flops_per_point()
    res = {
        "cloud": source, "points": n, "threads": int(cfg.threads), "checkpoint": src,
        "chunk": int(cfg.chunk), "flops_per_point": flops,
        "peak_gflops": peak / 1e9,
        "dnet_neighbors_ms": 1e3 * t_nbr,
        "dnet_network_ms": 1e3 * t_net,
        "dnet_total_ms": 1e3 * (t_nbr + t_net),
        "dnet_points_per_s": n / (t_nbr + t_net),
        "network_gflops": flops * n / t_net / 1e9,
        "efficiency": flops * n / t_net / peak,
        **timed,
    }  # fmt: skip
    for d in (SOR(), ROR(), DROR()):
        r = min((d(pts) for _ in range(int(cfg.reps))), key=lambda x: x.seconds)
        res[f"{d.name}_ms"] = 1e3 * r.seconds
    width = max(map(len, res))
    for k, v in res.items():
        print(f"{k:<{width}}  {v:.4g}" if isinstance(v, float) else f"{k:<{width}}  {v}")
    print(f"efficiency (network FLOP/s / fp32 matmul peak): {100 * res['efficiency']:.1f} %")
    if cfg.json:
        Path(cfg.json).write_text(json.dumps(res, indent=2))
    return res
