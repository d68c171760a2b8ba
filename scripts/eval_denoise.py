"""Denoising quality of D-Net and the classical filters on local maps of test sequences.

    python scripts/eval_denoise.py dataset=synthetic denoiser=dnet,sor,ror,dror,none
    python scripts/eval_denoise.py dnet_checkpoint=outputs/train/denoise/X/best.ckpt

Per method: outlier precision / recall / F1 (removed points vs. noise labels), Chamfer
distance of the output to the clean returns, mean point-to-mesh distance (RaycastingScene on
``sequences/XX/mesh.ply``), ms per 10 k points. Writes ``records.jsonl`` (one line per map and
method, as it goes), ``results.json``, ``results.md`` and ``denoise.png`` into the run dir.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dlc.errors import ConfigError  # noqa: E402


def rewrite_argv(argv: list[str]) -> list[str]:
    """``denoiser=a,b`` -> ``methods=[a,b]``: one process, no Hydra multirun, and no clash
    with the ``denoiser`` config group."""
    out = []
    for arg in argv:
        m = re.fullmatch(r"\+?denoiser=(.*)", arg)
        if m:
            v = m.group(1)
            arg = f"methods={v}" if v.startswith("[") else f"methods=[{v}]"
        out.append(arg)
    return out


def make_denoiser(name: str, cfg: DictConfig):
    """A denoiser by ``configs/denoiser`` option, or a labelled D-Net of ``dnet_variants``."""
    from hydra.utils import instantiate

    variants = cfg.get("dnet_variants") or {}
    if name in variants:
        node = OmegaConf.load(ROOT / "configs" / "denoiser" / "dnet.yaml")
        node.checkpoint = variants[name]
        return instantiate(node)
    path = ROOT / "configs" / "denoiser" / f"{name}.yaml"
    if not path.is_file():
        options = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise ConfigError(f"denoiser={name}: no {path}; options: {options}")
    node = OmegaConf.load(path)
    if name == "dnet" and cfg.get("dnet_checkpoint"):
        node.checkpoint = cfg.dnet_checkpoint
    return instantiate(node)


def local_maps(cfg: DictConfig):
    """Yield ``(seq_name, kf, points, labels, clean, world_T_kf, mesh)`` for the test maps."""
    from dlc.data.denoise_dataset import local_map_windows, sequence_local_map
    from dlc.geometry.voxel import voxel_downsample_indices
    from dlc.io import KittiSequence
    from dlc.io.ply import read_mesh

    for name in cfg.sequences:
        seq = KittiSequence(cfg.dataset.root, str(name))
        wins = local_map_windows(seq, cfg.window, cfg.get("keyframe_distance_m"))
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
    if cfg.get("keyframe_distance_m") is not None:
        return f"the scans since the previous keyframe, keyframes every {cfg.keyframe_distance_m} m"
    return f"{cfg.window} scans each"


def render(path: Path, maps_out: dict, title: str) -> None:
    """Top views: input coloured by label, then each method's output (kept points by label)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dlc.io.labels import NAMES, noise_label

    pts, lab = maps_out["input"]
    methods = [k for k in maps_out if k != "input"]
    panels = 1 + len(methods)
    cols = min(panels, 6)  # wrap into rows of six panels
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


@hydra.main(config_path="../configs", config_name="eval_denoise", version_base="1.3")
def main(cfg: DictConfig) -> None:
    import torch
    from rich.console import Console
    from tqdm.auto import tqdm

    from dlc.eval.denoise import MeshDistance, chamfer, markdown_table, removal_counts, summarize
    from dlc.geometry.se3 import transform_points
    from dlc.io.labels import is_noise

    torch.set_num_threads(int(cfg.threads))
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [str(x) for x in cfg.methods] + [str(x) for x in (cfg.get("dnet_variants") or {})]
    denoisers = {n: make_denoiser(n, cfg) for n in names}
    records: dict[str, list] = {n: [] for n in names}
    per_seq: dict[str, dict[str, list]] = {}
    shown = False
    jsonl = open(out_dir / "records.jsonl", "w")  # noqa: SIM115 - written as we go
    total = len(cfg.sequences) * cfg.maps_per_sequence
    mesh_cache: dict[str, MeshDistance] = {}
    maps = tqdm(local_maps(cfg), total=total, disable=not cfg.progress, desc="maps")
    for seq, kf, pts, lab, clean, pose, mesh in maps:
        if mesh is not None and seq not in mesh_cache:
            mesh_cache[seq] = MeshDistance(*mesh)
        noise = is_noise(lab)
        vis = {"input": (pts, lab)}
        for n, den in denoisers.items():
            res = den(pts)
            rec = {"method": n, "sequence": seq, "keyframe": kf, "n_points": len(pts),
                   "n_kept": int(res.kept.sum()), "seconds": res.seconds,
                   **removal_counts(res.kept, noise), **chamfer(res.points, clean)}  # fmt: skip
            if seq in mesh_cache:
                world = transform_points(pose, res.points[:, :3].astype(np.float64))
                rec["mesh_dist"] = float(np.mean(mesh_cache[seq](world))) if len(world) else np.nan
            records[n].append(rec)
            per_seq.setdefault(seq, {}).setdefault(n, []).append(rec)
            jsonl.write(json.dumps(rec) + "\n")
            jsonl.flush()
            vis[n] = (res.kept, res.points)
        if cfg.png and not shown:
            render(out_dir / "denoise.png", vis, f"sequence {seq}, keyframe {kf}")
            shown = True
    jsonl.close()
    summary = {n: summarize(r) for n, r in records.items() if r}
    results = {
        "overall": summary,
        "per_sequence": {s: {n: summarize(r) for n, r in d.items()} for s, d in per_seq.items()},
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    (out_dir / "results.json").write_text(json.dumps(results, indent=2))
    md = [f"# Denoising on {', '.join(map(str, cfg.sequences))} ({cfg.dataset.root})", "",
          f"{total} local maps ({map_rule(cfg)}, voxel {cfg.voxel_m} m)", "",
          markdown_table(summary)]  # fmt: skip
    for s, d in results["per_sequence"].items():
        md += [f"## sequence {s}", "", markdown_table(d)]
    (out_dir / "results.md").write_text("\n".join(md))
    Console().print(markdown_table(summary))
    print(f"results in {out_dir}")


if __name__ == "__main__":
    sys.argv = [sys.argv[0], *rewrite_argv(sys.argv[1:])]
    main()
