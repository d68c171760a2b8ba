"""Loop-closure precision/recall, KITTI style, for every detector x denoiser.

    python scripts/eval_loop_closure.py dataset=kitti dataset.root=ROOT \
        sequences=[00,02,05,08] loop=lcnet,scancontext,mapclosures denoiser=none,dnet
    python scripts/eval_loop_closure.py dataset=synthetic       # our suite (00/02/05/08/60/70)

``loop=`` and ``denoiser=`` take comma lists (options of ``configs/loop`` and
``configs/denoiser``); they run in one process. Keyframes come from the ground-truth poses.
The operating threshold of each (detector, denoiser) is the F1max threshold on
``val_sequence`` (a training-side sequence, never a test one). Writes into the run dir:
``results.json``, ``table.md`` (rows = methods, columns Precision/Recall per sequence, the
paper's shape), ``detections/<method>_<seq>.csv``, ``pr_<seq>.png``.
"""

from __future__ import annotations

import csv
import json
import math
import re
import sys
import time
from pathlib import Path

import hydra
import numpy as np
from hydra.utils import instantiate, to_absolute_path
from omegaconf import DictConfig, OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dlc.cache import cache_key  # noqa: E402
from dlc.errors import ConfigError  # noqa: E402
from dlc.eval.loop_detection import keyframes_from_ground_truth, run_detector  # noqa: E402
from dlc.eval.loop_ground_truth import (  # noqa: E402
    cached_ground_truth,
    distance_ground_truth,
    overlap_ground_truth,
)
from dlc.eval.loop_metrics import f1_max, judge, pr_curve, sequence_metrics  # noqa: E402
from dlc.io import KittiSequence  # noqa: E402
from dlc.loop.range_image import gt_projection_for, sequence_sensor  # noqa: E402

DEFAULT_SEQUENCES = ["00", "02", "05", "08", "60", "70"]


def rewrite_argv(argv: list[str]) -> list[str]:
    """``loop=a,b`` -> ``loops=[a,b]`` and ``denoiser=a,b`` -> ``denoisers=[a,b]``: the lists
    run in one process (``loop``/``denoiser`` are also config groups, which a plain override
    would select, and a comma list would need Hydra multirun)."""
    out = []
    for arg in argv:
        m = re.fullmatch(r"(loop|denoiser)=(.*)", arg)
        if m:
            value = m.group(2).strip()
            value = value if value.startswith("[") else f"[{value}]"
            out.append(f"{m.group(1)}s={value}")
        else:
            out.append(arg)
    return out


def load_group(group: str, name: str) -> DictConfig:
    path = ROOT / "configs" / group / f"{name}.yaml"
    if not path.is_file():
        options = sorted(p.stem for p in (ROOT / "configs" / group).glob("*.yaml"))
        raise ConfigError(f"{group}={name}: no {path}; options: {options}")
    return OmegaConf.load(path)


def make_denoiser(name: str, sensor: dict):
    """A ``points -> points`` callable for ``denoiser=<name>`` (None for ``none``); the
    denoiser comes from ``dlc.denoise`` through its config (imported only when asked)."""
    if name == "none":
        return None
    # configs/denoiser/<name>.yaml -> a dlc.denoise denoiser: points -> DenoiseResult.
    obj = instantiate(load_group("denoiser", name))
    fn = next((getattr(obj, m) for m in ("denoise", "filter", "__call__") if hasattr(obj, m)), None)
    if fn is None:
        raise ConfigError(f"denoiser={name}: {type(obj).__name__} has no denoise()/__call__")

    def run(points: np.ndarray) -> np.ndarray:
        out = fn(points)
        if isinstance(out, tuple):
            out = out[0]
        if hasattr(out, "points") and not isinstance(out, np.ndarray):
            out = out.points
        out = np.asarray(out)
        if out.dtype == bool and out.shape == (len(points),):
            out = points[out]
        return out.astype(np.float32)

    return run


def make_detector(name: str, cfg: DictConfig, sensor: dict):
    node = load_group("loop", name)
    extra = (cfg.get("loop_overrides") or {}).get(name) or {}
    node = OmegaConf.merge(node, extra)
    if cfg.get("exclude_recent") is not None and "exclude_recent" in node:
        node.exclude_recent = cfg.exclude_recent
    kwargs = {"sensor": sensor} if name == "lcnet" else {}
    if name == "lcnet" and cfg.get("lcnet_checkpoint"):
        node.checkpoint = str(cfg.lcnet_checkpoint)
    if name == "lcnet" and node.get("checkpoint"):
        node.checkpoint = to_absolute_path(str(node.checkpoint))
    return instantiate(node, **kwargs)


def sensor_for(cfg: DictConfig, seq: KittiSequence) -> dict:
    """The sensor config: the sequence's meta.yaml sensor (simulator) if asked, else sensor=."""
    sensor = OmegaConf.to_container(cfg.sensor, resolve=True)
    return sequence_sensor(seq, sensor) if cfg.get("sensor_from_meta", True) else sensor


