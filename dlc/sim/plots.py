"""PNG products of a generated sequence: ``overview.png`` and ``scan_labels.png``."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from dlc.io.labels import CLEAN, GHOST, MIXED, NAMES, OUTLIER, WEATHER, noise_label  # noqa: E402
from dlc.sim import materials as mat  # noqa: E402
from dlc.sim.revisits import CROSSING, OPPOSITE, SAME, Revisits  # noqa: E402

LABEL_COLORS = {
    CLEAN: "#9a9a9a",
    GHOST: "#e0201b",
    OUTLIER: "#ff9900",
    MIXED: "#1f5fe0",
    WEATHER: "#a020c0",
}
_PNG_META = {"Software": None}  # no version string -> byte-identical files across runs


def overview(path: Path, vertices: np.ndarray, triangles: np.ndarray, materials: np.ndarray,
             poses: np.ndarray, revisits: Revisits, title: str) -> None:  # fmt: skip
    """Top-down view: non-ground triangles coloured by material (drawn low to high), the
    trajectory coloured by time, and the revisit frames (same / opposite / crossing)."""
    keep = materials != mat.GROUND
    tri = triangles[keep]
    m = materials[keep]
    v = vertices[tri]
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    nz = np.abs(nrm[:, 2]) / np.maximum(np.linalg.norm(nrm, axis=1), 1e-12)
    flat = nz > 0.3  # roofs, crowns, car tops; vertical walls are drawn as lines
    order = np.argsort(v[:, :, 2].max(axis=1), kind="stable")
    fig, ax = plt.subplots(figsize=(9, 9), dpi=110)
    sel = order[flat[order]]
    colors = [mat.COLORS[int(k)] for k in m[sel]]
    ax.add_collection(PolyCollection(v[sel][:, :, :2], facecolors=colors, edgecolors="none"))
    walls = ~flat & (m == mat.GLASS)
    ax.add_collection(
        PolyCollection(
            v[walls][:, :, :2],
            facecolors="none",
            closed=False,
            edgecolors=[mat.COLORS[mat.GLASS]],
            linewidths=1.6,
        )
    )
    xy = poses[:, :2, 3]
    sc = ax.scatter(xy[:, 0], xy[:, 1], c=np.arange(len(xy)), cmap="viridis", s=4, zorder=3)
    ax.plot(xy[0, 0], xy[0, 1], "k^", ms=10, zorder=4, label="start")
    for kind, color, name in ((SAME, "#00c000", "same-direction revisit"),
                              (OPPOSITE, "#e00000", "opposite-direction revisit"),
                              (CROSSING, "#ff8c00", "crossing revisit")):  # fmt: skip
        k = revisits.kind == kind
        if k.any():
            ax.scatter(xy[k, 0], xy[k, 1], s=22, facecolors="none", edgecolors=color, zorder=5,
                       label=f"{name} ({int(k.sum())} frames)")  # fmt: skip
    pad = 40.0
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (world = first LiDAR frame)")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    handles = [plt.Line2D([], [], color=mat.COLORS[k], lw=6, label=mat.NAMES[k])
               for k in (mat.DIFFUSE, mat.GLASS, mat.FOLIAGE)]  # fmt: skip
    ax.legend(
        handles=ax.get_legend_handles_labels()[0] + handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.07),
        ncol=3,
        fontsize=8,
    )
    fig.colorbar(sc, ax=ax, shrink=0.6, label="frame")
    fig.tight_layout()
    fig.savefig(path, metadata=_PNG_META)
    plt.close(fig)


def scan_labels(path: Path, points: np.ndarray, labels: np.ndarray, title: str,
                extent_m: float = 40.0) -> None:  # fmt: skip
    """One scan, bird's-eye view (left) and side view along x (right), coloured by noise label."""
    lab = noise_label(labels)
    fig, axes = plt.subplots(1, 2, figsize=(15, 7.5), dpi=110,
                             gridspec_kw={"width_ratios": [1, 1]})  # fmt: skip
    near = np.abs(points[:, 0]) < extent_m
    near &= np.abs(points[:, 1]) < extent_m
    for k in (CLEAN, OUTLIER, MIXED, GHOST, WEATHER):
        sel = near & (lab == k)
        size = 0.3 if k == CLEAN else 2.5
        frac = 100.0 * np.mean(lab == k) if len(lab) else 0.0
        axes[0].scatter(points[sel, 0], points[sel, 1], s=size, c=LABEL_COLORS[k],
                        label=f"{NAMES[k]} ({frac:.1f} %)", linewidths=0)  # fmt: skip
        axes[1].scatter(points[sel, 0], points[sel, 2], s=size, c=LABEL_COLORS[k], linewidths=0)
    axes[0].plot(0, 0, "k^", ms=8)
    axes[0].set_aspect("equal")
    axes[0].set_xlim(-extent_m, extent_m)
    axes[0].set_ylim(-extent_m, extent_m)
    axes[0].set_xlabel("x [m] (sensor frame)")
    axes[0].set_ylabel("y [m]")
    axes[0].legend(loc="upper right", markerscale=6, fontsize=9)
    axes[0].set_title(title + " - bird's eye")
    axes[1].set_xlim(-extent_m, extent_m)
    axes[1].set_xlabel("x [m]")
    axes[1].set_ylabel("z [m]")
    axes[1].set_title(f"side view (|x|, |y| < {extent_m:.0f} m)")
    fig.tight_layout()
    fig.savefig(path, metadata=_PNG_META)
    plt.close(fig)
