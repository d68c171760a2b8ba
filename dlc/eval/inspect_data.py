"""What the pipeline will assume about a recording, before a long run (``inspect_data.py``).

Reads the first ``frames`` scans of ``cfg.dataset`` and reports the sensor (beams and vertical
field of view, from the sensor config or inferred from the scans' elevations with
``sensor=auto``), the intensity range and the raw scale the reader divides by, the scan rate,
points per scan, per-point times, the deskew and scan-correction decisions, the keyframe
spacing, the loop-verification thresholds this sensor gets and whether LC-Net (``loop=lcnet``)
describes its keyframes with trailing context (narrow fields of view); it warns on scan names
that sort differently as text and as numbers, identical consecutive scans and all-zero scans.
"""

from __future__ import annotations

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.table import Table

from dlc.errors import ConfigError
from dlc.eval.script_config import compose_option
from dlc.io.validation import unpadded_names
from dlc.keyframes import KeyframeRule
from dlc.loop.context import context_decision
from dlc.loop.range_image import RangeProjection, sequence_sensor
from dlc.slam.odometry import resolve_deskew, resolve_scan_correction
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


def deskew_decision(deskew: bool, stamped: int, inspected: int) -> str:
    """The deskew decision in words: deskewing needs per-point times."""
    if not deskew:
        return "off (odometry.deskew, or the scans are already motion-compensated)"
    if stamped == 0:
        return "requested, but no scan has per-point times: the scans are used as they are"
    return f"on ({stamped} of {inspected} scans carry per-point times)"


def inspect(cfg: DictConfig, dataset_choice: str | None = None) -> dict:
    """Report on ``cfg.dataset`` (its first ``cfg.frames`` scans); returns the facts and the
    warnings it printed."""
    if int(cfg.frames) < 1:
        raise ConfigError(f"frames={cfg.frames}: inspect at least one scan")
    seq = instantiate(cfg.dataset)
    n = min(int(cfg.frames), len(seq))
    checks, counts, intensities, stamped = ScanChecks(), [], [], 0
    first = None
    for i in range(n):
        frame = seq[i]
        first = frame.points if first is None else first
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
        "loop_verification": loop_verification(seq_sensor),
        "loop_context": context_decision(seq_sensor, first if first is not None else empty),
    }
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
