"""Per-query time of the loop detectors against a large keyframe database, in one run
(``scripts/bench_loop.py``, ``configs/bench_loop.yaml``).

The database is built from the keyframes of one sequence, cycled with a random yaw and a few
metres of offset per copy so every entry is distinct. At each size in ``db_sizes`` the same
query keyframes are timed (descriptor + retrieval + verification, i.e. ``query()``); the
time ratio between the largest and smallest database shows how the cost scales. Writes
``bench_loop.json`` and ``bench_loop.md`` (ratios to Scan Context).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from dlc.eval.loop_detection import make_detector
from dlc.eval.script_config import compose_option
from dlc.geometry.se3 import make_pose, rotz, transform_points
from dlc.io import KittiSequence
from dlc.keyframes import Keyframe, select_keyframes
from dlc.loop.base import LoopDetector
from dlc.markdown import markdown_table


def load_detector(name: str, sensor: dict) -> LoopDetector:
    """Detector ``name`` of ``configs/loop`` with no candidate exclusion (every entry counts:
    the benchmark's keyframes have no times or trajectory)."""
    node = compose_option("loop", name)
    node.min_time_gap_s, node.min_travelled_m = 0.0, 0.0
    return make_detector(node, sensor)


def time_detector(
    det: LoopDetector, sizes: list[int], queries: list[np.ndarray],
    database: Callable[[int], np.ndarray], progress: bool, name: str,
) -> dict:  # fmt: skip
    """Grow ``det``'s database to each size in turn (entry ``k`` = ``database(k)``) and time
    one ``query`` per query cloud there; median / mean ms per size and ms per ``add``."""
    per_size, next_id, t_add = {}, 0, 0.0
    n_q = len(queries)
    bar = tqdm(total=sizes[-1], desc=f"{name} database", disable=not progress)
    for size in sizes:
        while next_id < size:
            pts = database(next_id)
            t0 = time.perf_counter()
            det.add(Keyframe.of_cloud(next_id, np.eye(4), pts))
            t_add += time.perf_counter() - t0
            next_id += 1
            bar.update()
        times = []
        for j, q in enumerate(queries):
            kf = Keyframe.of_cloud(10_000_000 + size * n_q + j, np.eye(4), q)
            t0 = time.perf_counter()
            det.query(kf, k=1)
            times.append(1e3 * (time.perf_counter() - t0))
        per_size[size] = {"median_ms": float(np.median(times)), "mean_ms": float(np.mean(times))}
    bar.close()
    return {"per_size": per_size, "add_ms": 1e3 * t_add / max(next_id, 1)}


def bench_table(results: Mapping[str, dict], sizes: list[int]) -> str:
    """Median query ms per size, growth smallest -> largest, ratio to Scan Context, add ms;
    fills each result's ``growth`` and ``ratio_to_scancontext``."""
    ref = results.get("scancontext")
    header = ["detector", *(f"query ms @ {s}" for s in sizes), f"growth {sizes[0]}->{sizes[-1]}",
              f"x Scan Context @ {sizes[-1]}", "add ms"]  # fmt: skip
    rows = []
    for name, r in results.items():
        med = [r["per_size"][s]["median_ms"] for s in sizes]
        growth = med[-1] / max(med[0], 1e-9)
        ratio = med[-1] / ref["per_size"][sizes[-1]]["median_ms"] if ref else float("nan")
        r["growth"], r["ratio_to_scancontext"] = growth, ratio
        rows.append([name, *(f"{m:.2f}" for m in med), f"{growth:.2f}x", f"{ratio:.2f}",
                     f"{r['add_ms']:.2f}"])  # fmt: skip
    return markdown_table(header, rows).rstrip("\n")


def run(cfg: DictConfig) -> dict:
    """The benchmark of the module docstring into ``cfg.out_dir``; returns the summary."""
    import torch

    torch.set_num_threads(int(cfg.threads))
    out_dir = Path(cfg.out_dir).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    seq = KittiSequence(to_absolute_path(cfg.root), cfg.sequence)
    idx = select_keyframes(seq.poses, min_distance=float(cfg.min_distance))[: int(cfg.sources)]
    clouds = [seq[int(i)].points for i in tqdm(idx, desc="load", disable=not cfg.progress)]
    rng = np.random.default_rng(0)
    sizes = sorted(int(s) for s in cfg.db_sizes)

    def variant(k: int) -> np.ndarray:
        pose = make_pose(rotz(rng.uniform(-np.pi, np.pi)), np.r_[rng.uniform(-3, 3, 2), 0.0])
        return transform_points(pose, clouds[k % len(clouds)])

    db = [variant(k) for k in range(sizes[-1])] if cfg.materialise else None
    queries = [variant(k) for k in range(int(cfg.queries))]
    sensor = OmegaConf.to_container(cfg.sensor, resolve=True)
    results: dict[str, dict] = {}
    for name in (str(x) for x in cfg.loops):
        try:
            det = load_detector(name, sensor)
        except Exception as exc:  # noqa: BLE001 - report and go on with the others
            print(f"{name}: skipped ({exc})")
            continue
        database = (lambda k: db[k]) if db is not None else variant
        results[name] = r = time_detector(det, sizes, queries, database, cfg.progress, name)
        print(f"{name}: " + ", ".join(f"{s}: {v['median_ms']:.2f} ms"
                                      for s, v in r["per_size"].items())
              + f", add {r['add_ms']:.2f} ms", flush=True)  # fmt: skip
        (out_dir / "bench_loop.partial.json").write_text(json.dumps(results, indent=1))
        del det
    table = bench_table(results, sizes)
    summary = {"db_sizes": sizes, "queries": int(cfg.queries), "sequence": cfg.sequence,
               "results": results}  # fmt: skip
    (out_dir / "bench_loop.json").write_text(json.dumps(summary, indent=1))
    (out_dir / "bench_loop.md").write_text(table + "\n")
    print(table)
    print(f"-> {out_dir}")
    return summary
