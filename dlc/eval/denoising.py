"""Denoising quality of D-Net and the classical filters on labelled local maps
(``scripts/eval_denoise.py``, ``configs/eval_denoise.yaml``).

Per method: outlier precision / recall / F1 (removed points vs. the points a ``label_map``
calls noise) and the fraction of real points kept, from labels alone; where the data have them
(the simulator's ``clean/`` and ``mesh.ply``) also the Chamfer distance of the output to the
clean returns and the mean point-to-mesh distance (RaycastingScene), else those columns read
``n/a``; ms per 10 k points. The maps come from :mod:`dlc.eval.denoise_maps` (keyframe local
maps, or single scans of a folder without poses). :func:`evaluate` writes ``records.jsonl``
(one line per map and method, as it goes), ``results.json``, ``results.md`` and
``denoise.png``.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from dlc.denoise.base import Denoiser
from dlc.eval.denoise_maps import (
    RAW,
    EvalMap,
    intensity_scale,
    labelled_local_map,
    map_windows,
    open_sequences,
    pick_maps,
)
from dlc.eval.denoise_metrics import (
    LabelMap,
    MeshDistance,
    chamfer,
    class_recall_table,
    class_removal,
    removal_counts,
    summarize,
    summary_table,
)
from dlc.eval.script_config import compose_option

log = logging.getLogger(__name__)

#: colours of :meth:`LabelMap.display` classes: real, then the noise classes in order
PALETTE = np.array([[0.6, 0.6, 0.6], [0.9, 0.1, 0.1], [0.1, 0.3, 0.9], [0.95, 0.6, 0.0],
                    [0.2, 0.7, 0.2], [0.6, 0.2, 0.8]])  # fmt: skip


def build_denoisers(cfg: DictConfig) -> dict[str, Denoiser]:
    """``denoisers`` (options of ``configs/denoiser``; ``dnet`` with ``dnet_checkpoint``),
    then one D-Net per ``dnet_variants`` entry ``{label: checkpoint}``; each D-Net also as
    ``<label>@<point>`` at each of ``dnet_operating_points`` its checkpoint has."""
    from dlc.denoise.dnet import DNetDenoiser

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
        for point in [str(p) for p in (cfg.get("dnet_operating_points") or [])]:
            if not isinstance(out[name], DNetDenoiser):
                continue
            if point not in out[name].operating_points:
                log.warning("%s: %s has no operating point %s", name, node.checkpoint, point)
                continue
            out[f"{name}@{point}"] = instantiate(node, operating_point=point)
    return out


def sequence_plans(cfg: DictConfig) -> tuple[list[tuple], list[str]]:
    """Per sequence ``(seq, windows, scale)``: the ``(keyframe, window)`` maps to score and the
    intensity scale (None: raw), and the notes on sequences with fewer maps than asked."""
    plans, notes = [], []
    for seq in open_sequences(cfg.dataset, cfg.sequences):
        wins = map_windows(seq, cfg.window, cfg.keyframe_distance_m)
        picked, note = pick_maps(wins, cfg.maps_per_sequence, seq.name)
        notes += [note] if note else []
        scale = intensity_scale(cfg.intensity_scale, seq[0].points)
        plans.append((seq, picked, scale))
    return plans, notes


def local_maps(plans: list[tuple], cfg: DictConfig) -> Iterator[EvalMap]:
    """The :class:`EvalMap` of every planned window, voxel-thinned (``cfg.voxel_m``); the mesh
    only for sequences with poses and ``cfg.mesh``."""
    from dlc.geometry.voxel import voxel_downsample_indices
    from dlc.io.ply import read_mesh

    for seq, windows, scale in plans:
        mesh = None
        mesh_path = Path(seq.path) / "mesh.ply"
        if cfg.mesh and seq.poses is not None and mesh_path.is_file():
            mesh = read_mesh(mesh_path)[:2]
        for kf, window in windows:
            pts, lab, clean = labelled_local_map(seq, int(kf), int(window), scale)
            rng = np.random.default_rng(int(kf))
            keep = voxel_downsample_indices(pts, cfg.voxel_m, rng)
            if clean is not None:
                clean = clean[voxel_downsample_indices(clean, cfg.voxel_m, rng)]
            pose = seq.poses[int(kf)] if seq.poses is not None else np.eye(4)
            yield EvalMap(seq.name, int(kf), pts[keep], lab[keep], clean, pose, mesh)


def map_rule(cfg: DictConfig, plans: Sequence[tuple]) -> str:
    """How the local maps were cut, for the table caption."""
    if all(seq.poses is None for seq, _, _ in plans):
        return "each scan its own map (no poses)"
    if cfg.keyframe_distance_m is not None:
        return f"the scans since the previous keyframe, keyframes every {cfg.keyframe_distance_m} m"
    return f"{cfg.window} scans each"


def render(path: Path, maps_out: Mapping[str, tuple], title: str, label_map: LabelMap) -> None:
    """Top views: input coloured by ``label_map`` class (real, then each noise class), then
    each method's output (kept points by class), in rows of six panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    nl = label_map.display(lab)
    colors = PALETTE[np.arange(nl.max(initial=0) + 1) % len(PALETTE)]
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
    names = label_map.display_names()
    handles = [
        plt.Line2D([], [], ls="", marker="o", color=PALETTE[i % len(PALETTE)], label=n)
        for i, n in enumerate(names)
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(names))
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path)
    plt.close(fig)


