"""``garden`` (the paper's case 1): lawns crossed by paths, trees, hedges and glass-faced
buildings standing in the lawns."""

from __future__ import annotations

import numpy as np

from dlc.sim import materials as mat
from dlc.sim.mesh import MeshBuilder
from dlc.sim.worlds.base import World, building, ground, make_grid, pole, tree


def hedge_line(b: MeshBuilder, a, c, rng: np.random.Generator, height, thickness=0.8) -> None:
    """Hedge (foliage boxes) along ``a -> c`` with random gaps."""
    a, c = np.asarray(a, float), np.asarray(c, float)
    length = float(np.linalg.norm(c - a))
    u = (c - a) / length
    s = 0.0
    while s < length - 1.0:
        seg = min(rng.uniform(6.0, 25.0), length - s)
        p, q = a + u * s, a + u * (s + seg)
        lo = np.minimum(p, q) - thickness / 2 * np.abs(u[::-1])
        hi = np.maximum(p, q) + thickness / 2 * np.abs(u[::-1])
        b.box((lo[0], lo[1], 0.0), (hi[0], hi[1], rng.uniform(*height)), mat.FOLIAGE)
        s += seg + rng.uniform(2.0, 6.0)


def build_garden(
    seed: int,
    blocks_x: int = 3,
    blocks_y: int = 3,
    block_size_m=(70.0, 110.0),
    street_width_m: float = 5.0,
    hedge_height_m=(1.1, 2.0),
    hedge_prob: float = 0.7,
    trees_per_ha: float = 60.0,
    building_prob: float = 0.6,
    building_size_m=(14.0, 35.0),
    building_height_m=(6.0, 16.0),
    glass_prob: float = 0.8,
    pole_spacing_m: float = 30.0,
    drive: dict | None = None,
    name: str = "garden",
) -> World:
    """Build the garden world from ``seed``; lengths in metres."""
    rng = np.random.default_rng([seed, 2])
    b = MeshBuilder(rng)
    grid = make_grid(rng, blocks_x, blocks_y, block_size_m, street_width_m)
    ground(b, grid.extent())
    for x0, y0, x1, y1, _inner in grid.block_bounds():
        e = 1.0  # hedges 1 m off the path edge
        for a, c in (
            ((x0 + e, y0 + e), (x1 - e, y0 + e)),
            ((x1 - e, y0 + e), (x1 - e, y1 - e)),
            ((x1 - e, y1 - e), (x0 + e, y1 - e)),
            ((x0 + e, y1 - e), (x0 + e, y0 + e)),
        ):
            if rng.random() < hedge_prob:
                hedge_line(b, a, c, rng, hedge_height_m)
            d = np.subtract(c, a)
            length = float(np.linalg.norm(d))
            for s in np.arange(rng.uniform(5, pole_spacing_m), length - 5, pole_spacing_m):
                p = np.asarray(a) + d / length * s - np.array([-d[1], d[0]]) / length * 0.5
                pole(b, p[0], p[1], rng)
        occupied = []
        if rng.random() < building_prob:
            w, h = rng.uniform(*building_size_m, 2)
            w, h = min(w, x1 - x0 - 16), min(h, y1 - y0 - 16)
            if w > 8 and h > 8:
                bx = rng.uniform(x0 + 8, x1 - 8 - w)
                by = rng.uniform(y0 + 8, y1 - 8 - h)
                sides = {s: ("curtain" if rng.random() < glass_prob else "shop") for s in "senw"}
                building(b, bx, by, bx + w, by + h, rng.uniform(*building_height_m), sides, rng,
                         pillar_every=rng.uniform(2.5, 5.0))  # fmt: skip
                occupied.append((bx - 3, by - 3, bx + w + 3, by + h + 3))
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
    return World(name, b.build(), grid, dict(drive or {}))
