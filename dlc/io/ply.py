"""A small PLY reader/writer (ascii and binary little/big endian) with named properties.

Used for meshes (``vertex`` + ``face`` with a per-face ``material``), point clouds of any
property set (Paris-rue-Madame: x, y, z, reflectance, label, class) and scans in ``.ply``.
Binary vertex data is memory-mapped, so a 10 M-point file is read in slices, not at once.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dlc.errors import DataError

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_NUMPY_TO_PLY = {
    "i1": "char",
    "u1": "uchar",
    "i2": "short",
    "u2": "ushort",
    "i4": "int",
    "u4": "uint",
    "f4": "float",
    "f8": "double",
}


@dataclass
class PlyElement:
    """One element of a PLY header: name, count, and properties ``(name, dtype, list_types)``."""

    name: str
    count: int
    properties: list[tuple[str, str, tuple[str, str] | None]] = field(default_factory=list)

    @property
    def is_scalar(self) -> bool:
        return all(lt is None for _, _, lt in self.properties)


@dataclass
class PlyHeader:
    """Parsed PLY header: format (``ascii``, ``binary_*_endian``), elements, data offset."""

    fmt: str
    elements: list[PlyElement]
    data_offset: int

    def element(self, name: str) -> PlyElement | None:
        return next((e for e in self.elements if e.name == name), None)

    @property
    def byte_order(self) -> str:
        return ">" if self.fmt == "binary_big_endian" else "<"


def read_header(path: str | Path) -> PlyHeader:
    """Parse the header of a PLY file; :class:`DataError` when it is not a valid PLY."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "PLY file does not exist")
    with open(path, "rb") as f:
        if f.readline().strip() != b"ply":
            raise DataError(path, "not a PLY file (first line is not 'ply')")
        fmt = None
        elements: list[PlyElement] = []
        while True:
            raw = f.readline()
            if not raw:
                raise DataError(path, "PLY header has no 'end_header'")
            words = raw.decode("ascii", errors="replace").split()
            if not words or words[0] in ("comment", "obj_info"):
                continue
            if words[0] == "format":
                fmt = words[1]
                if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
                    raise DataError(path, f"unknown PLY format {fmt!r}")
            elif words[0] == "element":
                elements.append(PlyElement(words[1], int(words[2])))
            elif words[0] == "property":
                if not elements:
                    raise DataError(path, "PLY property before any element")
                try:
                    if words[1] == "list":
                        lt = (_PLY_TYPES[words[2]], _PLY_TYPES[words[3]])
                        elements[-1].properties.append((words[4], lt[1], lt))
                    else:
                        elements[-1].properties.append((words[2], _PLY_TYPES[words[1]], None))
                except (KeyError, IndexError):
                    raise DataError(path, f"bad PLY property line {raw!r}") from None
            elif words[0] == "end_header":
                break
        if fmt is None:
            raise DataError(path, "PLY header has no 'format' line")
        return PlyHeader(fmt, elements, f.tell())


def _scalar_dtype(element: PlyElement, order: str) -> np.dtype:
    return np.dtype([(name, order + dt) for name, dt, _ in element.properties])


