"""D-Net variants side by side: cost against accuracy (``scripts/bench_denoise.py``,
``configs/bench_denoise.yaml``).

In one process, torch threads set to ``threads``, for every D-Net of ``checkpoints``
and every runtime / precision of ``modes`` (eager torch or ONNX Runtime; bf16 only where the
CPU computes it natively, :mod:`dlc.device`):

- on one 20 k-point keyframe map: neighbour-sampling and network ms, points per second,
  FLOP per point, achieved network FLOP/s against this machine's fp32 matmul peak measured
  in the same run;
- ms per keyframe on the real KITTI keyframe local maps (``real_kitti``, as ``pipeline=full``
  cuts them; skipped when the folder is absent);
- precision / recall / F1 of the removed points on labelled keyframe maps of the synthetic
  test suite (``f1``), at each checkpoint's calibrated threshold.

SOR / ROR / DROR (shipped defaults) are timed and scored on the same clouds. Results:
``results.json``, ``results.md`` and ``accuracy_vs_cost.png`` (F1 against ms per 10 k points)
under ``out_dir``.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from dlc.denoise.base import Denoiser
from dlc.device import cpu_flags, native_bf16
from dlc.errors import ConfigError
from dlc.markdown import markdown_table

log = logging.getLogger(__name__)


def matmul_peak(threads: int, n: int = 1024, reps: int = 20) -> float:
    """Best fp32 GEMM throughput (FLOP/s) over a few square sizes."""
    torch.set_num_threads(threads)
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


def time_dnet(denoiser, pts: np.ndarray, reps: int) -> dict:
    """D-Net ms on ``pts``: neighbour sampling once, the network's best of ``reps`` in the
    denoiser's runtime, precision and chunking (after one warm-up call)."""
    t = time.perf_counter()
    nbrs = denoiser.model.sample_neighbors(pts[:, :3], 0)
    t_nbr = time.perf_counter() - t
    denoiser.network(pts, nbrs)  # warm-up
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        denoiser.network(pts, nbrs)
        times.append(time.perf_counter() - t)
    return {"neighbors_ms": 1e3 * t_nbr, "network_ms": 1e3 * min(times)}


