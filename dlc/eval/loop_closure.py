"""Loop-closure precision/recall, KITTI style, for every detector x denoiser
(``scripts/eval_loop_closure.py``, ``configs/eval_loop_closure.yaml``).

Keyframes come from the ground-truth poses (:func:`dlc.eval.loop_detection.
keyframes_from_ground_truth`), optionally cleaned by a denoiser. The operating threshold of
each (detector, denoiser) is the F1max threshold on ``val_sequence`` (a training-side
sequence, never a test one). :func:`evaluate` writes ``results.json``, ``table.md``,
``detections/<method>_<seq>.csv`` and ``pr_<seq>.png`` (see :mod:`dlc.eval.loop_report`).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hydra.errors import InstantiationException
from hydra.utils import instantiate, to_absolute_path
from omegaconf import DictConfig, OmegaConf

from dlc import pr
from dlc.cache import cache_key
from dlc.denoise.base import Denoiser
from dlc.errors import ConfigError
from dlc.eval.loop_detection import keyframes_from_ground_truth, make_detector, run_detector
from dlc.eval.loop_ground_truth import (
    LoopGroundTruth,
    cached_ground_truth,
    distance_ground_truth,
    overlap_ground_truth,
)
from dlc.eval.loop_metrics import judge, pr_curve, sequence_metrics
from dlc.eval.loop_report import loop_tables, plot_pr, write_detections
from dlc.eval.script_config import compose_option, sequence_name
from dlc.io import KittiSequence
from dlc.loop.base import LoopDetector
from dlc.loop.range_image import gt_projection_for, sequence_sensor

log = logging.getLogger(__name__)

#: ``sequences=auto``: those of these that exist under the dataset root
DEFAULT_SEQUENCES = ("00", "02", "05", "08", "60", "70")


@dataclass
class Split:
    """Where the test sequences and the threshold (validation) sequence live."""

    root: Path
    sequences: list[str]
    val_root: Path
    val_sequence: str | None
    #: sensor name -> (root, validation sequences) for test sequences of that sensor
    sensor_val: dict[str, tuple[Path, tuple[str, ...]]] = field(default_factory=dict)

    def val_for(self, sensor_name: str) -> tuple[Path, tuple[str, ...]] | None:
        """The validation sequences whose pooled F1max threshold a test sequence of
        ``sensor_name`` is scored at: the sensor's own (``sensor_val_sequences``), else
        ``val_sequence``."""
        if sensor_name in self.sensor_val:
            return self.sensor_val[sensor_name]
        return (self.val_root, (self.val_sequence,)) if self.val_sequence else None


def resolve_sequences(cfg: DictConfig, root: Path) -> list[str]:
    """``cfg.sequences`` as names; ``auto``: the :data:`DEFAULT_SEQUENCES` under ``root``."""
    if cfg.sequences == "auto":
        found = [s for s in DEFAULT_SEQUENCES if (root / "sequences" / s).is_dir()]
        if not found:
            raise ConfigError(
                f"{root}/sequences has none of {list(DEFAULT_SEQUENCES)}; set sequences="
            )
        return found
    return [sequence_name(s) for s in cfg.sequences]


def pick_val_root(cfg: DictConfig, root: Path) -> Path:
    """``val_root=auto``: simulator data (meta.yaml) -> the LC-Net training-side root
    ``synthetic_val_root`` when it exists; otherwise the dataset root (e.g. KITTI 06)."""
    v = cfg.val_root
    if v not in (None, "auto"):
        return Path(to_absolute_path(str(v)))
    if v == "auto":
        sim = any((root / "sequences").glob("*/meta.yaml"))
        alt = Path(to_absolute_path(str(cfg.synthetic_val_root or "")))
        if sim and (alt / "sequences").is_dir():
            return alt
    return root


def pick_val_sequence(cfg: DictConfig, root: Path, test_root: Path) -> str | None:
    """The threshold sequence under ``root``; ``auto``: 19, else 06; ``none``: no threshold."""
    v = cfg.val_sequence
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
    v = sequence_name(v)
    if root == test_root and v in resolve_sequences(cfg, test_root):
        raise ConfigError(f"val_sequence={v} is a test sequence; choose a training-side one")
    return v


def pick_sensor_val(cfg: DictConfig, root: Path) -> dict[str, tuple[Path, tuple[str, ...]]]:
    """``sensor_val_sequences`` under ``sensor_val_root`` (a sequence or a list per sensor;
    those that exist), used when ``val_sequence=auto`` on simulator data whose sensor is read
    from meta.yaml."""
    if cfg.val_sequence != "auto" or not cfg.sensor_from_meta or not cfg.get("sensor_val_root"):
        return {}
    if not any((root / "sequences").glob("*/meta.yaml")):
        return {}
    vroot = Path(to_absolute_path(str(cfg.sensor_val_root)))
    out = {}
    for name, given in (cfg.get("sensor_val_sequences") or {}).items():
        names = [given] if isinstance(given, (str, int)) else list(given)
        found = tuple(n for n in map(sequence_name, names) if (vroot / "sequences" / n).is_dir())
        if found:
            out[str(name)] = (vroot, found)
        else:
            log.warning(
                "no %s/sequences/%s: %s test sequences use val_sequence's threshold "
                "(python scripts/make_synthetic.py suite=sensors)", vroot, names, name,
            )  # fmt: skip
    return out


def resolve_split(cfg: DictConfig) -> Split:
    root = Path(to_absolute_path(str(cfg.dataset.root)))
    val_root = pick_val_root(cfg, root)
    sequences = resolve_sequences(cfg, root)
    sensor_val = pick_sensor_val(cfg, root)
    for name, (vroot, vals) in sensor_val.items():
        for v in vals:
            if vroot == root and v in sequences:
                raise ConfigError(
                    f"sequence {v} is a validation sequence of {name} (sensor_val_sequences): "
                    "evaluate it with val_sequence=none, or leave it out of sequences="
                )
    return Split(root, sequences, val_root, pick_val_sequence(cfg, val_root, root),
                 sensor_val)  # fmt: skip


def build_denoiser(name: str, overrides: Mapping | None = None) -> Denoiser | None:
    """The ``configs/denoiser`` option ``name`` with ``overrides`` merged in (e.g. the
    script's ``denoiser_overrides.<name>``); None for ``none`` (clouds as read)."""
    if name == "none":
        return None
    try:
        return instantiate(compose_option("denoiser", name, overrides))
    except InstantiationException as err:  # Hydra wraps the denoiser's own ConfigError
        cause = err.__cause__
        if not isinstance(cause, ConfigError) or "operating_point" not in str(cause):
            raise
        raise ConfigError(
            f"{cause}; python scripts/calibrate_keyframe_denoiser.py checkpoint=<it> adds the "
            f"single-scan one, or denoiser_overrides.{name}.operating_point=null cleans the "
            "keyframes at its local-map threshold"
        ) from None


def build_detector(name: str, cfg: DictConfig, sensor: dict) -> LoopDetector:
    """The ``configs/loop`` option ``name`` with the script's candidate exclusion
    (``min_time_gap_s``, ``min_travelled_m``), then ``loop_overrides.<name>`` and, for
    ``lcnet``, ``lcnet_checkpoint``."""
    exclusion = {"min_time_gap_s": cfg.min_time_gap_s, "min_travelled_m": cfg.min_travelled_m}
    overrides = OmegaConf.merge(exclusion, (cfg.loop_overrides or {}).get(name) or {})
    node = compose_option("loop", name, overrides)
    if name == "lcnet" and cfg.lcnet_checkpoint:
        node.checkpoint = str(cfg.lcnet_checkpoint)
    return make_detector(node, sensor)


def sensor_for(cfg: DictConfig, seq: KittiSequence) -> dict:
    """The sensor config: the sequence's meta.yaml sensor (simulator) if asked, else sensor=."""
    sensor = OmegaConf.to_container(cfg.sensor, resolve=True)
    return sequence_sensor(seq, sensor) if cfg.sensor_from_meta else sensor


def ground_truth(
    cfg: DictConfig, root: Path, seq: KittiSequence, keyframes: list, sensor: dict
) -> LoopGroundTruth:
    """Loop ground truth of ``keyframes`` by ``gt.criterion`` (distance | overlap), cached
    under ``cache_dir`` (null: not cached)."""
    gcfg, kcfg = cfg.gt, cfg.keyframes
    ids = np.array([k.frame_index for k in keyframes])
    poses = np.stack([k.pose for k in keyframes])
    times = np.array([k.time for k in keyframes])
    params = dict(root=str(root), seq=seq.name, ids=ids.tolist(), crit=gcfg.criterion,
                  d=gcfg.max_distance, gap=gcfg.min_time_gap, trav=gcfg.min_travelled_m,
                  thr=gcfg.overlap_threshold, lmf=kcfg.local_map_frames)  # fmt: skip
    cache_dir = Path(to_absolute_path(cfg.cache_dir)) if cfg.cache_dir else None
    path = cache_dir / f"loopgt_{seq.name}_{cache_key(**params)}.npz" if cache_dir else None

    def build() -> LoopGroundTruth:
        gt = distance_ground_truth(ids, poses, times, gcfg.max_distance, gcfg.min_time_gap,
                                   gcfg.min_travelled_m)  # fmt: skip
        if gcfg.criterion == "overlap":
            proj = gt_projection_for(seq, sensor, gcfg.rows, gcfg.cols,
                                     np.asarray(keyframes[0].local_map))  # fmt: skip
            gt = overlap_ground_truth(
                gt, lambda i: np.asarray(keyframes[i].local_map), proj,
                threshold=gcfg.overlap_threshold, search_radius=gcfg.search_radius,
            )  # fmt: skip
        elif gcfg.criterion != "distance":
            raise ConfigError(f"gt.criterion must be distance|overlap, got {gcfg.criterion}")
        return gt

    return cached_ground_truth(path, build)


def method_label(loop: str, denoiser: str) -> str:
    """Row label of a (detector, denoiser) pair: ``lcnet``, ``lcnet+dnet``."""
    return loop if denoiser == "none" else f"{loop}+{denoiser}"


class _Run:
    """One evaluation: results and PR curves filled per denoiser, written as they come."""

    def __init__(self, cfg: DictConfig, split: Split, out_dir: Path):
        from rich.console import Console

        self.cfg, self.split, self.out_dir = cfg, split, out_dir
        self.loops = [str(x) for x in cfg.loops]
        self.console = Console()
        self.results: dict[str, dict] = {}
        self.curves: dict[str, dict[str, dict]] = {s: {} for s in split.sequences}
        self._denoiser: Denoiser | None = None  # of the current denoiser pass
        #: per validation sequence (root, name), the detectors' thresholds of the current pass
        self._validated: dict[tuple[Path, tuple[str, ...]], dict[str, float | None]] = {}

    def denoiser_pass(self, dn: str) -> None:
        """Every detector on the test sequences, keyframes cleaned by denoiser ``dn`` (built
        once, on the first sequence); each test sequence's operating threshold is the F1max
        threshold on its validation sequence (:meth:`_validation`)."""
        cfg, split = self.cfg, self.split
        self._denoiser, self._validated = None, {}  # per denoiser pass
        per_method: dict[str, dict] = {m: {} for m in self.loops}
        for s in split.sequences:
            seq, sensor, kfs, gt = self._prepare(split.root, s, dn)
            val = split.val_for(str(sensor.get("name", "")))
            thresholds = self._validation(val, dn, per_method) if val else None
            for m in self.loops:
                det = run_detector(build_detector(m, cfg, sensor), kfs, cfg.progress, f"{m} {s}")
                correct, has_loop = judge(det, gt)
                label = method_label(m, dn)
                write_detections(self.out_dir / "detections" / f"{label}_{s}.csv", det, kfs,
                                 correct, has_loop)  # fmt: skip
                per_method[m][s] = metrics = sequence_metrics(
                    det, gt, thresholds[m] if thresholds else None
                )
                if val:
                    metrics["val_sequence"] = f"{val[0].name}/{'+'.join(val[1])}"
                self.curves[s][label] = {
                    k: v.tolist() for k, v in pr_curve(det.score, correct, has_loop).items()
                }
                self._report(label, s, metrics)
                # Write as we go: a crash loses nothing already computed.
                partial = {**self.results, label: per_method[m]}
                self.write_results({"results": partial, "partial": True})
        for m in self.loops:
            self.results[method_label(m, dn)] = per_method[m]

    def _prepare(self, root: Path, s: str, dn: str) -> tuple:
        """``(sequence, sensor, keyframes, ground truth)`` of ``root/sequences/s``."""
        cfg = self.cfg
        seq = KittiSequence(root, s)
        if seq.poses is None:
            raise ConfigError(f"{seq.path}: loop-closure evaluation needs ground-truth poses")
        sensor = sensor_for(cfg, seq)
        if self._denoiser is None and dn != "none":
            self._denoiser = build_denoiser(dn, (cfg.get("denoiser_overrides") or {}).get(dn))
        kcfg = cfg.keyframes
        kfs = keyframes_from_ground_truth(
            seq, min_distance=kcfg.min_distance, every=kcfg.every,
            max_keyframes=kcfg.max_keyframes, local_map_frames=kcfg.local_map_frames,
            denoiser=self._denoiser, progress=cfg.progress,
        )  # fmt: skip
        return seq, sensor, kfs, ground_truth(cfg, self.split.root, seq, kfs, sensor)

    def _validation(self, val: tuple[Path, tuple[str, ...]], dn: str, per_method: dict) -> dict:
        """Per detector, the F1max threshold over the pooled queries of the validation
        sequences ``val`` (root, names), computed once per denoiser pass; each sequence's
        metrics at it go under ``val:<name>``."""
        if val in self._validated:
            return self._validated[val]
        root, names = val
        prepared = [(v, *self._prepare(root, v, dn)[1:]) for v in names]
        out: dict[str, float | None] = {}
        for m in self.loops:
            runs = []
            for v, sensor, kfs, gt in prepared:
                det = run_detector(build_detector(m, self.cfg, sensor), kfs, self.cfg.progress,
                                   f"{m} val {v}")  # fmt: skip
                runs.append((v, det, gt, *judge(det, gt)))
            pooled = [np.concatenate([r[i] for r in runs]) for i in (3, 4)]
            scores = np.concatenate([r[1].score for r in runs])
            _, thr = pr.max_f1(pr_curve(scores, *pooled))
            out[m] = thr if math.isfinite(thr) else None
            for v, det, gt, _, _ in runs:
                per_method[m][f"val:{v}"] = sequence_metrics(det, gt, out[m])
        self._validated[val] = out
        return out

    def _report(self, label: str, s: str, metrics: dict) -> None:
        self.console.print(
            f"[bold]{label:>22}[/] seq {s}: loops {metrics['loops']:4d}  "
            f"P {metrics.get('precision', float('nan')):.3f}  "
            f"R {metrics.get('recall', float('nan')):.3f}  F1max {metrics['f1_max']:.3f}  "
            f"R@1 {metrics['recall_at_1']:.3f}  {metrics['query_time_ms']:.1f} ms/query"
        )

    def write_results(self, content: dict) -> None:
        (self.out_dir / "results.json").write_text(json.dumps(content, indent=1, default=float))


def evaluate(cfg: DictConfig) -> dict:
    """Run the evaluation of ``configs/eval_loop_closure.yaml`` into ``cfg.out_dir``; returns
    the summary written to ``results.json``."""
    out_dir = Path(cfg.out_dir).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    split = resolve_split(cfg)
    run = _Run(cfg, split, out_dir)
    t_start = time.perf_counter()
    for dn in (str(x) for x in cfg.denoisers):
        run.denoiser_pass(dn)
    for s in split.sequences:
        if run.curves[s]:
            plot_pr(out_dir / f"pr_{s}.png", run.curves[s], s)
    summary = {
        "dataset_root": str(split.root),
        "sequences": split.sequences,
        "val_sequence": split.val_sequence,
        "val_root": str(split.val_root),
        "ground_truth": OmegaConf.to_container(cfg.gt, resolve=True),
        "keyframes": OmegaConf.to_container(cfg.keyframes, resolve=True),
        "results": run.results,
        "curves": run.curves,
        "time_s": time.perf_counter() - t_start,
    }
    run.write_results(summary)
    table = loop_tables(run.results, split.sequences)
    (out_dir / "table.md").write_text(table)
    run.console.print(table)
    run.console.print(f"results -> {out_dir} ({summary['time_s']:.0f} s)")
    return summary
