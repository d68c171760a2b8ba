"""Shared pieces of the worlds: the street grid the trajectories drive on, and building shells."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dlc.sim import materials as mat
from dlc.sim.mesh import Mesh, MeshBuilder
from dlc.sim.worlds.layout import rect_sides, segment_frame


@dataclass
class StreetGrid:
    """Manhattan street network. Street centre lines run along ``x = xs[i]`` (north-south) and
    ``y = ys[j]`` (east-west); node ``(i, j)`` is their crossing. ``width`` is the street width (m).
    """

    xs: np.ndarray
    ys: np.ndarray
    width: float

    def node(self, i: int, j: int) -> np.ndarray:
        return np.array([self.xs[i], self.ys[j]])

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.xs), len(self.ys)

    def block_bounds(self) -> list[tuple[float, float, float, float, bool]]:
        """Rectangles between the streets, including one ring outside the grid:
        ``(x0, y0, x1, y1, inner)`` with ``inner`` False for the outer ring."""
        h = self.width / 2
        ex = np.concatenate([[self.xs[0] - (self.xs[1] - self.xs[0])], self.xs,
                             [self.xs[-1] + (self.xs[-1] - self.xs[-2])]])  # fmt: skip
        ey = np.concatenate([[self.ys[0] - (self.ys[1] - self.ys[0])], self.ys,
                             [self.ys[-1] + (self.ys[-1] - self.ys[-2])]])  # fmt: skip
        out = []
        for i in range(len(ex) - 1):
            for j in range(len(ey) - 1):
                inner = 0 < i < len(ex) - 2 and 0 < j < len(ey) - 2
                out.append((ex[i] + h, ey[j] + h, ex[i + 1] - h, ey[j + 1] - h, inner))
        return out

    def extent(self) -> tuple[float, float, float, float]:
        b = self.block_bounds()
        return (min(x[0] for x in b), min(x[1] for x in b), max(x[2] for x in b),
                max(x[3] for x in b))  # fmt: skip


@dataclass
class World:
    """A scene: its mesh (world frame, z up, ground at 0), the street grid, and driving limits."""

    name: str
    mesh: Mesh
    grid: StreetGrid
    drive: dict = field(default_factory=dict)


def grid_world(
    seed: int, salt: int, blocks_x: int, blocks_y: int, block_size_m, street_width_m: float
) -> tuple[np.random.Generator, MeshBuilder, StreetGrid]:
    """The start every world shares: its generator (seeded by ``(seed, salt)``), a mesh builder
    drawing from it with the ground plane already laid, and the random street grid."""
    rng = np.random.default_rng([seed, salt])
    b = MeshBuilder(rng)
    grid = make_grid(rng, blocks_x, blocks_y, block_size_m, street_width_m)
    ground(b, grid.extent())
    return rng, b, grid


def make_grid(rng: np.random.Generator, blocks_x: int, blocks_y: int, block_size_m,
              street_width_m: float) -> StreetGrid:  # fmt: skip
    """Street grid with ``blocks_x * blocks_y`` drivable blocks of random size, centred at 0."""
    lo, hi = block_size_m
    sx = rng.uniform(lo, hi, blocks_x) + street_width_m
    sy = rng.uniform(lo, hi, blocks_y) + street_width_m
    xs = np.concatenate([[0.0], np.cumsum(sx)])
    ys = np.concatenate([[0.0], np.cumsum(sy)])
    return StreetGrid(xs - xs[-1] / 2, ys - ys[-1] / 2, float(street_width_m))


def ground(b: MeshBuilder, extent, margin: float = 60.0, cell: float = 100.0) -> None:
    """Ground plane (tiled, so that albedo varies a little) over ``extent`` plus a margin."""
    x0, y0, x1, y1 = extent
    xs = np.arange(x0 - margin, x1 + margin + cell, cell)
    ys = np.arange(y0 - margin, y1 + margin + cell, cell)
    for i in range(len(xs) - 1):
        for j in range(len(ys) - 1):
            b.quad((xs[i], ys[j], 0), (xs[i + 1], ys[j], 0), (xs[i + 1], ys[j + 1], 0),
                   (xs[i], ys[j + 1], 0), mat.GROUND)  # fmt: skip


def facade(b: MeshBuilder, a, c, height: float, glass: str, rng: np.random.Generator,
           pillar_every: float = 0.0) -> None:  # fmt: skip
    """One vertical building wall over the 2-D segment ``a -> c``.

    ``glass``: ``"none"`` (diffuse wall), ``"shop"`` (glass shop front on the ground floor, 0.4 m to
    ~3.5 m, diffuse frame), ``"curtain"`` (glass from 0.3 m to the top, diffuse frame).
    ``pillar_every`` > 0 splits a curtain wall by diffuse mullions every that many metres.
    """
    a, u, length, _ = segment_frame(a, c)
    c = np.asarray(c, float)
    albedo = b.BASE_ALBEDO[mat.DIFFUSE] * rng.uniform(0.6, 1.4)
    if glass == "none" or length < 3.0:
        b.wall(a, c, 0.0, height, mat.DIFFUSE, albedo)
        return
    if glass == "shop":
        top = min(height - 0.5, rng.uniform(2.8, 3.8))
        m = rng.uniform(0.4, 1.5)
        p, q = a + u * m, c - u * m
        b.wall(a, p, 0.0, height, mat.DIFFUSE, albedo)
        b.wall(q, c, 0.0, height, mat.DIFFUSE, albedo)
        b.wall(p, q, 0.0, 0.4, mat.DIFFUSE, albedo)
        b.wall(p, q, 0.4, top, mat.GLASS)
        b.wall(p, q, top, height, mat.DIFFUSE, albedo)
        return
    # curtain wall, optionally with mullions
    b.wall(a, c, 0.0, 0.3, mat.DIFFUSE, albedo)
    n_pan = max(1, int(length // pillar_every)) if pillar_every > 0 else 1
    edges = np.linspace(0.0, length, n_pan + 1)
    mull = 0.25 if n_pan > 1 else 0.0
    for k in range(n_pan):
        s0, s1 = edges[k] + mull / 2, edges[k + 1] - mull / 2
        b.wall(a + u * s0, a + u * s1, 0.3, height, mat.GLASS)
        if mull and k < n_pan - 1:
            b.wall(a + u * s1, a + u * (s1 + mull), 0.3, height, mat.DIFFUSE, albedo)


def building(b: MeshBuilder, x0: float, y0: float, x1: float, y1: float, height: float,
             glass_sides: dict[str, str], rng: np.random.Generator,
             pillar_every: float = 0.0) -> None:  # fmt: skip
    """Axis-aligned building shell with a roof. ``glass_sides`` maps ``"s" | "e" | "n" | "w"`` to a
    :func:`facade` glass kind. Behind glass there is an interior (floor slabs and a few boxes) so
    that rays transmitted through the glass hit something."""
    for side, (a, c) in rect_sides(x0, y0, x1, y1).items():
        facade(b, a, c, height, glass_sides.get(side, "none"), rng, pillar_every)
    b.quad((x0, y0, height), (x1, y0, height), (x1, y1, height), (x0, y1, height), mat.DIFFUSE)
    kinds = set(glass_sides.values()) - {"none"}
    if not kinds:
        return
    # interior: slabs every 3.5-4 m, a core box and a few counters/shelves
    storey = rng.uniform(3.5, 4.2)
    for z in np.arange(storey, height - 0.5, storey):
        b.quad((x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z), mat.DIFFUSE)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    hx, hy = (x1 - x0) / 2, (y1 - y0) / 2
    if hx > 4 and hy > 4:
        b.box((cx - hx * 0.3, cy - hy * 0.3, 0), (cx + hx * 0.3, cy + hy * 0.3, height),
              mat.DIFFUSE)  # fmt: skip
    for _ in range(int(rng.integers(2, 6))):
        px, py = rng.uniform(x0 + 1, x1 - 1), rng.uniform(y0 + 1, y1 - 1)
        s = rng.uniform(0.5, 1.5, 2)
        b.box((px - s[0] / 2, py - s[1] / 2, 0), (px + s[0] / 2, py + s[1] / 2,
              rng.uniform(0.8, 2.2)), mat.DIFFUSE)  # fmt: skip


def tree(b: MeshBuilder, x: float, y: float, rng: np.random.Generator, scale: float = 1.0) -> None:
    """Trunk (diffuse) and an irregular crown (foliage)."""
    h = rng.uniform(2.5, 4.0) * scale
    r = rng.uniform(1.8, 3.2) * scale
    b.cylinder(x, y, rng.uniform(0.12, 0.25) * scale, 0.0, h + r * 0.3, mat.DIFFUSE, sides=6)
    b.blob((x, y, h + r * 0.8), (r, r, r * rng.uniform(0.8, 1.2)), mat.FOLIAGE)


def pole(b: MeshBuilder, x: float, y: float, rng: np.random.Generator) -> None:
    """Street-light / sign pole."""
    b.cylinder(x, y, rng.uniform(0.08, 0.16), 0.0, rng.uniform(5.0, 8.0), mat.DIFFUSE, sides=6)


def street_segments(grid: StreetGrid):
    """Yield every street segment between adjacent nodes as ``(a, c, axis)``; ``axis`` 0 when it
    runs along x. ``a``/``c`` are the 2-D end nodes."""
    nx, ny = grid.shape
    for j in range(ny):
        for i in range(nx - 1):
            yield grid.node(i, j), grid.node(i + 1, j), 0
    for i in range(nx):
        for j in range(ny - 1):
            yield grid.node(i, j), grid.node(i, j + 1), 1
