"""The real-data checks of the denoisers (``scripts/bench_real.py``, ``configs/bench_real.yaml``).

- **KITTI** (``kitti00_first16``: real HDL-64E scans with ground-truth poses, few ghosts): the
  fraction of points each denoiser removes from the keyframe local maps as ``pipeline=full``
  cuts them (its keyframe rule on the ground-truth poses, the scans since the previous keyframe
  merged in the keyframe's frame at its local-map voxel, first point per voxel; KITTI's HDL-64E
  scan correction applied first), and from every single scan at the same voxel.
- **WADS** (``wads_sample``: one real scan in falling snow, SemanticKITTI-style labels): the
  precision / recall / F1 of the removed points against the label map's noise (110 falling
  snow) and the fraction of real points kept, with intensities as a user reads them (the
  contract of :mod:`dlc.io.intensity`, ``auto``: 0-255 -> divided by 255) and raw (the file's
  0-255 values), on the scan as recorded and voxel-thinned. Every labelled scan of the folder
  is scored (the whole WADS sequence where a user has it), and again changed as other sensors
  and drivers would give it (``wads.augment``: an intensity gain, random thinning, range
  noise): rows for validation, which the targets do not read.

- **Narrow field of view** (``real_livox_hku2``: a real Livox-type recording as a folder of
  keyframe clouds with another SLAM system's poses and times, returning to its start): run as a
  user runs it, ``run_slam`` with ``dataset=generic`` and only ``narrow.overrides``
  (``pipeline=full denoiser=dnet loop=lcnet``), every other setting the default. Its odometry
  ATE, its revisits linked by an accepted loop (Table II's count: keyframes within 4 m of one
  at least 30 s older, :func:`dlc.eval.slam_loops.loop_closure_counts`) and its false loops
  (accepted between keyframes more than 4 m apart), and the fraction of points D-Net removes
  from its keyframe maps (a clean scene: no noise labels).

Every D-Net checkpoint of ``checkpoints`` gets its rows and its pass / fail line per target
(``targets``), beside SOR, ROR and DROR with their shipped defaults. Results go to
``out_dir``: ``results.json`` and ``results.md``.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from dlc.denoise.base import Denoiser
from dlc.errors import ConfigError, DataError
from dlc.eval.denoise_maps import apply_intensity, frame_labels, intensity_scale
from dlc.eval.denoise_metrics import LabelMap, prf, real_kept, removal_counts
from dlc.eval.denoising import build_denoisers
from dlc.eval.script_config import compose_option
from dlc.geometry.voxel import voxel_downsample_indices
from dlc.io.intensity import RAW
from dlc.markdown import markdown_table

log = logging.getLogger(__name__)

#: a cloud to score: points ``(N, 4)`` and the noise mask of its labels (None: unlabelled)
Cloud = tuple[np.ndarray, np.ndarray | None]


def checkpoint_labels(paths: Sequence[str]) -> dict[str, str]:
    """Row label -> checkpoint: ``dnet`` for one, else ``dnet[<file stem>]`` (``<folder>/<stem>``
    where stems repeat, e.g. two runs' ``best.ckpt``)."""
    paths = [str(p) for p in paths]
    if len(paths) == 1:
        return {"dnet": paths[0]}
    stems = [Path(p).stem for p in paths]
    names = [
        f"{Path(p).parent.name}/{s}" if stems.count(s) > 1 else s
        for p, s in zip(paths, stems, strict=True)
    ]
    if len(set(names)) < len(names):
        raise ConfigError(f"checkpoints={paths}: give each checkpoint a distinct file")
    return {f"dnet[{n}]": p for n, p in zip(names, paths, strict=True)}


def score_clouds(denoiser: Denoiser, clouds: Iterable[Cloud]) -> dict:
    """Pooled over ``clouds``: points, removed fraction, seconds and, when they are labelled,
    precision / recall / F1 of the removed points and the fraction of real points kept."""
    n = kept = 0
    seconds = 0.0
    counts = {"tp": 0, "fp": 0, "fn": 0, "tn": 0}
    labelled, count = True, 0
    for points, noise in clouds:
        res = denoiser(points)
        count += 1
        n, kept, seconds = n + len(points), kept + int(res.kept.sum()), seconds + res.seconds
        if noise is None:
            labelled = False
        else:
            counts = {k: v + removal_counts(res.kept, noise)[k] for k, v in counts.items()}
    out = {"clouds": count, "points": n, "removed": 1.0 - kept / max(n, 1),
           "ms_per_10k": 1e7 * seconds / max(n, 1)}  # fmt: skip
    if labelled:
        out.update(prf(counts), real_kept=real_kept(counts), **counts)
    return out


def local_maps(poses: np.ndarray, scans: Sequence[np.ndarray], keyframes: Mapping) -> list:
    """The keyframe local maps ``pipeline=full`` cuts from ``scans`` along ``poses``
    (world_T_lidar): its keyframe rule (``distance_m`` / ``rotation_deg``), the scans since the
    previous keyframe merged in the keyframe's frame at ``voxel_size_m``."""
    from dlc.keyframes import keyframe_windows, merge_local_map

    voxel = float(keyframes["voxel_size_m"])
    wins = keyframe_windows(poses, keyframes["distance_m"], keyframes["rotation_deg"])
    return [
        merge_local_map(poses[last], poses[first : last + 1], scans[first : last + 1], voxel)[0]
        for first, last in wins
    ]


def kitti_clouds(
    folder: Path, cfg: DictConfig, keyframes: Mapping
) -> tuple[dict[str, list[Cloud]], float | None]:
    """``local maps`` (``keyframes``: the pipeline's ``distance_m`` / ``rotation_deg`` /
    ``voxel_size_m``) and ``single scans`` (``cfg.scan_voxel_m``) of a KITTI-layout sequence
    with poses (its first ``cfg.frames``; null: all), scans corrected (``cfg.scan_correction``)
    and intensities per ``cfg.intensity_scale``; and the intensity scale used."""
    from dlc.io import KittiSequence
    from dlc.io.frame import FirstFrames
    from dlc.slam.odometry import correct_scan

    seq = FirstFrames(KittiSequence(folder, str(cfg.sequence), intensity_scale=RAW), cfg.frames)
    if seq.poses is None:
        raise DataError(seq.path, "the KITTI check needs ground-truth poses (poses/XX.txt)")
    scans = [correct_scan(f.points, str(cfg.scan_correction)) for f in seq]
    scale = intensity_scale(cfg.intensity_scale, scans[0])
    scans = [apply_intensity(s, scale) for s in scans]
    maps = local_maps(seq.poses, scans, keyframes)
    singles = [s[voxel_downsample_indices(s, float(cfg.scan_voxel_m))] for s in scans]
    log.info("KITTI %s: %d keyframe maps from %d scans", seq.path, len(maps), len(scans))
    clouds = {"local maps": [(m, None) for m in maps], "single scans": [(s, None) for s in singles]}
    return clouds, scale


def wads_clouds(folder: Path, cfg: DictConfig) -> dict[tuple[str, float], tuple]:
    """The labelled scans of a folder (each with its ``.label``; noise per ``cfg.label_map``)
    per ``(intensity setting, voxel)`` of ``cfg.intensity`` x ``cfg.voxels_m`` (0: as
    recorded): ``(scale used or None for raw, [clouds])``; the scale is resolved from the
    first scan."""
    from dlc.io import GenericFolderSequence

    seq = GenericFolderSequence(folder, intensity_scale=RAW)  # scaled per cfg.intensity below
    label_map = LabelMap.from_config(compose_option("label_map", str(cfg.label_map)))
    scans = []
    for i, frame in enumerate(seq):
        labels = frame_labels(seq, i, frame)
        if labels is None:
            raise DataError(seq.frame_path(i), "the WADS check needs a .label beside each scan")
        scans.append((frame.points, label_map.is_noise(labels)))
    out = {}
    for setting in cfg.intensity:
        scale = intensity_scale(setting, scans[0][0])
        for voxel in cfg.voxels_m:
            clouds = []
            for points, noise in scans:
                keep = voxel_downsample_indices(points, voxel) if voxel > 0 else slice(None)
                clouds.append((apply_intensity(points[keep], scale), noise[keep]))
            out[(str(setting), float(voxel))] = (scale, clouds)
    return out


def augment_cloud(points: np.ndarray, noise: np.ndarray, augment: Mapping,
                  rng: np.random.Generator) -> Cloud:  # fmt: skip
    """``(points, noise)`` changed by one ``wads.augment`` entry: ``gain`` multiplies the
    intensities (clipped to [0, 1]), ``keep`` keeps that random fraction of the points,
    ``range_sigma_m`` adds Gaussian noise along each point's ray (metres)."""
    from dlc.data.augment import scale_intensity

    if "gain" in augment:
        points = scale_intensity(points, float(augment["gain"]))
    if "keep" in augment:
        keep = rng.random(len(points)) < float(augment["keep"])
        points, noise = points[keep], noise[keep]
    if "range_sigma_m" in augment:
        points = np.array(points, dtype=np.float32, copy=True)
        r = np.linalg.norm(points[:, :3], axis=1, keepdims=True)
        step = rng.normal(0.0, float(augment["range_sigma_m"]), (len(points), 1))
        points[:, :3] *= (1.0 + step / np.maximum(r, 1e-6)).astype(np.float32)
    return points, noise


def kitti_rows(folder: Path, cfg: DictConfig, denoisers: Mapping[str, Denoiser]) -> list[dict]:
    """One row per (cloud kind, method) of the KITTI check."""
    keyframes = compose_option("pipeline", str(cfg.pipeline)).keyframes
    clouds, scale = kitti_clouds(folder, cfg.kitti, keyframes)
    rows = []
    for kind, kind_clouds in clouds.items():
        voxel = keyframes.voxel_size_m if kind == "local maps" else cfg.kitti.scan_voxel_m
        for name, den in denoisers.items():
            rows.append({"data": f"KITTI {kind}", "intensity": str(cfg.kitti.intensity_scale),
                         "scale": scale, "voxel_m": float(voxel), "method": name,
                         **score_clouds(den, kind_clouds)})  # fmt: skip
    return rows


def wads_rows(folder: Path, cfg: DictConfig, denoisers: Mapping[str, Denoiser],
              dnets: Iterable[str]) -> list[dict]:  # fmt: skip
    """One row per (intensity, voxel, method) of the WADS check; the classical filters ignore
    intensity, so they run on the first intensity setting only."""
    rows = []
    first = str(cfg.wads.intensity[0])
    found = wads_clouds(folder, cfg.wads)
    for (setting, voxel), (scale, clouds) in found.items():
        for name, den in denoisers.items():
            if setting == first or name in dnets:
                rows.append({"data": "WADS snow scan", "intensity": setting, "scale": scale,
                             "voxel_m": voxel, "method": name,
                             **score_clouds(den, clouds)})  # fmt: skip
    target = (str(cfg.targets.wads_intensity), float(cfg.targets.wads_voxel_m))
    scale, clouds = found.get(target, (None, []))
    for i, augment in enumerate(cfg.wads.get("augment") or []):
        rng = np.random.default_rng([int(cfg.wads.get("augment_seed", 0)), i])
        changed = [augment_cloud(p, n, augment, rng) for p, n in clouds]
        for name, den in denoisers.items():
            rows.append({"data": f"WADS snow scan, {augment['name']}", "intensity": target[0],
                         "scale": scale, "voxel_m": target[1], "method": name,
                         **score_clouds(den, changed)})  # fmt: skip
    return rows


def narrow_field_row(folder: Path, cfg: DictConfig, out_dir: Path) -> dict:
    """The real narrow-field recording run by ``run_slam`` as a user runs it (see the module
    docstring) into ``out_dir/narrow_field``: ATE, revisits, linked, false loops."""
    from dlc.eval.run import run_and_score
    from dlc.eval.script_config import compose_script
    from dlc.eval.slam_loops import loop_closure_counts
    from dlc.slam.pipeline import build_pipeline

    run_dir = out_dir / "narrow_field"
    overrides = ["dataset=generic", f"dataset.path={folder / cfg.scans}",
                 f"dataset.poses={folder / cfg.poses}", f"dataset.times={folder / cfg.times}",
                 *[str(o) for o in cfg.overrides], f"out_dir={run_dir}"]  # fmt: skip
    run_cfg = compose_script("run_slam", overrides)
    sequence = instantiate(run_cfg.dataset)
    pipeline = build_pipeline(run_cfg, sequence, "generic")
    metrics = run_and_score(pipeline, sequence, run_dir, progress=bool(cfg.progress),
                            plots=True, overwrite=True)  # fmt: skip
    counts = loop_closure_counts(run_dir, sequence.poses, np.asarray(sequence.times, float))
    maps = local_maps(sequence.poses, [f.points for f in sequence], run_cfg.pipeline.keyframes)
    dnet = score_clouds(instantiate(run_cfg.denoiser), [(m, None) for m in maps])
    return {"data": "real narrow-field recording", "command": "run_slam " + " ".join(overrides),
            "ate_rmse_m": metrics["ate_rmse_m"], "odometry_max_range_m":
            pipeline.front_end.config.data.max_range, "revisits": counts["revisits"],
            "linked": counts["success"], "accepted": counts["accepted"],
            "false_loops": counts["false"],
            "denoiser": next((o.split("=", 1)[1] for o in overrides
                              if o.startswith("denoiser=")), "none"),
            "denoiser_removed": dnet["removed"]}  # fmt: skip


def narrow_field_checks(row: Mapping, targets: Mapping) -> list[dict]:
    """ATE at most ``narrow_max_ate_m``, at least ``narrow_min_linked`` of the revisits
    linked, no false loop."""
    share = row["linked"] / row["revisits"] if row["revisits"] else 0.0
    return [
        {"method": "defaults", "check": "narrow field: odometry ATE [m]",
         "value": row["ate_rmse_m"], "target": f"<= {targets.narrow_max_ate_m}",
         "passed": row["ate_rmse_m"] <= targets.narrow_max_ate_m},
        {"method": "defaults", "check": f"narrow field: revisits linked ({row['linked']} of "
         f"{row['revisits']})", "value": share, "target": f">= {targets.narrow_min_linked}",
         "passed": row["revisits"] > 0 and share >= targets.narrow_min_linked},
        {"method": "defaults", "check": "narrow field: false loops", "value": row["false_loops"],
         "target": "= 0", "passed": row["false_loops"] == 0},
    ]  # fmt: skip


def narrow_table(row: Mapping) -> str:
    """The narrow-field run as a Markdown table."""
    removed = _pct(row["denoiser_removed"])
    body = [[row["data"], f"{row['odometry_max_range_m']:g}", f"{row['ate_rmse_m']:.3f}",
             str(row["revisits"]), str(row["linked"]), str(row["accepted"]),
             str(row["false_loops"]), removed]]  # fmt: skip
    header = ["data", "odometry range [m]", "ATE [m]", "revisits", "linked", "loops accepted",
              "false loops", f"{row['denoiser']}: removed from its keyframe maps [%]"]  # fmt: skip
    return markdown_table(header, body, "lrrrrrrr")


def find_row(rows: Sequence[Mapping], **match) -> Mapping | None:
    """The first row whose fields equal ``match``."""
    return next((r for r in rows if all(r.get(k) == v for k, v in match.items())), None)


def checks(rows: Sequence[Mapping], dnets: Iterable[str], classical: Iterable[str],
           targets: Mapping) -> list[dict]:  # fmt: skip
    """Pass / fail per D-Net row label and target: KITTI local maps removed at most
    ``kitti_max_removed``; on the WADS row (``wads_intensity``, ``wads_voxel_m``) F1 at least
    ``wads_min_f1`` and above every classical filter, real points kept at least
    ``wads_min_real_kept``. A check whose data were skipped is absent."""
    out = []
    wads = {"data": "WADS snow scan", "intensity": str(targets.wads_intensity),
            "voxel_m": float(targets.wads_voxel_m)}  # fmt: skip
    for d in dnets:
        kitti = find_row(rows, data="KITTI local maps", method=d)
        if kitti is not None:
            out.append({"method": d, "check": "KITTI local maps: removed",
                        "value": kitti["removed"], "target": f"<= {targets.kitti_max_removed}",
                        "passed": kitti["removed"] <= targets.kitti_max_removed})  # fmt: skip
        row = find_row(rows, method=d, **wads)
        if row is None:
            continue
        others = [r for c in classical if (r := find_row(rows, method=c, **wads)) is not None]
        best = max(others, key=lambda r: r["f1"], default=None)
        out += [
            {"method": d, "check": "WADS F1", "value": row["f1"],
             "target": f">= {targets.wads_min_f1}", "passed": row["f1"] >= targets.wads_min_f1},
            {"method": d, "check": "WADS real points kept", "value": row["real_kept"],
             "target": f">= {targets.wads_min_real_kept}",
             "passed": row["real_kept"] >= targets.wads_min_real_kept},
        ]  # fmt: skip
        if best is not None:
            out.append({"method": d, "check": "WADS F1 above SOR/ROR/DROR", "value": row["f1"],
                        "target": f"> {best['method']} {best['f1']:.3f}",
                        "passed": row["f1"] > best["f1"]})  # fmt: skip
    return out


def _intensity(row: Mapping) -> str:
    """``auto (/255)``: the setting and the scale it divided by; ``raw``: as the files hold."""
    return row["intensity"] if row["scale"] is None else f"{row['intensity']} (/{row['scale']:g})"


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f}"


