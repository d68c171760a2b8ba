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


#: intensity fields, in the order they are looked for
INTENSITY_FIELDS = ("intensity", "reflectance", "i")


def read_pcd_points(path: str | Path) -> np.ndarray:
    """Read a ``.pcd`` as a ``float32 (N, 4)`` scan (x, y, z, intensity or 0)."""
    return pcd_points(read_pcd_fields(path))


def pcd_points(fields: dict[str, np.ndarray]) -> np.ndarray:
    """``float32 (N, 4)`` x, y, z and the first of :data:`INTENSITY_FIELDS` (else 0) of
    :func:`read_pcd_fields`' result."""
    n = len(fields["x"])
    intensity = next((fields[k] for k in INTENSITY_FIELDS if k in fields), np.zeros(n))
    return np.stack(
        [fields["x"], fields["y"], fields["z"], np.asarray(intensity).reshape(n)], axis=1
    ).astype(np.float32)


def read_pcd_fields(path: str | Path) -> dict[str, np.ndarray]:
    """Every named field of a ``.pcd`` (ascii, binary or binary_compressed), ``(N,)`` arrays
    of the file's types (``(N, COUNT)`` for multi-count fields; padding ``_`` dropped)."""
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
    return {name: data[name] for name in data.dtype.names if not name.startswith("_pad")}


def _header_lines(path: Path) -> int:
    with open(path, "rb") as f:
        for i, line in enumerate(f, start=1):
            if line.upper().startswith(b"DATA"):
                return i
    return 0


def _read_with_open3d(path: Path) -> dict[str, np.ndarray]:
    """binary_compressed (LZF) through Open3D: positions as x, y, z and every other attribute
    under its field name."""
    import open3d as o3d

    cloud = o3d.t.io.read_point_cloud(str(path))
    xyz = cloud.point.positions.numpy()
    fields = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}
    for key in cloud.point:
        if key != "positions":
            values = cloud.point[key].numpy()
            fields[key] = values.reshape(len(xyz)) if values.size == len(xyz) else values
    return fields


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
