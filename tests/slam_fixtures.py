"""Tiny data shared by the odometry / run_slam tests (generated with the simulator's API)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

FRAMES = 24
SCENE, SENSOR, SEED = "urban", "vlp16", 3


def tiny_synthetic(base: Path) -> Path:
    """Root of a 24-frame urban VLP-16 sequence ``00`` under ``base`` (generated once per
    pytest session; the simulator skips a sequence that is already complete)."""
    from dlc.sim import base_config, generate_sequence

    root = base / "tiny_synthetic"
    cfg = base_config(scene=SCENE, sensor=SENSOR, frames=FRAMES, seed=SEED)
    generate_sequence(cfg, root, "00", progress=False)
    return root


def copy_sequence(root: Path, dest: Path) -> Path:
    """A private copy of ``root`` (without clean/, mesh and PNGs) to damage in a test."""
    shutil.copytree(root, dest, ignore=shutil.ignore_patterns("clean", "mesh.ply", "*.png"))
    return dest


def scan_path(root: Path, index: int) -> Path:
    return root / "sequences" / "00" / "velodyne" / f"{index:06d}.bin"


def write_points(root: Path, index: int, points: np.ndarray) -> None:
    """Replace scan ``index`` by ``points`` (labels and timestamps rewritten to match)."""
    seq = root / "sequences" / "00"
    n = len(points)
    points.astype(np.float32).tofile(scan_path(root, index))
    labels = seq / "labels" / f"{index:06d}.label"
    if labels.exists():
        np.zeros(n, dtype=np.uint32).tofile(labels)
    stamps = seq / "timestamps" / f"{index:06d}.bin"
    if stamps.exists():
        np.linspace(0.0, 0.1, n).tofile(stamps)
