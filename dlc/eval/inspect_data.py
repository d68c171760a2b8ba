"""What the pipeline will assume about a recording, before a long run (``inspect_data.py``).

Reads the first ``frames`` scans of ``cfg.dataset`` and reports the sensor (beams and vertical
field of view, from the sensor config or inferred from the scans' elevations with
``sensor=auto``), the intensity range and the raw scale the reader divides by, the scan rate,
points per scan, per-point times, the deskew and scan-correction decisions, the keyframe
spacing, the range distribution of the returns and the odometry range it implies
(:mod:`dlc.slam.odometry_range`), the loop-verification thresholds this sensor gets and whether
LC-Net (``loop=lcnet``) describes its keyframes with trailing context (narrow fields of view);
it warns on scan names that sort differently as text and as numbers, identical consecutive
scans, all-zero scans, and clouds that look like another SLAM system's keyframe exports rather
than raw sweeps (:func:`keyframe_export_signs`).
"""

from __future__ import annotations

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.table import Table

from dlc.errors import ConfigError
from dlc.eval.script_config import compose_option
from dlc.io.labels import CLEAN, NAMES, noise_label
from dlc.io.validation import unpadded_names
from dlc.keyframes import KeyframeRule
from dlc.loop.context import context_decision
from dlc.loop.range_image import RangeProjection, sequence_sensor
from dlc.slam.odometry import resolve_deskew, resolve_scan_correction
from dlc.slam.odometry_range import (
    RANGE_FACTOR,
    RANGE_PERCENTILE,
    range_profile,
    resolve_max_range,
)
from dlc.slam.pipeline import with_recorded_sensor
from dlc.slam.scan_checks import ScanChecks


def sensor_summary(seq, sensor: DictConfig, first_scan: np.ndarray) -> dict:
    """Beams and vertical field of view (degrees): the simulator's sensor from ``meta.yaml``
    (what the pipeline uses for its sequences), else the sensor config, or inferred."""
    recorded = sequence_sensor(seq, {})
    if recorded:
        fov = (float(recorded["fov_down_deg"]), float(recorded["fov_up_deg"]))
        beams = int(recorded.get("rows") or recorded.get("beams"))
        return {"sensor": f"{recorded.get('name', '?')} (meta.yaml)", "beams": beams,
                "fov_deg": fov}  # fmt: skip
    if sensor.get("auto") or sensor.get("rows") is None:
        proj = RangeProjection.infer(first_scan)
        return {"sensor": f"{sensor.name} (inferred)", "beams": proj.rows,
                "fov_deg": (round(proj.fov_down_deg, 1), round(proj.fov_up_deg, 1))}  # fmt: skip
    return {"sensor": f"{sensor.name} (set)", "beams": int(sensor.rows),
            "fov_deg": (float(sensor.fov_down_deg), float(sensor.fov_up_deg))}  # fmt: skip


def loop_verification(sensor: dict) -> str:
    """The open3d loop-verification thresholds ``pipeline=full`` uses for ``sensor`` (its
    ``verification`` settings over the group's)."""
    verifier = instantiate(compose_option("verification", "open3d")).for_sensor(sensor)
    return (f"fitness >= {verifier.min_fitness:g}, structure >= "
            f"{verifier.min_structure_fitness:g}, at most {verifier.max_translation_m:g} m "
            "apart")  # fmt: skip


def keyframe_spacing(poses: np.ndarray | None, keyframes: DictConfig) -> str:
    """The keyframe rule, and with ground-truth poses how many keyframes it takes."""
    rule = f"every {keyframes.distance_m} m or {keyframes.rotation_deg} deg"
    if poses is None:
        return rule
    keys = KeyframeRule(keyframes.distance_m, keyframes.rotation_deg).select(poses)
    return f"{rule}: {len(keys)} keyframes over {len(poses)} frames (ground truth)"


#: scan intervals whose coefficient of variation exceeds this are not a sensor's fixed rate
IRREGULAR_INTERVAL_CV = 0.5