def _num(row: Mapping, key: str) -> str:
    return f"{row[key]:.3f}" if key in row else "n/a"


def rows_table(rows: Sequence[Mapping]) -> str:
    """The rows as a Markdown table (precision / recall / F1 / real kept ``n/a`` unlabelled)."""
    header = ["data", "intensity", "voxel [m]", "method", "clouds", "points", "removed [%]",
              "precision", "recall", "F1", "real kept [%]", "ms / 10k pts"]  # fmt: skip
    body = [
        [r["data"], _intensity(r), f"{r['voxel_m']:g}" if r["voxel_m"] else "as recorded",
         r["method"], str(r["clouds"]), str(r["points"]), _pct(r["removed"]), _num(r, "precision"),
         _num(r, "recall"), _num(r, "f1"), _pct(r.get("real_kept")), f"{r['ms_per_10k']:.0f}"]
        for r in rows
    ]  # fmt: skip
    return markdown_table(header, body, "lllllrrrrrrr")


def checks_table(results: Sequence[Mapping]) -> str:
    """The checks as a Markdown table."""
    body = [[c["method"], c["check"], f"{c['value']:.3f}", c["target"],
             "PASS" if c["passed"] else "FAIL"] for c in results]  # fmt: skip
    return markdown_table(["method", "check", "value", "target", "result"], body)