def seq_name(s) -> str:
    """Hydra reads ``00`` as the integer 0: back to KITTI's two digits."""
    return str(s).zfill(2) if str(s).isdigit() else str(s)


def resolve_sequences(cfg: DictConfig, root: Path) -> list[str]:
    if cfg.sequences == "auto":
        found = [s for s in DEFAULT_SEQUENCES if (root / "sequences" / s).is_dir()]
        if not found:
            raise ConfigError(f"{root}/sequences has none of {DEFAULT_SEQUENCES}; set sequences=")
        return found
    return [seq_name(s) for s in cfg.sequences]


def pick_val_root(cfg: DictConfig, root: Path) -> Path:
    """``val_root=auto``: simulator data (meta.yaml) -> the LC-Net training-side root
    ``synthetic_val_root`` when it exists; otherwise the dataset root (e.g. KITTI 06)."""
    v = cfg.get("val_root")
    if v not in (None, "auto"):
        return Path(to_absolute_path(str(v)))
    if v == "auto":
        sim = any((root / "sequences").glob("*/meta.yaml"))
        alt = Path(to_absolute_path(str(cfg.get("synthetic_val_root", ""))))
        if sim and (alt / "sequences").is_dir():
            return alt
    return root


def pick_val_sequence(cfg: DictConfig, root: Path, test_root: Path) -> str | None:
    v = cfg.get("val_sequence")
    if v in (None, "none", "null"):
        return None
    if v == "auto":
        for cand in ("19", "06"):
            if (root / "sequences" / cand).is_dir():
                return cand
        raise ConfigError(
            f"val_sequence=auto: neither {root}/sequences/19 nor /06; set val_sequence=XX "
            "(a training-side sequence with loops) or val_sequence=none"
        )
    v = seq_name(v)
    if root == test_root and v in resolve_sequences(cfg, test_root):
        raise ConfigError(f"val_sequence={v} is a test sequence; choose a training-side one")
    return v


def write_detections(path: Path, det, keyframes, correct, has_loop) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["query", "frame", "candidate", "score", "yaw_rad", "correct", "has_loop", "ms"])
        for i in range(len(det.cand)):
            w.writerow([i, getattr(keyframes[i], "frame_index", i), int(det.cand[i]),
                        f"{det.score[i]:.6g}", f"{det.yaw[i]:.6f}", int(correct[i]),
                        int(has_loop[i]), f"{det.time_ms[i]:.3f}"])  # fmt: skip