def odometry_range(cfg: DictConfig, seq) -> tuple[str, str]:
    """``(ranges, odometry range)`` in words: the returns' range percentiles and the KISS-ICP
    range the run will use (the sensor's, a given number, or ``auto``: from those ranges)."""
    profile = range_profile(seq)  # the scans are read once: auto uses the same profile
    setting = with_recorded_sensor(cfg, seq).odometry.max_range_m
    implied = profile.odometry_max_range_m
    if setting == "auto":
        how = (f"auto: {implied:g} m, {RANGE_FACTOR:g} x the {RANGE_PERCENTILE:g}th percentile; "
               f"map voxels {implied / 100:g} m (odometry.max_range_m=N fixes it)")  # fmt: skip
    else:
        how = (f"{resolve_max_range(setting, seq):g} m (set: odometry.max_range_m or the sensor "
               f"config); the ranges imply {implied:g} m (odometry.max_range_m=auto)")  # fmt: skip
    return profile.describe(), how


def keyframe_export_signs(times: np.ndarray, stamped: int, times_given: bool) -> str | None:
    """Why the scans look like keyframe clouds exported by another SLAM system (deskewed,
    thinned, saved every few sweeps) rather than raw sweeps, or None: their times are
    irregular (coefficient of variation above :data:`IRREGULAR_INTERVAL_CV`, a sensor sweeps
    at a fixed rate), and they carry no per-point times."""
    dt = np.diff(np.asarray(times, float))
    if not times_given or len(dt) < 3 or stamped or not np.all(dt > 0):
        return None
    cv = float(dt.std() / dt.mean())
    if cv <= IRREGULAR_INTERVAL_CV:
        return None
    lo, med, hi = np.percentile(dt, [5, 50, 95])
    return (
        f"the scans look like keyframe clouds exported by another SLAM system, not raw sweeps:"
        f" they come {lo:.2f}-{hi:.2f} s apart (median {med:.2f} s, coefficient of variation "
        f"{cv:.1f}) where a sensor sweeps at a fixed rate, and carry no per-point times. Such"
        " clouds are already deskewed and thinned; the run works on them (the odometry range"
        " comes from their ranges), but the raw sweeps (a bag of the sensor's topic) give the"
        " odometry and the loop detector the input they were made for"
    )


def deskew_decision(deskew: bool, stamped: int, inspected: int) -> str:
    """The deskew decision in words: deskewing needs per-point times."""
    if not deskew:
        return "off (odometry.deskew, or the scans are already motion-compensated)"
    if stamped == 0:
        return "requested, but no scan has per-point times: the scans are used as they are"
    return f"on ({stamped} of {inspected} scans carry per-point times)"


def labelled_noise(frames: list[tuple[np.ndarray, np.ndarray]], k: int = 8) -> str | None:
    """What labelled scans' noise looks like beside their real points, per noise class: its
    share, and its median intensity, median range and mean distance to its ``k`` nearest
    neighbours in the scan, each as a ratio to the real points' (the cues a denoiser has:
    real glass reflections are dark, far and sparse). ``frames``: ``(points, labels)`` pairs;
    None when no scan has labels."""
    from scipy.spatial import cKDTree

    if not frames:
        return None
    rows: dict[int, list[np.ndarray]] = {}
    for points, labels in frames:
        if len(points) <= k:
            continue
        dist, _ = cKDTree(points[:, :3]).query(points[:, :3], k=k + 1)
        feats = np.stack([points[:, 3], np.linalg.norm(points[:, :3], axis=1),
                          dist[:, 1:].mean(axis=1)], axis=1)  # fmt: skip
        label = noise_label(labels)
        for cls in np.unique(label):
            rows.setdefault(int(cls), []).append(feats[label == cls])
    if CLEAN not in rows:
        return None
    stats = {c: np.concatenate(v) for c, v in rows.items()}
    total = sum(len(v) for v in stats.values())
    real = stats[CLEAN]
    ref = (np.median(real[:, 0]), np.median(real[:, 1]), real[:, 2].mean())
    parts = []
    for cls, v in sorted(stats.items()):
        if cls == CLEAN:
            continue
        ratio = [np.median(v[:, 0]) / ref[0] if ref[0] else float("nan"),
                 np.median(v[:, 1]) / ref[1], v[:, 2].mean() / ref[2]]  # fmt: skip
        cues = f"intensity {ratio[0]:.2f}, range {ratio[1]:.2f}, {k}-NN distance {ratio[2]:.2f}"
        parts.append(f"{NAMES.get(cls, cls)} {100 * len(v) / total:.1f} % (x real: {cues})")
    return "; ".join(parts) or "none (every labelled point is real)"


