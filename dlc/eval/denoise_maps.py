"""Labelled local maps to score denoisers on: from simulator sequences (labels, clean returns,
mesh), real labelled recordings (labels only) and single labelled scans.

A sequence with ground-truth poses gives keyframe local maps (the scans since the previous
keyframe, in the keyframe's LiDAR frame, :func:`dlc.data.denoise_dataset.local_map_windows`);
one without poses (a folder of scans) gives every scan as its own map. Labels come from the
reader (``labels/`` of the KITTI layout) or from a SemanticKITTI ``.label`` file beside each
scan (``scan.bin`` + ``scan.label``).

Intensities follow the contract of :mod:`dlc.io.intensity` (``[0, 1]``): the scale is resolved
once per sequence from its first scan (``auto`` infers 1 / 255 / 65535) and divided out here;
the readers are opened with ``intensity_scale=raw`` so that this setting alone decides. ``raw``
keeps the file's values (the old behaviour, for comparison).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from hydra.utils import instantiate

from dlc.errors import DataError
from dlc.io.frame import Frame, Sequence
from dlc.io.intensity import RAW, normalise_intensity, resolve_intensity_scale
from dlc.io.kitti import read_labels
from dlc.keyframes import merge_local_map

log = logging.getLogger(__name__)


def intensity_scale(setting: float | int | str | None, points: np.ndarray) -> float | None:
    """The scale to divide ``points``' intensities by: a number, inferred for ``auto``
    (:func:`dlc.io.intensity.resolve_intensity_scale`), or None for ``raw`` (keep them)."""
    if isinstance(setting, str) and setting.strip().lower() == RAW:
        return None
    return resolve_intensity_scale(setting, np.asarray(points)[:, 3])


def apply_intensity(points: np.ndarray, scale: float | None) -> np.ndarray:
    """``points`` ``(N, 4)`` with intensities divided by ``scale`` into ``[0, 1]`` (None: as is)."""
    return points if scale is None else normalise_intensity(points, scale)


def frame_labels(seq: Sequence, index: int, frame: Frame) -> np.ndarray | None:
    """Labels of frame ``index``: the reader's, else a ``.label`` file beside its scan, else
    None."""
    if frame.labels is not None:
        return frame.labels
    path = Path(seq.frame_path(index)).with_suffix(".label")
    return read_labels(path, len(frame.points)) if path.is_file() else None


@dataclass
class EvalMap:
    """One local map to score, in its keyframe's LiDAR frame (metres).

    ``points`` ``float32 (N, 4)``; ``labels`` ``uint32 (N,)``; ``clean`` ``(M, 3)`` noise-free
    returns or None (real data); ``pose`` world_T_lidar of the keyframe (identity without
    poses); ``mesh`` ``(vertices, triangles)`` of the sequence's ``mesh.ply`` or None.
    """

    sequence: str
    keyframe: int
    points: np.ndarray
    labels: np.ndarray
    clean: np.ndarray | None
    pose: np.ndarray
    mesh: tuple[np.ndarray, np.ndarray] | None = None


def open_sequences(dataset: Mapping, sequences) -> list[Sequence]:
    """The sequences to score: one per name in ``sequences`` when the ``dataset`` node has a
    ``sequence`` field (KITTI layout), else the one sequence it describes (a folder); their
    intensities as the files hold them (the evaluation applies its own ``intensity_scale``)."""
    if "sequence" in dataset:
        return [instantiate(dataset, sequence=str(name), intensity_scale=RAW) for name in sequences]
    return [instantiate(dataset, intensity_scale=RAW)]


def map_windows(
    seq: Sequence, window: int | None, keyframe_distance_m: float | None
) -> list[tuple[int, int]]:
    """``(keyframe, window)`` pairs: keyframe local maps along the ground-truth poses (see
    :func:`~dlc.data.denoise_dataset.local_map_windows`), every scan alone without poses."""
    from dlc.data.denoise_dataset import local_map_windows

    if seq.poses is None:
        return [(i, 1) for i in range(len(seq))]
    return local_map_windows(seq, window, keyframe_distance_m)


def pick_maps(
    windows: list[tuple[int, int]], count: int | None, name: str
) -> tuple[list[tuple[int, int]], str | None]:
    """``count`` windows spread evenly over a sequence (all when ``count`` is None or the
    sequence has no more), and a note when it has fewer than asked (also logged)."""
    if count is None or len(windows) <= count:
        note = None
        if count is not None and len(windows) < count:
            note = (
                f"sequence {name}: {len(windows)} local map(s), fewer than maps_per_sequence="
                f"{count}; all of them used"
            )
            log.warning(note)
        return list(windows), note
    picks = np.linspace(0, len(windows) - 1, count + 2)[1:-1].astype(int)
    return [windows[i] for i in picks], None


def labelled_local_map(
    seq: Sequence, keyframe: int, window: int, scale: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Scans ``keyframe - window + 1 .. keyframe`` of ``seq`` merged in the keyframe's frame
    (identity poses without ground truth): points (intensity divided by ``scale``), labels,
    and the merged clean returns when every scan has them (else None)."""
    frames = list(range(max(0, keyframe - window + 1), keyframe + 1))
    scans = [seq[i] for i in frames]
    labels = [frame_labels(seq, i, f) for i, f in zip(frames, scans, strict=True)]
    for i, lab in zip(frames, labels, strict=True):
        if lab is None:
            raise DataError(
                seq.frame_path(i), "scoring a denoiser needs labels (labels/ or a .label beside it)"
            )
    poses = seq.poses if seq.poses is not None else np.tile(np.eye(4), (len(seq), 1, 1))
    clouds = [apply_intensity(f.points, scale) for f in scans]
    points, _ = merge_local_map(poses[keyframe], poses[frames], clouds)
    clean = None
    if all(f.clean is not None for f in scans):
        clean = merge_local_map(poses[keyframe], poses[frames], [f.clean for f in scans])[0]
        clean = clean[:, :3]
    return points, np.concatenate(labels), clean