def plot_pr(path: Path, curves: dict[str, dict], seq: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    for label, c in curves.items():
        ax.plot(c["recall"], c["precision"], label=label)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_title(f"loop closure, sequence {seq}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown_table(results: dict, sequences: list[str]) -> str:
    def fmt(x):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3f}"

    head = ["Method"] + [f"Precision {s}" for s in sequences] + [f"Recall {s}" for s in sequences]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for method, per_seq in results.items():
        p = [fmt(per_seq.get(s, {}).get("precision")) for s in sequences]
        r = [fmt(per_seq.get(s, {}).get("recall")) for s in sequences]
        lines.append("| " + " | ".join([method, *p, *r]) + " |")
    lines.append("")
    head2 = ["Method"] + [f"F1max {s}" for s in sequences] + [f"R@1 {s}" for s in sequences]
    lines += ["| " + " | ".join(head2) + " |", "|" + "---|" * len(head2)]
    for method, per_seq in results.items():
        f = [fmt(per_seq.get(s, {}).get("f1_max")) for s in sequences]
        r = [fmt(per_seq.get(s, {}).get("recall_at_1")) for s in sequences]
        lines.append("| " + " | ".join([method, *f, *r]) + " |")
    return "\n".join(lines) + "\n"


@hydra.main(config_path="../configs", config_name="eval_loop_closure", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from rich.console import Console

    console = Console()
    out_dir = Path(hydra.core.hydra_config.HydraConfig.get().runtime.output_dir)
    root = Path(to_absolute_path(str(cfg.dataset.root)))
    sequences = resolve_sequences(cfg, root)
    loops = [str(x) for x in cfg.loops]
    denoisers = [str(x) for x in cfg.denoisers]
    val_root = pick_val_root(cfg, root)
    val_seq = pick_val_sequence(cfg, val_root, root)
    gcfg = cfg.gt
    kcfg = cfg.keyframes
    cache_dir = Path(to_absolute_path(cfg.cache_dir)) if cfg.get("cache_dir") else None
    results: dict[str, dict] = {}
    curves: dict[str, dict[str, dict]] = {s: {} for s in sequences}
    t_start = time.perf_counter()

    def ground_truth(seq, keyframes, sensor):
        ids = np.array([getattr(k, "frame_index", k.id) for k in keyframes])
        poses = np.stack([k.pose for k in keyframes])
        times = np.array([getattr(k, "time", 0.0) for k in keyframes])
        params = dict(root=str(root), seq=seq.name, ids=ids.tolist(), crit=gcfg.criterion,
                      d=gcfg.max_distance, gap=gcfg.min_time_gap, thr=gcfg.overlap_threshold,
                      lmf=kcfg.local_map_frames)  # fmt: skip
        path = cache_dir / f"loopgt_{seq.name}_{cache_key(**params)}.npz" if cache_dir else None

        def build():
            gt = distance_ground_truth(ids, poses, times, gcfg.max_distance, gcfg.min_time_gap)
            if gcfg.criterion == "overlap":
                proj = gt_projection_for(seq, sensor, gcfg.get("rows"), gcfg.get("cols"),
                                         np.asarray(keyframes[0].local_map))  # fmt: skip
                gt = overlap_ground_truth(
                    gt, lambda i: np.asarray(keyframes[i].local_map), proj,
                    threshold=gcfg.overlap_threshold, search_radius=gcfg.search_radius,
                )  # fmt: skip
            elif gcfg.criterion != "distance":
                raise ConfigError(f"gt.criterion must be distance|overlap, got {gcfg.criterion}")
            return gt

        return cached_ground_truth(path, build)

    for dn in denoisers:
        denoise = None
        for_seqs = ([val_seq] if val_seq else []) + sequences
        per_method: dict[str, dict] = {m: {} for m in loops}
        thresholds: dict[str, float | None] = {m: None for m in loops}
        for s in for_seqs:
            seq = KittiSequence(val_root if s == val_seq else root, s)
            if seq.poses is None:
                raise ConfigError(f"{seq.path}: loop-closure evaluation needs ground-truth poses")
            sensor = sensor_for(cfg, seq)
            if denoise is None and dn != "none":
                denoise = make_denoiser(dn, sensor)
            kfs = keyframes_from_ground_truth(
                seq, min_distance=kcfg.min_distance, every=kcfg.every,
                max_keyframes=kcfg.max_keyframes, local_map_frames=kcfg.local_map_frames,
                denoise=denoise, progress=cfg.progress,
            )  # fmt: skip
            gt = ground_truth(seq, kfs, sensor)
            for m in loops:
                det = run_detector(make_detector(m, cfg, sensor), kfs, cfg.progress, f"{m} {s}")
                correct, has_loop = judge(det, gt)
                label = m if dn == "none" else f"{m}+{dn}"
                if s == val_seq:
                    _, thr = f1_max(pr_curve(det.score, correct, has_loop))
                    thresholds[m] = thr if math.isfinite(thr) else None
                    per_method[m][f"val:{s}"] = sequence_metrics(det, gt, thresholds[m])
                    continue
                write_detections(out_dir / "detections" / f"{label}_{s}.csv", det, kfs,
                                 correct, has_loop)  # fmt: skip
                metrics = sequence_metrics(det, gt, thresholds[m] if val_seq else None)
                per_method[m][s] = metrics
                curves[s][label] = {
                    k: v.tolist() for k, v in pr_curve(det.score, correct, has_loop).items()
                }
                console.print(
                    f"[bold]{label:>22}[/] seq {s}: loops {metrics['loops']:4d}  "
                    f"P {metrics.get('precision', float('nan')):.3f}  "
                    f"R {metrics.get('recall', float('nan')):.3f}  F1max {metrics['f1_max']:.3f}  "
                    f"R@1 {metrics['recall_at_1']:.3f}  {metrics['query_time_ms']:.1f} ms/query"
                )
                # Write as we go: a crash loses nothing already computed.
                (out_dir / "results.json").write_text(json.dumps(
                    {"results": {**results, label: per_method[m]}, "partial": True}, indent=1,
                    default=float))  # fmt: skip
        for m in loops:
            results[m if dn == "none" else f"{m}+{dn}"] = per_method[m]

    for s in sequences:
        if curves[s]:
            plot_pr(out_dir / f"pr_{s}.png", curves[s], s)
    summary = {
        "dataset_root": str(root),
        "sequences": sequences,
        "val_sequence": val_seq,
        "val_root": str(val_root),
        "ground_truth": OmegaConf.to_container(gcfg, resolve=True),
        "keyframes": OmegaConf.to_container(kcfg, resolve=True),
        "results": results,
        "curves": curves,
        "time_s": time.perf_counter() - t_start,
    }
    (out_dir / "results.json").write_text(json.dumps(summary, indent=1, default=float))
    table = markdown_table(results, sequences)
    (out_dir / "table.md").write_text(table)
    console.print(table)
    console.print(f"results -> {out_dir} ({summary['time_s']:.0f} s)")


if __name__ == "__main__":
    sys.argv = [sys.argv[0], *rewrite_argv(sys.argv[1:])]
    main()