def read_ply(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """Read every element of a PLY into ``{element: {property: array}}``.

    List properties (e.g. ``vertex_indices``) become ``(count, k)`` arrays and must have the
    same length in every row (triangles). Binary scalar elements are memory-mapped.
    """
    path = Path(path)
    header = read_header(path)
    out: dict[str, dict[str, np.ndarray]] = {}
    if header.fmt == "ascii":
        with open(path, "rb") as f:
            f.seek(header.data_offset)
            for element in header.elements:
                rows = [f.readline().split() for _ in range(element.count)]
                out[element.name] = _ascii_element(path, element, rows)
        return out
    order = header.byte_order
    offset = header.data_offset
    size = path.stat().st_size
    for element in header.elements:
        if element.is_scalar:
            dtype = _scalar_dtype(element, order)
            if offset + dtype.itemsize * element.count > size:
                raise DataError(
                    path,
                    f"file is truncated: element {element.name!r} needs "
                    f"{element.count} rows of {dtype.itemsize} B",
                )
            data = np.memmap(path, dtype=dtype, mode="r", offset=offset, shape=(element.count,))
            out[element.name] = {name: data[name] for name in dtype.names}
            offset += dtype.itemsize * element.count
        else:
            out[element.name], offset = _binary_list_element(path, element, order, offset)
    return out


def _ascii_element(path: Path, element: PlyElement, rows: list[list[bytes]]) -> dict:
    if element.is_scalar:
        try:
            table = np.array(rows, dtype=np.float64).reshape(element.count, len(element.properties))
        except ValueError:
            raise DataError(path, f"malformed ascii rows in element {element.name!r}") from None
        return {name: table[:, i].astype(dt) for i, (name, dt, _) in enumerate(element.properties)}
    result: dict[str, list] = {name: [] for name, _, _ in element.properties}
    for row in rows:
        pos = 0
        for name, _dt, lt in element.properties:
            if lt is None:
                result[name].append(float(row[pos]))
                pos += 1
            else:
                k = int(row[pos])
                result[name].append([float(v) for v in row[pos + 1 : pos + 1 + k]])
                pos += 1 + k
    return _stack_lists(path, element, result)


def _binary_list_element(path: Path, element: PlyElement, order: str, offset: int):
    # Fast path: every list has the same length (triangles) -> one structured read.
    with open(path, "rb") as f:
        f.seek(offset)
        fields = []
        for name, dt, lt in element.properties:
            if lt is None:
                fields.append((name, order + dt))
            else:
                count_dt = np.dtype(order + lt[0])
                k = (
                    int(np.frombuffer(f.read(count_dt.itemsize), count_dt)[0])
                    if element.count
                    else 0
                )
                f.seek(-count_dt.itemsize, os.SEEK_CUR)
                fields.append((name + "__n", order + lt[0]))
                fields.append((name, order + lt[1], (k,)))
            # Only the first list's length is peeked; the check below validates all rows.
        dtype = np.dtype(fields)
        buf = f.read(dtype.itemsize * element.count)
    if len(buf) < dtype.itemsize * element.count:
        raise DataError(path, f"file is truncated in element {element.name!r}")
    data = np.frombuffer(buf, dtype=dtype)
    result = {}
    for name, _dt, lt in element.properties:
        if lt is not None:
            counts = data[name + "__n"]
            if counts.size and np.any(counts != counts[0]):
                raise DataError(
                    path,
                    f"element {element.name!r}: lists of different lengths "
                    "(only triangle meshes are supported)",
                )
        result[name] = np.asarray(data[name])
    return result, offset + len(buf)


def _stack_lists(path: Path, element: PlyElement, result: dict[str, list]) -> dict:
    out = {}
    for name, dt, _ in element.properties:
        try:
            out[name] = np.array(result[name], dtype=dt)
        except ValueError:
            raise DataError(path, f"element {element.name!r}: lists of different lengths") from None
    return out


def write_ply(
    path: str | Path,
    vertex: dict[str, np.ndarray],
    face: dict[str, np.ndarray] | None = None,
    *,
    binary: bool = True,
) -> None:
    """Write a PLY with a ``vertex`` element (named columns) and an optional ``face`` element.

    ``face["vertex_indices"]`` is an ``(F, 3)`` int array written as a list property; other
    face columns are scalars. Written to a temp file and renamed, so readers never see half a file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0"]
    elements = [("vertex", vertex)] + ([("face", face)] if face is not None else [])
    arrays = []
    for name, columns in elements:
        n = len(next(iter(columns.values())))
        lines.append(f"element {name} {n}")
        fields = []
        for col, values in columns.items():
            values = np.asarray(values)
            if len(values) != n:
                raise ValueError(f"column {col!r} has {len(values)} rows, expected {n}")
            if values.ndim == 2:
                lines.append(f"property list uchar int {col}")
                fields.append((col + "__n", "<u1"))
                fields.append((col, "<i4", (values.shape[1],)))
            else:
                code = values.dtype.str[1:]
                if code not in _NUMPY_TO_PLY:
                    raise ValueError(f"column {col!r}: dtype {values.dtype} has no PLY type")
                lines.append(f"property {_NUMPY_TO_PLY[code]} {col}")
                fields.append((col, "<" + code))
        table = np.zeros(n, dtype=np.dtype(fields))
        for col, values in columns.items():
            values = np.asarray(values)
            if values.ndim == 2:
                table[col + "__n"] = values.shape[1]
            table[col] = values
        arrays.append(table)
    lines.append("end_header")
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(("\n".join(lines) + "\n").encode("ascii"))
        for table in arrays:
            if binary:
                f.write(table.tobytes())
            else:
                for row in table:
                    f.write((" ".join(_ascii_values(row)) + "\n").encode())
    os.replace(tmp, path)


def _ascii_values(row) -> list[str]:
    values = []
    for value in row.tolist():
        if isinstance(value, tuple | list | np.ndarray):
            values.extend(str(v) for v in value)
        else:
            values.append(repr(value) if isinstance(value, float) else str(value))
    return values


def write_mesh(
    path: str | Path, vertices: np.ndarray, triangles: np.ndarray, materials: np.ndarray
) -> None:
    """Write a triangle mesh (vertices in metres, world frame), one ``uint8`` material per face."""
    vertices = np.asarray(vertices, dtype=np.float64)
    write_ply(
        path,
        {"x": vertices[:, 0], "y": vertices[:, 1], "z": vertices[:, 2]},
        {
            "vertex_indices": np.asarray(triangles, dtype=np.int32),
            "material": np.asarray(materials, dtype=np.uint8),
        },
    )


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a mesh written by :func:`write_mesh`: vertices ``(V, 3)``, triangles ``(F, 3)``,
    materials ``uint8 (F,)`` (zeros when the file has no ``material`` face property)."""
    data = read_ply(path)
    if "vertex" not in data or "face" not in data:
        raise DataError(path, "a mesh PLY needs 'vertex' and 'face' elements")
    v = data["vertex"]
    vertices = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
    face = data["face"]
    key = "vertex_indices" if "vertex_indices" in face else "vertex_index"
    if key not in face:
        raise DataError(path, "face element has no 'vertex_indices' list")
    triangles = np.asarray(face[key], dtype=np.int32)
    if triangles.ndim != 2 or triangles.shape[1] != 3:
        raise DataError(path, "faces are not triangles")
    materials = np.asarray(face.get("material", np.zeros(len(triangles))), dtype=np.uint8)
    return vertices, triangles, materials


#: intensity properties, in the order they are looked for
INTENSITY_FIELDS = ("intensity", "reflectance", "scalar_intensity")


def read_ply_vertices(path: str | Path) -> dict[str, np.ndarray]:
    """The ``vertex`` element of a PLY point cloud: every property by name (x, y, z checked)."""
    data = read_ply(path)
    if "vertex" not in data:
        raise DataError(path, "PLY has no 'vertex' element")
    v = data["vertex"]
    for axis in "xyz":
        if axis not in v:
            raise DataError(path, f"PLY vertex element has no '{axis}' property")
    return v


def ply_points(vertices: dict[str, np.ndarray]) -> np.ndarray:
    """``float32 (N, 4)`` x, y, z and the first of :data:`INTENSITY_FIELDS` (else 0) of
    :func:`read_ply_vertices`' result."""
    v = vertices
    n = len(v["x"])
    intensity = next((v[k] for k in INTENSITY_FIELDS if k in v), np.zeros(n))
    return np.stack([v["x"], v["y"], v["z"], intensity], axis=1).astype(np.float32)


def read_ply_points(path: str | Path) -> np.ndarray:
    """Read a PLY point cloud as a ``float32 (N, 4)`` scan (intensity from ``intensity`` /
    ``reflectance`` / ``scalar_intensity`` when present, else 0)."""
    return ply_points(read_ply_vertices(path))
