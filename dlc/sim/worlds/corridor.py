"""``corridor`` (the paper's case 2): narrow passages between tall buildings whose faces are long
glass walls, with colonnades of pillars in front of them."""

from __future__ import annotations

import numpy as np

from dlc.sim import materials as mat
from dlc.sim.worlds.base import World, building, grid_world
from dlc.sim.worlds.layout import OUTWARD, rect_sides, segment_frame


def build_corridor(
    seed: int,
    blocks_x: int = 4,
    blocks_y: int = 3,
    block_size_m: tuple[float, float] = (35.0, 60.0),
    street_width_m: float = 7.0,
    building_height_m: tuple[float, float] = (12.0, 30.0),
    glass_wall_prob: float = 0.65,
    mullion_every_m: float = 3.0,
    pillar_prob: float = 0.6,
    pillar_spacing_m: float = 6.0,
    pillar_offset_m: float = 1.2,
    drive: dict | None = None,
    name: str = "corridor",
) -> World:
    """Build the corridor world from ``seed``; lengths in metres."""
    rng, b, grid = grid_world(seed, 3, blocks_x, blocks_y, block_size_m, street_width_m)
    for x0, y0, x1, y1, _inner in grid.block_bounds():
        x0, y0, x1, y1 = x0 + 0.3, y0 + 0.3, x1 - 0.3, y1 - 0.3
        sides = {s: ("curtain" if rng.random() < glass_wall_prob else "none") for s in "senw"}
        building(b, x0, y0, x1, y1, rng.uniform(*building_height_m), sides, rng,
                 pillar_every=mullion_every_m)  # fmt: skip
        for side, (a, c) in rect_sides(x0, y0, x1, y1).items():
            if sides[side] == "none" or rng.random() > pillar_prob:
                continue
            a, u, length, _ = segment_frame(a, c)
            n = np.asarray(OUTWARD[side], float)
            r = rng.uniform(0.2, 0.35)
            for s in np.arange(pillar_spacing_m / 2, length - 1.0, pillar_spacing_m):
                p = a + u * s + n * pillar_offset_m
                b.cylinder(p[0], p[1], r, 0.0, rng.uniform(4.0, 6.0), mat.DIFFUSE, sides=8)
    return World(name, b.build(), grid, dict(drive or {}))
