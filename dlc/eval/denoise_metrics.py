"""Denoising metrics: outlier precision/recall/F1, Chamfer to the clean cloud, point-to-mesh
distance, runtime; and their Markdown table. Distances in metres."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dlc.geometry.neighbors import build
from dlc.markdown import markdown_table


def removal_counts(kept: np.ndarray, noise: np.ndarray) -> dict[str, int]:
    """Confusion counts of point *removal* (positive = removed) against noise labels."""
    removed = ~np.asarray(kept, bool)
    noise = np.asarray(noise, bool)
    return {
        "tp": int((removed & noise).sum()),
        "fp": int((removed & ~noise).sum()),
        "fn": int((~removed & noise).sum()),
        "tn": int((~removed & ~noise).sum()),
    }


def prf(counts: Mapping[str, int]) -> dict[str, float]:
    """Precision, recall, F1 from ``tp/fp/fn`` (0 where undefined)."""
    tp, fp, fn = counts["tp"], counts["fp"], counts["fn"]
    p = tp / (tp + fp) if tp + fp else 0.0
    r = tp / (tp + fn) if tp + fn else 0.0
    return {"precision": p, "recall": r, "f1": 2 * p * r / (p + r) if p + r else 0.0}


def chamfer(a: np.ndarray, b: np.ndarray, backend: str = "kdtree") -> dict[str, float]:
    """Symmetric Chamfer distance: ``(mean_a d(a, B) + mean_b d(b, A)) / 2`` and both sides."""
    a, b = np.asarray(a)[:, :3], np.asarray(b)[:, :3]
    if len(a) == 0 or len(b) == 0:
        return {"chamfer": float("nan"), "to_clean": float("nan"), "from_clean": float("nan")}
    d_ab = build(b, backend).knn(a, 1)[0][:, 0]
    d_ba = build(a, backend).knn(b, 1)[0][:, 0]
    return {"chamfer": float(0.5 * (d_ab.mean() + d_ba.mean())), "to_clean": float(d_ab.mean()),
            "from_clean": float(d_ba.mean())}  # fmt: skip


class MeshDistance:
    """Unsigned point-to-mesh distance with Open3D's ``RaycastingScene`` (mesh frame)."""

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray):
        import open3d as o3d

        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(
            o3d.core.Tensor(np.asarray(vertices, np.float32)),
            o3d.core.Tensor(np.asarray(triangles, np.uint32)),
        )

    def __call__(self, points: np.ndarray) -> np.ndarray:
        import open3d as o3d

        if len(points) == 0:
            return np.zeros(0, np.float32)
        q = o3d.core.Tensor(np.ascontiguousarray(np.asarray(points)[:, :3], np.float32))
        return self.scene.compute_distance(q).numpy()


def summarize(records: Sequence[Mapping]) -> dict:
    """Aggregate per-map records of one method: pooled P/R/F1, mean distances, ms/10k."""
    counts = {k: sum(r[k] for r in records) for k in ("tp", "fp", "fn", "tn")}
    out = {**prf(counts), **counts, "maps": len(records)}
    for k in ("chamfer", "to_clean", "from_clean", "mesh_dist"):
        vals = [r[k] for r in records if k in r and np.isfinite(r[k])]
        out[k] = float(np.mean(vals)) if vals else float("nan")
    pts = sum(r["n_points"] for r in records)
    secs = sum(r["seconds"] for r in records)
    out["ms_per_10k"] = 1e3 * secs / max(pts, 1) * 1e4
    out["kept_frac"] = sum(r["n_kept"] for r in records) / max(pts, 1)
    return out


def summary_table(summary: Mapping[str, Mapping]) -> str:
    """One row per method: precision, recall, F1, Chamfer (cm), point-to-mesh (cm), kept
    fraction (%), ms per 10 k points."""
    header = ["method", "precision", "recall", "F1", "Chamfer to clean [cm]",
              "point-to-mesh [cm]", "kept [%]", "ms / 10k pts"]  # fmt: skip
    rows = [
        [
            name,
            f"{s['precision']:.3f}",
            f"{s['recall']:.3f}",
            f"{s['f1']:.3f}",
            f"{100 * s['chamfer']:.2f}",
            f"{100 * s['mesh_dist']:.2f}",
            f"{100 * s['kept_frac']:.1f}",
            f"{s['ms_per_10k']:.1f}",
        ]  # fmt: skip
        for name, s in summary.items()
    ]
    return markdown_table(header, rows)