def score_map(
    denoisers: Mapping[str, Denoiser], m: EvalMap, label_map: LabelMap, mesh: MeshDistance | None
) -> tuple[list[dict], dict]:
    """One record per method on one local map ``m`` (noise per ``label_map``, with the removed
    share of each noise class; the distances only where ``m.clean`` / ``mesh`` exist), and the
    per-method ``(kept, points)`` for :func:`render`."""
    from dlc.geometry.se3 import transform_points

    records, vis = [], {"input": (m.points, m.labels)}
    noise = label_map.is_noise(m.labels)
    for n, den in denoisers.items():
        res = den(m.points)
        rec = {"method": n, "sequence": m.sequence, "keyframe": m.keyframe,
               "n_points": len(m.points), "n_kept": int(res.kept.sum()),
               "seconds": res.seconds, **removal_counts(res.kept, noise),
               "class_removed": class_removal(res.kept, m.labels, label_map)}  # fmt: skip
        if m.clean is not None:
            rec.update(chamfer(res.points, m.clean))
        if mesh is not None:
            world = transform_points(m.pose, res.points[:, :3].astype(np.float64))
            rec["mesh_dist"] = float(np.mean(mesh(world))) if len(world) else None
        records.append(rec)
        vis[n] = (res.kept, res.points)
    return records, vis


def score_all(cfg: DictConfig, plans: list[tuple], denoisers: Mapping[str, Denoiser],
              label_map: LabelMap, out_dir: Path) -> tuple[dict, dict]:  # fmt: skip
    """Score every planned map, streaming ``records.jsonl`` (and ``denoise.png`` of the first
    map); returns the records per method and per sequence and method."""
    from tqdm.auto import tqdm

    records: dict[str, list] = {n: [] for n in denoisers}
    per_seq: dict[str, dict[str, list]] = {}
    meshes: dict[str, MeshDistance] = {}
    total = sum(len(windows) for _, windows, _ in plans)
    maps = tqdm(local_maps(plans, cfg), total=total, disable=not cfg.progress, desc="maps")
    with open(out_dir / "records.jsonl", "w") as jsonl:
        for i, m in enumerate(maps):
            if m.mesh is not None and m.sequence not in meshes:
                meshes[m.sequence] = MeshDistance(*m.mesh)
            recs, vis = score_map(denoisers, m, label_map, meshes.get(m.sequence))
            for rec in recs:
                records[rec["method"]].append(rec)
                per_seq.setdefault(m.sequence, {}).setdefault(rec["method"], []).append(rec)
                jsonl.write(json.dumps(rec) + "\n")
                jsonl.flush()
            if cfg.png and i == 0:
                title = f"sequence {m.sequence}, keyframe {m.keyframe}"
                render(out_dir / "denoise.png", vis, title, label_map)
    return records, per_seq


def _class_section(summary: Mapping[str, Mapping]) -> list[str]:
    """Markdown lines of the per-noise-class recall table (none without per-class counts)."""
    table = class_recall_table(summary)
    return [] if table is None else ["", "Removed per noise class:", "", table]


def evaluate(cfg: DictConfig) -> dict:
    """Run the evaluation of ``configs/eval_denoise.yaml`` into ``cfg.out_dir``; returns what
    ``results.json`` holds (overall and per-sequence summaries, notes, the config)."""
    import torch
    from rich.console import Console

    torch.set_num_threads(int(cfg.threads))
    out_dir = Path(cfg.out_dir).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    label_map = LabelMap.from_config(cfg.label_map)
    denoisers = build_denoisers(cfg)
    plans, notes = sequence_plans(cfg)
    records, per_seq = score_all(cfg, plans, denoisers, label_map, out_dir)
    summary = {n: summarize(r) for n, r in records.items() if r}
    results = {
        "overall": summary,
        "per_sequence": {s: {n: summarize(r) for n, r in d.items()} for s, d in per_seq.items()},
        "notes": notes,
        "intensity_scale": {seq.name: RAW if sc is None else sc for seq, _, sc in plans},
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    (out_dir / "results.json").write_text(json.dumps(results, indent=2))
    n_maps = sum(len(windows) for _, windows, _ in plans)
    names = ", ".join(seq.name for seq, _, _ in plans)
    where = cfg.dataset.root if "root" in cfg.dataset else cfg.dataset.path
    md = [f"# Denoising on {names} ({where})", "",
          f"{n_maps} local maps ({map_rule(cfg, plans)}, voxel {cfg.voxel_m} m); noise ="
          f" label_map {label_map.name} {dict(label_map.noise)}", "",
          *[f"- {n}" for n in notes], "", summary_table(summary)]  # fmt: skip
    md += _class_section(summary)
    for s, d in results["per_sequence"].items():
        md += [f"## sequence {s}", "", summary_table(d), *_class_section(d)]
    (out_dir / "results.md").write_text("\n".join(md))
    for note in notes:
        print(note)
    Console().print(summary_table(summary))
    if (by_class := class_recall_table(summary)) is not None:
        Console().print(by_class)
    print(f"results in {out_dir}")
    return results
