"""``garden`` (the paper's case 1): lawns crossed by paths, trees, hedges and glass-faced
buildings standing in the lawns."""

from __future__ import annotations

import numpy as np

from dlc.sim import materials as mat
from dlc.sim.mesh import MeshBuilder
from dlc.sim.worlds.base import World, building, grid_world, pole, tree
from dlc.sim.worlds.layout import rect_sides, segment_frame, stations


def hedge_line(b: MeshBuilder, a, c, rng: np.random.Generator, height, thickness=0.8) -> None:
    """Hedge (foliage boxes) along ``a -> c`` with random gaps."""
    a, u, length, _ = segment_frame(a, c)
    s = 0.0
    while s < length - 1.0:
        seg = min(rng.uniform(6.0, 25.0), length - s)
        p, q = a + u * s, a + u * (s + seg)
        lo = np.minimum(p, q) - thickness / 2 * np.abs(u[::-1])
        hi = np.maximum(p, q) + thickness / 2 * np.abs(u[::-1])
        b.box((lo[0], lo[1], 0.0), (hi[0], hi[1], rng.uniform(*height)), mat.FOLIAGE)
        s += seg + rng.uniform(2.0, 6.0)


def block_edges(b: MeshBuilder, rng: np.random.Generator, rect, hedge_prob: float,
                hedge_height_m, pole_spacing_m: float) -> None:  # fmt: skip
    """Along each edge of a block ``(x0, y0, x1, y1)``: a hedge 1 m inside it (with probability
    ``hedge_prob``) and poles 0.5 m outside it, on the path."""
    x0, y0, x1, y1 = rect
    e = 1.0  # hedges 1 m off the path edge
    for a, c in rect_sides(x0 + e, y0 + e, x1 - e, y1 - e).values():
        if rng.random() < hedge_prob:
            hedge_line(b, a, c, rng, hedge_height_m)
        a, u, length, left = segment_frame(a, c)
        for s in stations(rng, 5, pole_spacing_m, length):
            p = a + u * s - left * 0.5
            pole(b, p[0], p[1], rng)


def lawn_building(b: MeshBuilder, rng: np.random.Generator, rect, building_size_m,
                  building_height_m, glass_prob: float) -> tuple | None:  # fmt: skip
    """A glass-faced building at least 8 m inside the block ``(x0, y0, x1, y1)`` when it fits;
    returns the area it keeps clear of trees (3 m around it), or None."""
    x0, y0, x1, y1 = rect
    w, h = rng.uniform(*building_size_m, 2)
    w, h = min(w, x1 - x0 - 16), min(h, y1 - y0 - 16)
    if not (w > 8 and h > 8):
        return None
    # max(): when the size was clipped to the block, rounding can put high a hair below low
    bx = rng.uniform(x0 + 8, max(x1 - 8 - w, x0 + 8))
    by = rng.uniform(y0 + 8, max(y1 - 8 - h, y0 + 8))
    sides = {s: ("curtain" if rng.random() < glass_prob else "shop") for s in "senw"}
    building(b, bx, by, bx + w, by + h, rng.uniform(*building_height_m), sides, rng,
             pillar_every=rng.uniform(2.5, 5.0))  # fmt: skip
    return (bx - 3, by - 3, bx + w + 3, by + h + 3)


def lawn_trees(b: MeshBuilder, rng: np.random.Generator, rect, trees_per_ha: float,
               occupied: list[tuple]) -> None:  # fmt: skip
    """Poisson-many trees at least 3 m inside the block, outside ``occupied`` and 4 m apart."""
    x0, y0, x1, y1 = rect
    n_trees = rng.poisson(trees_per_ha * (x1 - x0) * (y1 - y0) / 1e4)
    placed: list[tuple[float, float]] = []
    for _ in range(int(n_trees)):
        px, py = rng.uniform(x0 + 3, x1 - 3), rng.uniform(y0 + 3, y1 - 3)
        if any(o[0] < px < o[2] and o[1] < py < o[3] for o in occupied):
            continue
        if any((px - qx) ** 2 + (py - qy) ** 2 < 16 for qx, qy in placed):
            continue
        placed.append((px, py))
        tree(b, px, py, rng, scale=rng.uniform(0.8, 1.5))


def build_garden(
    seed: int,
    blocks_x: int = 3,
    blocks_y: int = 3,
    block_size_m: tuple[float, float] = (70.0, 110.0),
    street_width_m: float = 5.0,
    hedge_height_m: tuple[float, float] = (1.1, 2.0),
    hedge_prob: float = 0.7,
    trees_per_ha: float = 60.0,
    building_prob: float = 0.6,
    building_size_m: tuple[float, float] = (14.0, 35.0),
    building_height_m: tuple[float, float] = (6.0, 16.0),
    glass_prob: float = 0.8,
    pole_spacing_m: float = 30.0,
    drive: dict | None = None,
    name: str = "garden",
) -> World:
    """Build the garden world from ``seed``; lengths in metres."""
    rng, b, grid = grid_world(seed, 2, blocks_x, blocks_y, block_size_m, street_width_m)
    for *rect, _inner in grid.block_bounds():
        block_edges(b, rng, rect, hedge_prob, hedge_height_m, pole_spacing_m)
        occupied = []
        if rng.random() < building_prob:
            area = lawn_building(b, rng, rect, building_size_m, building_height_m, glass_prob)
            if area is not None:
                occupied.append(area)
        lawn_trees(b, rng, rect, trees_per_ha, occupied)
    return World(name, b.build(), grid, dict(drive or {}))
