"""``corridor`` (the paper's case 2): narrow passages between tall buildings whose faces are long
glass walls, with colonnades of pillars in front of them."""

from __future__ import annotations

import numpy as np

from dlc.sim import materials as mat
from dlc.sim.mesh import MeshBuilder
from dlc.sim.worlds.base import World, building, ground, make_grid


def build_corridor(
    seed: int,
    blocks_x: int = 4,
    blocks_y: int = 3,
    block_size_m=(35.0, 60.0),
    street_width_m: float = 7.0,
    building_height_m=(12.0, 30.0),
    glass_wall_prob: float = 0.65,
    mullion_every_m: float = 3.0,
    pillar_prob: float = 0.6,
    pillar_spacing_m: float = 6.0,
    pillar_offset_m: float = 1.2,
    drive: dict | None = None,
    name: str = "corridor",
) -> World:
    """Build the corridor world from ``seed``; lengths in metres."""
    rng = np.random.default_rng([seed, 3])

    b = MeshBuilder(rng)
    grid = make_grid(rng, blocks_x, blocks_y, block_size_m, street_width_m)
    ground(b, grid.extent())
    for x0, y0, x1, y1, _inner in grid.block_bounds():
        x0, y0, x1, y1 = x0 + 0.3, y0 + 0.3, x1 - 0.3, y1 - 0.3
        sides = {s: ("curtain" if rng.random() < glass_wall_prob else "none") for s in "senw"}
        building(b, x0, y0, x1, y1, rng.uniform(*building_height_m), sides, rng,
                 pillar_every=mullion_every_m)  # fmt: skip
        faces = {
            "s": ((x0, y0), (x1, y0), (0, -1)),
            "e": ((x1, y0), (x1, y1), (1, 0)),
            "n": ((x1, y1), (x0, y1), (0, 1)),
            "w": ((x0, y1), (x0, y0), (-1, 0)),
        }
        for side, (a, c, n) in faces.items():
            if sides[side] == "none" or rng.random() > pillar_prob:
                continue
            a, c, n = np.asarray(a, float), np.asarray(c, float), np.asarray(n, float)
            length = float(np.linalg.norm(c - a))
            u = (c - a) / length
            r = rng.uniform(0.2, 0.35)
            for s in np.arange(pillar_spacing_m / 2, length - 1.0, pillar_spacing_m):
                p = a + u * s + n * pillar_offset_m
                b.cylinder(p[0], p[1], r, 0.0, rng.uniform(4.0, 6.0), mat.DIFFUSE, sides=8)
    return World(name, b.build(), grid, dict(drive or {}))
