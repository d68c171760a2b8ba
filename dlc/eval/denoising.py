"""Denoising quality of D-Net and the classical filters on local maps of test sequences
(``scripts/eval_denoise.py``, ``configs/eval_denoise.yaml``).

Per method: outlier precision / recall / F1 (removed points vs. noise labels), Chamfer
distance of the output to the clean returns, mean point-to-mesh distance (RaycastingScene on
``sequences/XX/mesh.ply``), ms per 10 k points. :func:`evaluate` writes ``records.jsonl`` (one
line per map and method, as it goes), ``results.json``, ``results.md`` and ``denoise.png``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from dlc.denoise.base import Denoiser
from dlc.eval.denoise_metrics import MeshDistance, chamfer, removal_counts, summarize, summary_table
from dlc.eval.script_config import compose_option


def build_denoisers(cfg: DictConfig) -> dict[str, Denoiser]:
    """``denoisers`` (options of ``configs/denoiser``; ``dnet`` with ``dnet_checkpoint``),
    then one D-Net per ``dnet_variants`` entry ``{label: checkpoint}``."""
    variants = cfg.dnet_variants or {}
    out = {}
    for name in [str(x) for x in cfg.denoisers] + [str(x) for x in variants]:
        if name in variants:
            node = compose_option("denoiser", "dnet", {"checkpoint": variants[name]})
        else:
            node = compose_option("denoiser", name)
            if name == "dnet" and cfg.dnet_checkpoint:
                node.checkpoint = cfg.dnet_checkpoint
        out[name] = instantiate(node)
    return out


def local_maps(cfg: DictConfig) -> Iterator[tuple]:
    """Yield ``(seq_name, kf, points, labels, clean, world_T_kf, mesh)`` for the test maps:
    ``maps_per_sequence`` keyframes spread evenly over each sequence, voxel-thinned."""
    from dlc.data.denoise_dataset import local_map_windows, sequence_local_map
    from dlc.geometry.voxel import voxel_downsample_indices
    from dlc.io import KittiSequence
    from dlc.io.ply import read_mesh

    for name in cfg.sequences:
        seq = KittiSequence(cfg.dataset.root, str(name))
        wins = local_map_windows(seq, cfg.window, cfg.keyframe_distance_m)
        picks = np.linspace(0, len(wins) - 1, cfg.maps_per_sequence + 2)[1:-1].astype(int)
        mesh = None
        mesh_path = seq.path / "mesh.ply"
        if cfg.mesh and mesh_path.is_file():
            mesh = read_mesh(mesh_path)[:2]
        for kf, window in (wins[i] for i in picks):
            pts, lab, clean = sequence_local_map(seq, int(kf), window)
            rng = np.random.default_rng(int(kf))
            keep = voxel_downsample_indices(pts, cfg.voxel_m, rng)
            clean = clean[voxel_downsample_indices(clean, cfg.voxel_m, rng)]
            yield str(name), int(kf), pts[keep], lab[keep], clean, seq.poses[int(kf)], mesh


def map_rule(cfg: DictConfig) -> str:
    """How the local maps were cut, for the table caption."""
    if cfg.keyframe_distance_m is not None:
        return f"the scans since the previous keyframe, keyframes every {cfg.keyframe_distance_m} m"
    return f"{cfg.window} scans each"


def render(path: Path, maps_out: Mapping[str, tuple], title: str) -> None:
    """Top views: input coloured by label, then each method's output (kept points by label),
    in rows of six panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dlc.io.labels import NAMES, noise_label

    pts, lab = maps_out["input"]
    methods = [k for k in maps_out if k != "input"]
    panels = 1 + len(methods)
    cols = min(panels, 6)
    rows = -(-panels // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 4.4 * rows), dpi=90, squeeze=False)
    axes = axes.ravel()
    for ax in axes[panels:]:
        ax.axis("off")
    axes = axes[:panels]
    colors = np.array([[0.6, 0.6, 0.6], [0.9, 0.1, 0.1], [0.1, 0.3, 0.9], [0.95, 0.6, 0.0]])
    nl = np.minimum(noise_label(lab), 3)
    lim = np.percentile(np.abs(pts[:, :2]), 98) if len(pts) else 1.0
    for ax, name in zip(axes, ["input", *methods], strict=True):
        if name == "input":
            p, c = pts, nl
        else:
            kept, out = maps_out[name]
            p, c = out, nl[kept]
        order = np.argsort(c)  # noise drawn on top
        ax.scatter(p[order, 0], p[order, 1], s=0.3, c=colors[c[order]], linewidths=0)
        ax.set_title(f"{name} ({len(p)} pts)")
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    handles = [
        plt.Line2D([], [], ls="", marker="o", color=colors[i], label=NAMES[i]) for i in range(4)
    ]
    fig.legend(handles=handles, loc="lower center", ncol=4)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path)
    plt.close(fig)


