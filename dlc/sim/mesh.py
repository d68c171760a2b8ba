"""A tiny triangle-mesh builder for the procedural worlds (boxes, quads, cylinders, blobs).

All coordinates are metres in the world (mesh) frame, z up, ground at ``z = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlc.sim import materials as mat


@dataclass
class Mesh:
    """Triangle soup: ``vertices`` float64 (V, 3), ``triangles`` int32 (F, 3), ``materials``
    uint8 (F,), ``reflectivity`` float32 (F,) (Lambertian albedo in [0, 1])."""

    vertices: np.ndarray
    triangles: np.ndarray
    materials: np.ndarray
    reflectivity: np.ndarray

    @property
    def num_triangles(self) -> int:
        return int(len(self.triangles))


class MeshBuilder:
    """Accumulates primitives; :meth:`build` concatenates them into one :class:`Mesh`.

    ``rng`` gives every primitive a slightly different albedo so that intensities vary.
    """

    BASE_ALBEDO = {mat.DIFFUSE: 0.45, mat.GLASS: 0.12, mat.FOLIAGE: 0.3, mat.GROUND: 0.22}

    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self._v: list[np.ndarray] = []
        self._f: list[np.ndarray] = []
        self._m: list[np.ndarray] = []
        self._r: list[np.ndarray] = []
        self._nv = 0

    def add(self, vertices: np.ndarray, faces: np.ndarray, material: int, albedo=None) -> None:
        """Add raw triangles (``faces`` index into ``vertices``)."""
        vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        if albedo is None:
            albedo = self.BASE_ALBEDO[material] * self.rng.uniform(0.7, 1.3)
        self._v.append(vertices)
        self._f.append(faces + self._nv)
        self._m.append(np.full(len(faces), material, dtype=np.uint8))
        self._r.append(np.full(len(faces), min(albedo, 1.0), dtype=np.float32))
        self._nv += len(vertices)

    def quad(self, p0, p1, p2, p3, material: int, albedo=None) -> None:
        """Planar quad with corners in order (two triangles)."""
        self.add(np.array([p0, p1, p2, p3]), [[0, 1, 2], [0, 2, 3]], material, albedo)

    def wall(self, a, b, z0: float, z1: float, material: int, albedo=None) -> None:
        """Vertical rectangle over the 2-D segment ``a -> b`` between heights ``z0`` and ``z1``."""
        (ax, ay), (bx, by) = a, b
        self.quad((ax, ay, z0), (bx, by, z0), (bx, by, z1), (ax, ay, z1), material, albedo)

    def box(self, lo, hi, material: int, albedo=None, yaw: float = 0.0) -> None:
        """Closed box from corner ``lo`` to ``hi`` (x, y, z), optionally rotated (yaw, rad)."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        corners = np.array(
            [[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])]
        )
        if yaw:
            c = (lo + hi) / 2
            cs, sn = np.cos(yaw), np.sin(yaw)
            d = corners[:, :2] - c[:2]
            corners[:, 0] = c[0] + cs * d[:, 0] - sn * d[:, 1]
            corners[:, 1] = c[1] + sn * d[:, 0] + cs * d[:, 1]
        faces = [
            [0, 2, 1], [1, 2, 3],  # bottom
            [4, 5, 6], [5, 7, 6],  # top
            [0, 1, 4], [1, 5, 4],  # -y
            [2, 6, 3], [3, 6, 7],  # +y
            [0, 4, 2], [2, 4, 6],  # -x
            [1, 3, 5], [3, 7, 5],  # +x
        ]  # fmt: skip
        self.add(corners, faces, material, albedo)

    def cylinder(self, x: float, y: float, r: float, z0: float, z1: float, material: int,
                 sides: int = 8, albedo=None) -> None:  # fmt: skip
        """Vertical prism with ``sides`` faces (poles, trunks, pillars), with a top cap."""
        a = np.arange(sides) * 2 * np.pi / sides
        ring = np.stack([x + r * np.cos(a), y + r * np.sin(a)], 1)
        v = np.concatenate([np.c_[ring, np.full(sides, z0)], np.c_[ring, np.full(sides, z1)]])
        v = np.vstack([v, [x, y, z1]])
        i = np.arange(sides)
        j = (i + 1) % sides
        f = np.concatenate(
            [np.stack([i, j, j + sides], 1), np.stack([i, j + sides, i + sides], 1),
             np.stack([i + sides, j + sides, np.full(sides, 2 * sides)], 1)]
        )  # fmt: skip
        self.add(v, f, material, albedo)

    def blob(self, centre, radii, material: int, jitter: float = 0.15, albedo=None) -> None:
        """Irregular ellipsoid (icosphere, one subdivision, jittered vertices): tree crowns."""
        v, f = _icosphere()
        v = v * (1.0 + self.rng.uniform(-jitter, jitter, size=(len(v), 1)))
        self.add(v * np.asarray(radii) + np.asarray(centre), f, material, albedo)

    def build(self) -> Mesh:
        return Mesh(
            vertices=np.concatenate(self._v),
            triangles=np.concatenate(self._f).astype(np.int32),
            materials=np.concatenate(self._m),
            reflectivity=np.concatenate(self._r),
        )


_ICO: tuple[np.ndarray, np.ndarray] | None = None


def _icosphere() -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere, one subdivision (42 vertices, 80 faces), cached."""
    global _ICO
    if _ICO is None:
        t = (1 + 5**0.5) / 2
        v = np.array(
            [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
             [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float
        )  # fmt: skip
        f = [
            [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
            [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
            [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
        ]  # fmt: skip
        verts = [tuple(x) for x in v]
        index = {}

        def mid(a: int, b: int) -> int:
            key = (min(a, b), max(a, b))
            if key not in index:
                index[key] = len(verts)
                verts.append(tuple((np.array(verts[a]) + np.array(verts[b])) / 2))
            return index[key]

        faces = []
        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            faces += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        vv = np.array(verts)
        _ICO = (vv / np.linalg.norm(vv, axis=1, keepdims=True), np.array(faces))
    return _ICO
