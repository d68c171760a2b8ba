"""What each denoiser keeps of labelled keyframe scans, by range from the sensor.

A place-recognition descriptor such as LC-Net's range image describes a place mostly by its far
structure (facades at 10-40 m), where a single scan is sparse; a denoiser that removes sparse
real points there costs the detector more than the noise it removes near the sensor. This
splits the points of ground-truth keyframes (one every ``min_distance`` metres, every
``every``-th of them) into range bands and gives, per denoiser, the share of real (clean) and
of noise points it keeps in each (labels of the simulator, :mod:`dlc.io.labels`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dlc.denoise.base import Denoiser
from dlc.errors import DataError
from dlc.io.frame import Sequence as ScanSequence
from dlc.io.labels import is_noise
from dlc.keyframes import select_keyframes
from dlc.markdown import markdown_table

#: band edges, metres from the sensor
RANGE_BANDS_M = (0.0, 10.0, 20.0, 40.0, float("inf"))


def band_names(edges: Sequence[float] = RANGE_BANDS_M) -> list[str]:
    """``["0-10 m", ..., "> 40 m"]`` for ``edges``."""
    names = [f"{a:g}-{b:g} m" for a, b in zip(edges[:-2], edges[1:-1], strict=True)]
    return [*names, f"> {edges[-2]:g} m"]


def kept_by_range(seq: ScanSequence, denoisers: Mapping[str, Denoiser], every: int = 5,
                  min_distance: float = 2.0,
                  edges: Sequence[float] = RANGE_BANDS_M) -> dict:  # fmt: skip
    """``{denoiser: {"clean": [...], "noise": [...]}}``: per range band the share of the real
    and of the noise points of the keyframe scans that the denoiser keeps (None where a band
    holds none), and ``"points"``: ``{"clean": [...], "noise": [...]}`` counts per band.

    Raises:
        DataError: the sequence has no poses or its scans no labels.
    """
    if seq.poses is None:
        raise DataError(seq.path, "keyframes need ground-truth poses")
    frames = select_keyframes(seq.poses, min_distance=min_distance)[:: max(1, int(every))]
    bands = len(edges) - 1
    total = {"clean": np.zeros(bands), "noise": np.zeros(bands)}
    kept = {name: {"clean": np.zeros(bands), "noise": np.zeros(bands)} for name in denoisers}
    for i in frames:
        frame = seq[int(i)]
        if frame.labels is None:
            raise DataError(seq.path, "scans without labels: removal by range needs them")
        band = np.digitize(np.linalg.norm(frame.points[:, :3], axis=1), edges[1:-1])
        noise = is_noise(frame.labels)
        masks = {"clean": ~noise, "noise": noise}
        for kind, mask in masks.items():
            total[kind] += np.bincount(band[mask], minlength=bands)
        for name, denoiser in denoisers.items():
            keep = denoiser(frame.points).kept
            for kind, mask in masks.items():
                kept[name][kind] += np.bincount(band[mask & keep], minlength=bands)

    def share(k: np.ndarray, n: np.ndarray) -> list[float | None]:
        return [float(a / b) if b else None for a, b in zip(k, n, strict=True)]

    out = {name: {kind: share(k[kind], total[kind]) for kind in total} for name, k in kept.items()}
    out["points"] = {kind: total[kind].astype(int).tolist() for kind in total}
    return out


def kept_table(result: Mapping, edges: Sequence[float] = RANGE_BANDS_M) -> str:
    """Markdown: one row per denoiser, the kept share of real and of noise points per band."""
    names = band_names(edges)
    header = ["denoiser", *[f"real kept {b}" for b in names], *[f"noise kept {b}" for b in names]]

    def pct(x: float | None) -> str:
        return "-" if x is None else f"{100 * x:.0f} %"

    rows = [[name, *map(pct, r["clean"]), *map(pct, r["noise"])]
            for name, r in result.items() if name != "points"]  # fmt: skip
    return markdown_table(header, rows)
