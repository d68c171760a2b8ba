"""PCD reader (ascii and binary; binary_compressed through Open3D) and a binary writer."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from dlc.errors import DataError

_TYPES = {
    ("F", 4): "f4",
    ("F", 8): "f8",
    ("I", 1): "i1",
    ("I", 2): "i2",
    ("I", 4): "i4",
    ("I", 8): "i8",
    ("U", 1): "u1",
    ("U", 2): "u2",
    ("U", 4): "u4",
    ("U", 8): "u8",
}


def read_pcd_points(path: str | Path) -> np.ndarray:
    """Read a ``.pcd`` as a ``float32 (N, 4)`` scan (x, y, z, intensity or 0)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "PCD file does not exist")
    header: dict[str, list[str]] = {}
    with open(path, "rb") as f:
        while True:
            raw = f.readline()
            if not raw:
                raise DataError(path, "PCD header has no DATA line")
            words = raw.decode("ascii", errors="replace").split()
            if not words or words[0].startswith("#"):
                continue
            header[words[0].upper()] = words[1:]
            if words[0].upper() == "DATA":
                break
        offset = f.tell()
    try:
        names = header["FIELDS"]
        sizes = [int(s) for s in header["SIZE"]]
        types = header["TYPE"]
        counts = [int(c) for c in header.get("COUNT", ["1"] * len(names))]
        n = int(header["POINTS"][0])
        mode = header["DATA"][0].lower()
    except (KeyError, ValueError, IndexError):
        raise DataError(path, "PCD header lacks FIELDS/SIZE/TYPE/POINTS/DATA") from None
    for axis in "xyz":
        if axis not in names:
            raise DataError(path, f"PCD has no '{axis}' field")
    try:
        fields = [
            (nm, "<" + _TYPES[(t, s)], (c,) if c > 1 else ())
            for nm, s, t, c in zip(names, sizes, types, counts, strict=True)
        ]
    except (KeyError, ValueError):
        raise DataError(path, "PCD header has an unsupported SIZE/TYPE/COUNT combination") from None
    if mode == "binary_compressed":
        return _read_with_open3d(path)
    # Unnamed padding fields ("_") are kept and ignored.
    fields = [
        (nm if nm != "_" else f"_pad{i}", dt, shape) for i, (nm, dt, shape) in enumerate(fields)
    ]
    dtype = np.dtype(fields)
    if mode == "binary":
        if path.stat().st_size - offset < dtype.itemsize * n:
            raise DataError(path, f"PCD is truncated: {n} points of {dtype.itemsize} B expected")
        data = np.fromfile(path, dtype=dtype, count=n, offset=offset)
    elif mode == "ascii":
        table = np.loadtxt(path, skiprows=_header_lines(path), ndmin=2, dtype=np.float64)
        if len(table) != n:
            raise DataError(path, f"PCD says {n} points but has {len(table)} rows")
        data = np.zeros(n, dtype=dtype)
        col = 0
        for nm, _, shape in fields:
            width = shape[0] if shape else 1
            data[nm] = table[:, col : col + width].reshape(data[nm].shape)
            col += width
    else:
        raise DataError(path, f"unknown PCD DATA mode {mode!r}")
    intensity = next(
        (data[k] for k in ("intensity", "reflectance", "i") if k in data.dtype.names), np.zeros(n)
    )
    return np.stack([data["x"], data["y"], data["z"], intensity], axis=1).astype(np.float32)


def _header_lines(path: Path) -> int:
    with open(path, "rb") as f:
        for i, line in enumerate(f, start=1):
            if line.upper().startswith(b"DATA"):
                return i
    return 0


def _read_with_open3d(path: Path) -> np.ndarray:
    import open3d as o3d

    cloud = o3d.t.io.read_point_cloud(str(path))
    xyz = cloud.point.positions.numpy()
    n = len(xyz)
    intensity = (
        cloud.point.intensity.numpy().reshape(-1) if "intensity" in cloud.point else np.zeros(n)
    )
    return np.column_stack([xyz, intensity]).astype(np.float32)


def write_pcd(path: str | Path, points: np.ndarray) -> None:
    """Write a ``(N, 4)`` scan as a binary PCD with fields x y z intensity (float32)."""
    path = Path(path)
    points = np.ascontiguousarray(points, dtype=np.float32)
    n = len(points)
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\n"
        f"SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH {n}\nHEIGHT 1\n"
        f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n"
    )
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(header.encode("ascii") + points.tobytes())
    os.replace(tmp, path)