def score_map(denoisers: Mapping[str, Denoiser], seq: str, kf: int, pts: np.ndarray,
              lab: np.ndarray, clean: np.ndarray, pose: np.ndarray,
              mesh: MeshDistance | None) -> tuple[list[dict], dict]:  # fmt: skip
    """One record per method on one local map (keyframe frame; ``pose`` world_T_kf for the
    mesh distance), and the per-method ``(kept, points)`` for :func:`render`."""
    from dlc.geometry.se3 import transform_points
    from dlc.io.labels import is_noise

    noise = is_noise(lab)
    records, vis = [], {"input": (pts, lab)}
    for n, den in denoisers.items():
        res = den(pts)
        rec = {"method": n, "sequence": seq, "keyframe": kf, "n_points": len(pts),
               "n_kept": int(res.kept.sum()), "seconds": res.seconds,
               **removal_counts(res.kept, noise), **chamfer(res.points, clean)}  # fmt: skip
        if mesh is not None:
            world = transform_points(pose, res.points[:, :3].astype(np.float64))
            rec["mesh_dist"] = float(np.mean(mesh(world))) if len(world) else np.nan
        records.append(rec)
        vis[n] = (res.kept, res.points)
    return records, vis


def evaluate(cfg: DictConfig) -> dict:
    """Run the evaluation of ``configs/eval_denoise.yaml`` into ``cfg.out_dir``; returns what
    ``results.json`` holds (overall and per-sequence summaries, the config)."""
    import torch
    from rich.console import Console
    from tqdm.auto import tqdm

    torch.set_num_threads(int(cfg.threads))
    out_dir = Path(cfg.out_dir).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    denoisers = build_denoisers(cfg)
    records: dict[str, list] = {n: [] for n in denoisers}
    per_seq: dict[str, dict[str, list]] = {}
    shown = False
    total = len(cfg.sequences) * cfg.maps_per_sequence
    meshes: dict[str, MeshDistance] = {}
    maps = tqdm(local_maps(cfg), total=total, disable=not cfg.progress, desc="maps")
    with open(out_dir / "records.jsonl", "w") as jsonl:
        for seq, kf, pts, lab, clean, pose, mesh in maps:
            if mesh is not None and seq not in meshes:
                meshes[seq] = MeshDistance(*mesh)
            recs, vis = score_map(denoisers, seq, kf, pts, lab, clean, pose, meshes.get(seq))
            for rec in recs:
                records[rec["method"]].append(rec)
                per_seq.setdefault(seq, {}).setdefault(rec["method"], []).append(rec)
                jsonl.write(json.dumps(rec) + "\n")
                jsonl.flush()
            if cfg.png and not shown:
                render(out_dir / "denoise.png", vis, f"sequence {seq}, keyframe {kf}")
                shown = True
    summary = {n: summarize(r) for n, r in records.items() if r}
    results = {
        "overall": summary,
        "per_sequence": {s: {n: summarize(r) for n, r in d.items()} for s, d in per_seq.items()},
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    (out_dir / "results.json").write_text(json.dumps(results, indent=2))
    md = [f"# Denoising on {', '.join(map(str, cfg.sequences))} ({cfg.dataset.root})", "",
          f"{total} local maps ({map_rule(cfg)}, voxel {cfg.voxel_m} m)", "",
          summary_table(summary)]  # fmt: skip
    for s, d in results["per_sequence"].items():
        md += [f"## sequence {s}", "", summary_table(d)]
    (out_dir / "results.md").write_text("\n".join(md))
    Console().print(summary_table(summary))
    print(f"results in {out_dir}")
    return results
