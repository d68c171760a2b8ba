"""Paris-rue-Madame (Serna et al. 2014) PLY clouds, streamed and tiled into local patches.

Each file is a binary PLY with vertex properties ``x, y, z, reflectance, label, class``
(~10 M points, metres). The vertex block is memory-mapped; tiling needs one pass to compute
tile ids and one gather per tile, so memory stays at a few bytes per point.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dlc.errors import DataError
from dlc.io.ply import read_header, read_ply

PARIS_FIELDS = ("x", "y", "z", "reflectance", "label", "class")


@dataclass
class Patch:
    """A local patch of a large cloud.

    ``points`` is ``float32 (N, 4)`` (x, y, z relative to ``origin`` in metres, reflectance);
    ``origin`` is the ``float64 (3,)`` world position of the patch centre; ``label`` and
    ``cls`` are the dataset's per-point object id and class.
    """

    points: np.ndarray
    origin: np.ndarray
    label: np.ndarray
    cls: np.ndarray
    tile: tuple[int, int]


class ParisRueMadame:
    """One Paris-rue-Madame PLY file.

    Args:
        path: the ``.ply`` file.
        chunk_points: points per slice when streaming the file.
    """

    def __init__(self, path: str | Path, chunk_points: int = 1_000_000):
        self.path = Path(path)
        header = read_header(self.path)
        vertex = header.element("vertex")
        if vertex is None:
            raise DataError(self.path, "PLY has no 'vertex' element")
        names = [name for name, _, _ in vertex.properties]
        missing = [f for f in PARIS_FIELDS if f not in names]
        if missing:
            raise DataError(
                self.path, f"not a Paris-rue-Madame PLY: missing properties {missing} (has {names})"
            )
        self.num_points = vertex.count
        self.chunk_points = chunk_points
        self._vertex = read_ply(self.path)["vertex"]

    def __len__(self) -> int:
        return self.num_points

    def chunks(self) -> Iterator[dict[str, np.ndarray]]:
        """Yield consecutive slices of the file as ``{field: array}`` (copies, small)."""
        for start in range(0, self.num_points, self.chunk_points):
            stop = min(start + self.chunk_points, self.num_points)
            yield {f: np.asarray(self._vertex[f][start:stop]) for f in PARIS_FIELDS}

    def tile_ids(self, tile_size_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Per-point ``(ix, iy)`` of an xy grid of ``tile_size_m`` cells, and the grid origin."""
        lo = np.array([np.inf, np.inf])
        for c in self.chunks():
            lo = np.minimum(lo, [c["x"].min(), c["y"].min()])
        ids = np.empty((self.num_points, 2), dtype=np.int32)
        pos = 0
        for c in self.chunks():
            n = len(c["x"])
            ids[pos : pos + n, 0] = np.floor((c["x"] - lo[0]) / tile_size_m)
            ids[pos : pos + n, 1] = np.floor((c["y"] - lo[1]) / tile_size_m)
            pos += n
        return ids, lo

    def tiles(self, tile_size_m: float = 20.0, min_points: int = 1000) -> Iterator[Patch]:
        """Yield the patches of an xy grid of ``tile_size_m`` metres with >= ``min_points``."""
        if self.num_points == 0:
            return
        ids, lo = self.tile_ids(tile_size_m)
        key = ids[:, 0].astype(np.int64) * (1 << 31) + ids[:, 1]
        order = np.argsort(key, kind="stable")
        sorted_keys = key[order]
        starts = np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]])
        ends = np.r_[starts[1:], len(order)]
        for s, e in zip(starts, ends, strict=True):
            if e - s < min_points:
                continue
            idx = np.sort(order[s:e])
            ix, iy = ids[idx[0]]
            origin = np.array(
                [lo[0] + (ix + 0.5) * tile_size_m, lo[1] + (iy + 0.5) * tile_size_m, 0.0]
            )
            xyz = np.stack([np.asarray(self._vertex[a][idx], dtype=np.float64) for a in "xyz"], 1)
            origin[2] = float(np.median(xyz[:, 2]))
            pts = np.empty((len(idx), 4), dtype=np.float32)
            pts[:, :3] = xyz - origin
            pts[:, 3] = self._vertex["reflectance"][idx]
            yield Patch(
                points=pts,
                origin=origin,
                label=np.asarray(self._vertex["label"][idx]),
                cls=np.asarray(self._vertex["class"][idx]),
                tile=(int(ix), int(iy)),
            )


def write_paris_ply(
    path: str | Path, xyz: np.ndarray, reflectance: np.ndarray, label: np.ndarray, cls: np.ndarray
) -> None:
    """Write a cloud in the Paris-rue-Madame layout (float32 x y z reflectance, int32 label class).

    Meant for tests and for exporting clouds to tools that read that dataset.
    """
    from dlc.io.ply import write_ply

    xyz = np.asarray(xyz)
    write_ply(
        path,
        {
            "x": xyz[:, 0].astype(np.float32),
            "y": xyz[:, 1].astype(np.float32),
            "z": xyz[:, 2].astype(np.float32),
            "reflectance": np.asarray(reflectance, np.float32),
            "label": np.asarray(label, np.int32),
            "class": np.asarray(cls, np.int32),
        },
    )