def _f1_maps(cfg: DictConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    """Labelled keyframe maps of the synthetic test suite (``cfg.f1``); [] when absent."""
    from dlc.eval.denoise_metrics import LabelMap
    from dlc.eval.denoising import local_maps, sequence_plans

    root = Path(cfg.dataset.root)
    f1 = cfg.f1
    seqs = [s for s in f1.sequences if (root / "sequences" / str(s) / "labels").is_dir()]
    if not seqs:
        log.warning("no labelled sequences under %s: F1 skipped", root)
        return []
    plan_cfg = OmegaConf.create({
        "dataset": OmegaConf.to_container(cfg.dataset), "sequences": seqs,
        "maps_per_sequence": f1.maps_per_sequence, "window": None,
        "keyframe_distance_m": f1.keyframe_distance_m, "voxel_m": f1.voxel_m,
        "intensity_scale": "auto", "mesh": False,
    })  # fmt: skip
    label_map = LabelMap.from_config(cfg.label_map)
    plans, _ = sequence_plans(plan_cfg)
    return [(m.points, label_map.is_noise(m.labels)) for m in local_maps(plans, plan_cfg)]


def _kitti_maps(cfg: DictConfig) -> list[np.ndarray]:
    """The real KITTI keyframe local maps (``cfg.real_kitti``); [] when the folder is absent."""
    from dlc.eval.real_checks import kitti_clouds

    folder = Path(cfg.real_kitti.folder)
    if not (folder / "sequences").is_dir():
        log.warning("%s not found: the real KITTI timing is skipped", folder)
        return []
    clouds, _ = kitti_clouds(folder, cfg.real_kitti, cfg.real_kitti.keyframes)
    return [m for m, _ in clouds["local maps"]]


def build_variants(cfg: DictConfig) -> dict[str, Denoiser]:
    """``label runtime/precision`` -> D-Net denoiser for every checkpoint x mode of the config
    (labels as :func:`dlc.eval.real_checks.checkpoint_labels` gives them); bf16 modes only
    where the CPU computes bf16 natively."""
    from dlc.denoise.dnet import DNetDenoiser
    from dlc.eval.real_checks import checkpoint_labels

    out = {}
    bf16_ok = native_bf16(torch.device("cpu"))
    for label, ckpt in checkpoint_labels(list(cfg.checkpoints or [])).items():
        if not Path(ckpt).is_file():
            raise ConfigError(f"checkpoints: {ckpt}: no such checkpoint")
        for mode in cfg.modes:
            runtime, _, precision = str(mode).partition("/")
            if precision == "bf16" and not bf16_ok:
                log.warning(
                    "%s skipped: this CPU has no native bf16 (avx512_bf16 / amx_bf16)", mode
                )
                continue
            out[f"{label} {mode}"] = DNetDenoiser(
                ckpt, chunk=int(cfg.chunk), precision=precision or "fp32", runtime=runtime,
                backend=cfg.backend, device="cpu",
            )  # fmt: skip
    if not out:
        raise ConfigError("checkpoints: give at least one D-Net checkpoint")
    return out


def score(denoiser: Denoiser, clouds) -> dict:
    """Pooled precision / recall / F1 of the removed points and ms per 10 k points."""
    from dlc.eval.real_checks import score_clouds

    return score_clouds(denoiser, clouds) if clouds else {}


def _row(name: str, res: dict) -> list[str]:
    def f(key: str, fmt: str) -> str:
        return format(res[key], fmt) if res.get(key) is not None else "n/a"

    return [name, f("flops_per_point", ",d"), f("points_per_s", ",.0f"), f("total_ms", ".1f"),
            f("kitti_ms_per_keyframe", ".1f"), f("precision", ".3f"), f("recall", ".3f"),
            f("f1", ".3f")]  # fmt: skip


def results_table(results: dict) -> str:
    """Markdown table of every variant and classical filter."""
    header = ["method", "FLOP / point", "points / s", "ms (20 k map)", "ms / real KITTI keyframe",
              "precision", "recall", "F1"]  # fmt: skip
    rows = [_row(n, r) for n, r in results["methods"].items()]
    return markdown_table(header, rows, "lrrrrrrr")


def plot(results: dict, path: Path) -> None:
    """F1 against ms per 10 k points (log scale): D-Net variants and the classical filters."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=120)
    markers = "os^Dv<>pPX*h"
    for i, (name, r) in enumerate(results["methods"].items()):
        if r.get("f1") is None:
            continue
        x = 1e4 * r["total_ms"] / results["points"]
        dnet = r.get("flops_per_point") is not None
        ax.scatter(x, r["f1"], s=45, marker=markers[i % len(markers)], label=name,
                   c=None if dnet else "tab:gray")  # fmt: skip
    ax.set_xscale("log")
    ax.set_xlabel("ms per 10 k points (log)")
    ax.set_ylabel("F1 of removed points (synthetic test maps)")
    ax.set_title(f"accuracy against cost, {results['threads']} threads")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=7, frameon=False)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run(cfg: DictConfig) -> dict:
    """The benchmark of the module docstring; prints the table, writes the files."""
    from dlc.denoise import DROR, ROR, SOR

    threads = int(cfg.threads)
    torch.set_num_threads(threads)
    out_dir = Path(cfg.out_dir).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    pts, source = benchmark_cloud(int(cfg.points), Path(cfg.dataset.root))
    n = len(pts)
    variants = build_variants(cfg)
    f1_maps, kitti_maps = _f1_maps(cfg), _kitti_maps(cfg)
    peak = matmul_peak(threads)
    flags = sorted(f for f in cpu_flags() if f.startswith(("avx512", "amx", "avx2")))
    results = {"cloud": source, "points": n, "threads": threads, "chunk": int(cfg.chunk),
               "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
               "cpu_flags": flags, "peak_gflops": peak / 1e9, "f1_maps": len(f1_maps),
               "kitti_maps": len(kitti_maps), "methods": {}}  # fmt: skip
    methods: dict[str, Denoiser] = {**variants, "sor": SOR(), "ror": ROR(), "dror": DROR()}
    for name, den in methods.items():
        if name in variants:
            res = time_dnet(den, pts, int(cfg.reps))
            res["total_ms"] = res["neighbors_ms"] + res["network_ms"]
            flops = den.model.flops_per_point()
            res.update(flops_per_point=flops, network_gflops=flops * n / res["network_ms"] / 1e6,
                       efficiency=flops * n / (res["network_ms"] * 1e-3) / peak)  # fmt: skip
        else:
            best = min((den(pts) for _ in range(int(cfg.reps))), key=lambda x: x.seconds)
            res = {"total_ms": 1e3 * best.seconds}
        res["points_per_s"] = n / (res["total_ms"] * 1e-3)
        if kitti_maps:
            seconds = [den(m).seconds for m in kitti_maps]
            res["kitti_ms_per_keyframe"] = 1e3 * float(np.mean(seconds))
            res["kitti_ms_per_keyframe_max"] = 1e3 * float(np.max(seconds))
        res.update({k: v for k, v in score(den, f1_maps).items()
                    if k in ("precision", "recall", "f1", "removed")})  # fmt: skip
        results["methods"][name] = res
        log.info("%s: %.1f ms, F1 %s", name, res["total_ms"], res.get("f1"))
    table = results_table(results)
    (out_dir / "results.json").write_text(json.dumps(results, indent=2))
    head = (f"D-Net variants on {source} ({n} points, {threads} threads, fp32 matmul peak"
            f" {peak / 1e9:.0f} GFLOP/s, torch CPU capability"
            f" {results['torch_cpu_capability']}); F1 on {len(f1_maps)} labelled synthetic"
            f" test maps; {len(kitti_maps)} real KITTI keyframe maps")  # fmt: skip
    (out_dir / "results.md").write_text(f"{head}\n\n{table}")
    plot(results, out_dir / "accuracy_vs_cost.png")
    print(head)
    print(table)
    print(f"results in {out_dir} (results.md, results.json, accuracy_vs_cost.png)")
    return results
