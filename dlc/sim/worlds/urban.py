"""``urban``: KITTI-like streets - blocks of buildings with glass shop fronts, parked cars
(glass cabins), poles and street trees on raised pavements."""

from __future__ import annotations

import numpy as np

from dlc.sim import materials as mat
from dlc.sim.mesh import MeshBuilder
from dlc.sim.worlds.base import (
    World,
    building,
    ground,
    make_grid,
    pole,
    street_segments,
    tree,
)  # fmt: skip


def parked_car(b: MeshBuilder, x: float, y: float, yaw: float, rng: np.random.Generator) -> None:
    """Car body (diffuse) and cabin (glass, so cars make ghosts too)."""
    length, width = rng.uniform(3.9, 4.8), rng.uniform(1.7, 1.9)
    b.box((x - length / 2, y - width / 2, 0.3), (x + length / 2, y + width / 2, 1.0),
          mat.DIFFUSE, albedo=rng.uniform(0.2, 0.8), yaw=yaw)  # fmt: skip
    cl = length * rng.uniform(0.45, 0.55)
    b.box((x - cl / 2, y - width / 2 + 0.1, 1.0), (x + cl / 2, y + width / 2 - 0.1,
          rng.uniform(1.4, 1.6)), mat.GLASS, yaw=yaw)  # fmt: skip


def build_urban(
    seed: int,
    blocks_x: int = 4,
    blocks_y: int = 3,
    block_size_m=(60.0, 90.0),
    street_width_m: float = 14.0,
    sidewalk_m: float = 3.0,
    building_height_m=(8.0, 25.0),
    lot_width_m=(10.0, 25.0),
    shop_glass_prob: float = 0.45,
    curtain_glass_prob: float = 0.08,
    car_prob: float = 0.55,
    pole_spacing_m: float = 25.0,
    tree_spacing_m: float = 14.0,
    drive: dict | None = None,
    name: str = "urban",
) -> World:
    """Build the urban world from ``seed``; lengths in metres."""
    rng = np.random.default_rng([seed, 1])
    b = MeshBuilder(rng)
    grid = make_grid(rng, blocks_x, blocks_y, block_size_m, street_width_m)
    ground(b, grid.extent())
    for x0, y0, x1, y1, _inner in grid.block_bounds():
        b.box((x0, y0, 0.0), (x1, y1, 0.15), mat.GROUND)  # raised pavement
        bx0, by0, bx1, by1 = x0 + sidewalk_m, y0 + sidewalk_m, x1 - sidewalk_m, y1 - sidewalk_m
        depth = min((by1 - by0) / 2 - 1.0, rng.uniform(10.0, 18.0))
        for row, (ya, yb, side) in enumerate(((by0, by0 + depth, "s"), (by1 - depth, by1, "n"))):
            x = bx0
            while x < bx1 - 4.0:
                w = min(rng.uniform(*lot_width_m), bx1 - x)
                if bx1 - (x + w) < 6.0:
                    w = bx1 - x
                sides = {}
                faces = [side] + (["w"] if x == bx0 else []) + (["e"] if x + w >= bx1 else [])
                for f in faces:
                    u = rng.random()
                    sides[f] = (
                        "curtain"
                        if u < curtain_glass_prob
                        else "shop"
                        if u < curtain_glass_prob + shop_glass_prob
                        else "none"
                    )
                if rng.random() < 0.1 and x > bx0:  # an alley now and then
                    x += rng.uniform(2.0, 4.0)
                    continue
                building(b, x, ya, x + w, yb, rng.uniform(*building_height_m), sides, rng)
                x += w
            del row
        # street furniture along the four kerbs
        for (ax, ay), (cx, cy) in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)),
                                   ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))):  # fmt: skip
            d = np.array([cx - ax, cy - ay])
            length = float(np.linalg.norm(d))
            u = d / length
            n = np.array([-u[1], u[0]])  # points into the block (blocks are walked ccw)
            for s in np.arange(rng.uniform(3, pole_spacing_m), length - 3, pole_spacing_m):
                p = np.array([ax, ay]) + u * s + n * 0.6
                pole(b, p[0], p[1], rng)
            for s in np.arange(rng.uniform(5, tree_spacing_m), length - 5, tree_spacing_m):
                if rng.random() < 0.6:
                    p = np.array([ax, ay]) + u * s + n * rng.uniform(1.2, sidewalk_m - 0.8)
                    tree(b, p[0], p[1], rng, scale=rng.uniform(0.7, 1.0))
    # parked cars along both kerbs of every street segment, clear of the junctions
    half = street_width_m / 2
    for a, c, _axis in street_segments(grid):
        length = float(np.linalg.norm(c - a))
        u = (c - a) / length
        n = np.array([-u[1], u[0]])
        for sgn in (-1.0, 1.0):
            s = half + 6.0
            while s < length - half - 6.0:
                if rng.random() < car_prob:
                    p = a + u * s + sgn * n * (half - 1.3)
                    parked_car(b, p[0], p[1], np.arctan2(u[1], u[0]) + rng.normal(0, 0.03), rng)
                s += rng.uniform(5.5, 9.0)
    return World(name, b.build(), grid, dict(drive or {}))
