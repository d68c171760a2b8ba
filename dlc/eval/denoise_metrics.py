"""Denoising metrics: outlier precision/recall/F1 and the kept fraction of real points (against
labels turned into noise / real by a :class:`LabelMap`), Chamfer to the clean cloud,
point-to-mesh distance, runtime; and their Markdown table. Distances in metres."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from dlc.errors import ConfigError
from dlc.geometry.neighbors import build
from dlc.io.labels import noise_label
from dlc.markdown import markdown_table

#: metrics that need the clean returns (``clean/``) or a mesh; None in a summary without them
DISTANCE_KEYS = ("chamfer", "to_clean", "from_clean", "mesh_dist")


@dataclass(frozen=True)
class LabelMap:
    """Which classes of SemanticKITTI-style labels (lower 16 bits) are noise to remove
    (``configs/label_map/*.yaml``); every other class is a real surface.

    Attributes:
        name: the option's name (``dlc``: the simulator's ghost / outlier / mixed labels;
            ``wads``: 110 falling snow).
        noise: noise class -> its name (the figure's legend).
    """

    name: str
    noise: Mapping[int, str]

    def __post_init__(self):
        if not self.noise:
            raise ConfigError(f"label_map={self.name}: list at least one noise class")

    @classmethod
    def from_config(cls, cfg: Mapping) -> LabelMap:
        """From a ``configs/label_map`` node (``name``, ``noise: {class: name}``)."""
        return cls(str(cfg["name"]), {int(k): str(v) for k, v in dict(cfg["noise"]).items()})

    def is_noise(self, labels: np.ndarray) -> np.ndarray:
        """``bool (N,)``: the points whose class is one of the noise classes."""
        return np.isin(noise_label(labels), np.fromiter(self.noise, np.int64))

    def display(self, labels: np.ndarray) -> np.ndarray:
        """``int (N,)``: 0 for real points, ``1 + i`` for the ``i``-th noise class."""
        out = np.zeros(len(labels), np.int64)
        classes = noise_label(labels)
        for i, c in enumerate(self.noise):
            out[classes == c] = i + 1
        return out

    def display_names(self) -> list[str]:
        """Legend of :meth:`display`: ``real``, then the noise classes' names."""
        return ["real", *self.noise.values()]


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


def class_removal(
    kept: np.ndarray, labels: np.ndarray, label_map: LabelMap
) -> dict[str, list[int]]:
    """Per noise class of ``label_map``: ``[removed, total]`` points of that class (which kinds
    of noise a method finds: ghosts, outliers, mixed pixels, weather)."""
    removed = ~np.asarray(kept, bool)
    classes = noise_label(labels)
    out = {}
    for c, name in label_map.noise.items():
        sel = classes == c
        out[name] = [int(removed[sel].sum()), int(sel.sum())]
    return out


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


def real_kept(counts: Mapping[str, int]) -> float | None:
    """Fraction of the real (non-noise) points kept, ``tn / (tn + fp)``; None without any."""
    real = counts["tn"] + counts["fp"]
    return counts["tn"] / real if real else None


def summarize(records: Sequence[Mapping]) -> dict:
    """Aggregate per-map records of one method: pooled P/R/F1 and real-kept fraction, mean
    distances (None where no record has one: no ``clean/`` or mesh), ms/10k, and the recall
    per noise class (``class_recall``, from the records' ``class_removed``)."""
    counts = {k: sum(r[k] for r in records) for k in ("tp", "fp", "fn", "tn")}
    out = {**prf(counts), **counts, "real_kept": real_kept(counts), "maps": len(records)}
    for k in DISTANCE_KEYS:
        vals = [r[k] for r in records if r.get(k) is not None and np.isfinite(r[k])]
        out[k] = float(np.mean(vals)) if vals else None
    pts = sum(r["n_points"] for r in records)
    secs = sum(r["seconds"] for r in records)
    out["ms_per_10k"] = 1e3 * secs / max(pts, 1) * 1e4
    out["kept_frac"] = sum(r["n_kept"] for r in records) / max(pts, 1)
    pooled: dict[str, list[int]] = {}
    for r in records:
        for name, (removed, total) in (r.get("class_removed") or {}).items():
            acc = pooled.setdefault(name, [0, 0])
            acc[0], acc[1] = acc[0] + removed, acc[1] + total
    # recall per noise class, None for a class with no point in these maps
    out["class_recall"] = {n: (rm / tot if tot else None) for n, (rm, tot) in pooled.items()}
    return out


def _cell(value: float | None, scale: float, digits: int) -> str:
    """A table cell: ``value * scale`` with ``digits`` decimals, ``n/a`` when absent."""
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def summary_table(summary: Mapping[str, Mapping]) -> str:
    """One row per method: precision, recall, F1, real points kept (%), Chamfer (cm),
    point-to-mesh (cm), kept fraction (%), ms per 10 k points; ``n/a`` where a metric has no
    data (no clean returns, no mesh, no real points)."""
    header = ["method", "precision", "recall", "F1", "real kept [%]", "Chamfer to clean [cm]",
              "point-to-mesh [cm]", "kept [%]", "ms / 10k pts"]  # fmt: skip
    rows = [
        [
            name,
            f"{s['precision']:.3f}",
            f"{s['recall']:.3f}",
            f"{s['f1']:.3f}",
            _cell(s["real_kept"], 100, 1),
            _cell(s["chamfer"], 100, 2),
            _cell(s["mesh_dist"], 100, 2),
            f"{100 * s['kept_frac']:.1f}",
            f"{s['ms_per_10k']:.1f}",
        ]  # fmt: skip
        for name, s in summary.items()
    ]
    return markdown_table(header, rows)


def class_recall_table(summary: Mapping[str, Mapping]) -> str | None:
    """One row per method: the share of each noise class it removed (%; ``n/a`` for a class
    absent from the maps, ``None`` when the records hold no per-class counts)."""
    names = list(dict.fromkeys(n for s in summary.values() for n in s.get("class_recall") or {}))
    if not names:
        return None
    rows = [[method, *(_cell((s.get("class_recall") or {}).get(n), 100, 1) for n in names)]
            for method, s in summary.items()]  # fmt: skip
    return markdown_table(["method", *(f"{n} removed [%]" for n in names)], rows)