def inspect(cfg: DictConfig, dataset_choice: str | None = None) -> dict:
    """Report on ``cfg.dataset`` (its first ``cfg.frames`` scans); returns the facts and the
    warnings it printed."""
    if int(cfg.frames) < 1:
        raise ConfigError(f"frames={cfg.frames}: inspect at least one scan")
    seq = instantiate(cfg.dataset)
    n = min(int(cfg.frames), len(seq))
    checks, counts, intensities, stamped = ScanChecks(), [], [], 0
    first, labelled = None, []
    for i in range(n):
        frame = seq[i]
        first = frame.points if first is None else first
        if frame.labels is not None:
            labelled.append((frame.points, frame.labels))
        checks.check(i, frame.points)
        counts.append(len(frame.points))
        intensities.append(frame.points[:, 3] if len(frame.points) else np.zeros(0))
        stamped += frame.timestamps is not None
    values = np.concatenate(intensities)
    times = np.asarray(seq.times, float)
    sensor = sensor_summary(seq, cfg.sensor, first)
    seq_sensor = sequence_sensor(seq, OmegaConf.to_container(cfg.sensor, resolve=True))
    empty = np.zeros((0, 4), np.float32)
    facts = {
        "dataset": f"{dataset_choice or '?'}: {seq.path}",
        "frames": len(seq),
        **sensor,
        "scan_rate_hz": round(1.0 / float(np.median(np.diff(times))), 2)
        if len(times) > 1
        else None,  # fmt: skip
        "points_per_scan": (int(np.min(counts)), int(np.median(counts)), int(np.max(counts))),
        "intensity_range": (round(float(values.min()), 4), round(float(values.max()), 4))
        if len(values)
        else None,  # fmt: skip
        "intensity_scale": (seq.meta or {}).get("intensity_scale", "auto"),
        "per_point_times": f"{stamped} of {n} scans",
        "deskew": deskew_decision(resolve_deskew(cfg.odometry.deskew, seq), stamped, n),
        "scan_correction": resolve_scan_correction(
            cfg.scan_correction, dataset_choice, seq, OmegaConf.select(cfg, "sensor.name")
        ),
        "keyframes": keyframe_spacing(seq.poses, cfg.keyframes),
        **dict(zip(("ranges", "odometry_range"), odometry_range(cfg, seq), strict=True)),
        "loop_verification": loop_verification(seq_sensor),
        "loop_context": context_decision(seq_sensor, first if first is not None else empty),
    }
    noise = labelled_noise(labelled)
    if noise is not None:
        facts["labelled_noise"] = noise
    order = unpadded_names(list(getattr(seq, "scan_paths", [])))
    found = [order] if order else []
    times_from = (seq.meta or {}).get("times_from", "")
    if times_from.startswith("assumed"):
        facts["scan_rate_hz"] = f"{facts['scan_rate_hz']} ({times_from})"
        found.append(
            "no scan times given: frames are taken as dataset.scan_period_s apart, and the loop"
            " gap (30 s) and the time-based checks depend on it; pass dataset.times=times.txt,"
            " TUM poses, or the sensor's dataset.scan_period_s"
        )
    export = keyframe_export_signs(times, stamped, not times_from.startswith("assumed"))
    found += [export] if export else []
    found += checks.messages()
    report(facts, found, n)
    return {"facts": facts, "warnings": found}


def report(facts: dict, found: list[str], inspected: int) -> None:
    """Print the facts as a table and the warnings after it."""
    console = Console()
    table = Table(title=f"what the pipeline will assume (first {inspected} scans)")
    table.add_column("item")
    table.add_column("value")
    for key, value in facts.items():
        table.add_row(key, str(value))
    console.print(table)
    for line in found:
        console.print(f"[bold yellow]warning:[/] {line}")