def _present(folder: Path, what: str, skipped: list[str]) -> bool:
    """Whether ``folder`` exists; else a message is printed and added to ``skipped``."""
    if folder.is_dir():
        return True
    skipped.append(f"{what} check skipped: {folder} not found (set shared=)")
    print(skipped[-1])
    return False


def run(cfg: DictConfig) -> dict:
    """The checks of ``configs/bench_real.yaml``: prints the tables, writes ``results.json``
    and ``results.md`` under ``cfg.out_dir``; returns what ``results.json`` holds. Data that
    are absent under ``cfg.shared`` are skipped with a message (``skipped``)."""
    import torch

    torch.set_num_threads(int(cfg.threads))
    shared = Path(cfg.shared)
    dnets = checkpoint_labels(cfg.checkpoints)
    classical = [str(c) for c in cfg.classical]
    node = OmegaConf.create(
        {"denoisers": classical, "dnet_checkpoint": None, "dnet_variants": dnets}
    )
    denoisers = build_denoisers(node)
    rows, skipped = [], []
    out_dir = Path(cfg.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    kitti, wads = shared / str(cfg.kitti.folder), shared / str(cfg.wads.folder)
    narrow = shared / str(cfg.narrow.folder)
    if _present(kitti, "KITTI", skipped):
        rows += kitti_rows(kitti, cfg, denoisers)
    if _present(wads, "WADS", skipped):
        rows += wads_rows(wads, cfg, denoisers, dnets)
    found = checks(rows, dnets, classical, cfg.targets)
    narrow_row = None
    if cfg.narrow.enabled and _present(narrow, "narrow-field", skipped):
        narrow_row = narrow_field_row(narrow, cfg.narrow, out_dir)
        found += narrow_field_checks(narrow_row, cfg.targets)
    results = {"rows": rows, "narrow_field": narrow_row, "checks": found,
               "skipped": skipped, "checkpoints": dnets,
               "config": OmegaConf.to_container(cfg, resolve=True)}  # fmt: skip
    (out_dir / "results.json").write_text(json.dumps(results, indent=2))
    legend = [f"- {label} = {path}" for label, path in dnets.items()]
    parts = ["# Real-data checks", "", *legend, *[f"- {s}" for s in skipped], "",
             rows_table(rows), ""]  # fmt: skip
    if narrow_row is not None:
        parts += [f"`{narrow_row['command']}`", "", narrow_table(narrow_row), ""]
    text = "\n".join([*parts, checks_table(results["checks"])])
    (out_dir / "results.md").write_text(text)
    print(text)
    print(f"results in {out_dir}")
    return results
