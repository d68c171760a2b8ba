"""Per-query time of the loop detectors against a large keyframe database, in one run.

    python scripts/bench_loop.py                     # 5000 keyframes, lcnet/scancontext/mapclosures
    python scripts/bench_loop.py db_sizes=[500,5000] loops=[lcnet,scancontext]

The database is built from the keyframes of one sequence, cycled with a random yaw and a few
metres of offset per copy so every entry is distinct. At each size in ``db_sizes`` the same
query keyframes are timed (descriptor + retrieval + verification, i.e. ``query()``); the
time ratio between the largest and smallest database shows how the cost scales. Writes
``bench_loop.json`` and prints a table with the ratios to Scan Context.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import hydra
import numpy as np
from hydra.utils import instantiate, to_absolute_path
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dlc.geometry.se3 import make_pose, rotz, transform_points  # noqa: E402
from dlc.io import KittiSequence  # noqa: E402
from dlc.keyframes import Keyframe, select_keyframes  # noqa: E402


def _load_detector(name: str, cfg: DictConfig):
    node = OmegaConf.load(ROOT / "configs" / "loop" / f"{name}.yaml")
    node.exclude_recent = 0 if "exclude_recent" in node else None
    kwargs = {}
    if name == "lcnet":
        node.checkpoint = to_absolute_path(str(node.checkpoint))
        kwargs["sensor"] = OmegaConf.to_container(cfg.sensor, resolve=True)
    return instantiate(node, **kwargs)


@hydra.main(config_path="../configs", config_name="bench_loop", version_base="1.3")
def main(cfg: DictConfig) -> None:
    import torch

    torch.set_num_threads(int(cfg.threads))
    out_dir = Path(hydra.core.hydra_config.HydraConfig.get().runtime.output_dir)
    seq = KittiSequence(to_absolute_path(cfg.root), cfg.sequence)
    idx = select_keyframes(seq.poses, min_distance=float(cfg.min_distance))[: int(cfg.sources)]
    clouds = [seq[int(i)].points for i in tqdm(idx, desc="load", disable=not cfg.progress)]
    rng = np.random.default_rng(0)
    sizes = sorted(int(s) for s in cfg.db_sizes)
    n_db = sizes[-1]
    n_q = int(cfg.queries)

    def variant(k: int) -> np.ndarray:
        pose = make_pose(rotz(rng.uniform(-np.pi, np.pi)), np.r_[rng.uniform(-3, 3, 2), 0.0])
        return transform_points(pose, clouds[k % len(clouds)])

    db = [variant(k) for k in range(n_db)] if cfg.materialise else None
    queries = [variant(k) for k in range(n_q)]
    results: dict[str, dict] = {}
    for name in cfg.loops:
        try:
            det = _load_detector(str(name), cfg)
        except Exception as exc:  # noqa: BLE001 - report and go on with the others
            print(f"{name}: skipped ({exc})")
            continue
        per_size, add_ms, next_id, t_add = {}, [], 0, 0.0
        bar = tqdm(total=n_db, desc=f"{name} database", disable=not cfg.progress)
        for size in sizes:
            while next_id < size:
                pts = db[next_id] if db is not None else variant(next_id)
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
            per_size[size] = {
                "median_ms": float(np.median(times)),
                "mean_ms": float(np.mean(times)),
            }
        bar.close()
        add_ms.append(1e3 * t_add / max(next_id, 1))
        results[str(name)] = {"per_size": per_size, "add_ms": add_ms[0]}
        print(f"{name}: " + ", ".join(f"{s}: {v['median_ms']:.2f} ms" for s, v in per_size.items())
              + f", add {add_ms[0]:.2f} ms", flush=True)  # fmt: skip
        (out_dir / "bench_loop.partial.json").write_text(json.dumps(results, indent=1))
        del det

    ref = results.get("scancontext")
    lines = ["| detector | " + " | ".join(f"query ms @ {s}" for s in sizes)
             + f" | growth {sizes[0]}->{sizes[-1]} | x Scan Context @ {sizes[-1]} | add ms |",
             "|---|" + "---|" * (len(sizes) + 3)]  # fmt: skip
    for name, r in results.items():
        med = [r["per_size"][s]["median_ms"] for s in sizes]
        growth = med[-1] / max(med[0], 1e-9)
        ratio = med[-1] / ref["per_size"][sizes[-1]]["median_ms"] if ref else float("nan")
        r["growth"], r["ratio_to_scancontext"] = growth, ratio
        lines.append(f"| {name} | " + " | ".join(f"{m:.2f}" for m in med)
                     + f" | {growth:.2f}x | {ratio:.2f} | {r['add_ms']:.2f} |")  # fmt: skip
    table = "\n".join(lines)
    summary = {"db_sizes": sizes, "queries": n_q, "sequence": cfg.sequence, "results": results}
    (out_dir / "bench_loop.json").write_text(json.dumps(summary, indent=1))
    (out_dir / "bench_loop.md").write_text(table + "\n")
    print(table)
    print(f"-> {out_dir}")


if __name__ == "__main__":
    main()
