"""``urban``: KITTI-like streets - blocks of buildings with glass shop fronts, parked cars
(glass cabins), poles and street trees on raised pavements."""

from __future__ import annotations

import numpy as np

from dlc.sim import materials as mat
from dlc.sim.mesh import MeshBuilder
from dlc.sim.worlds.base import StreetGrid, World, building, grid_world, pole, street_segments, tree
from dlc.sim.worlds.layout import rect_sides, segment_frame, stations


def parked_car(b: MeshBuilder, x: float, y: float, yaw: float, rng: np.random.Generator) -> None:
    """Car body (diffuse) and cabin (glass, so cars make ghosts too)."""
    length, width = rng.uniform(3.9, 4.8), rng.uniform(1.7, 1.9)
    b.box((x - length / 2, y - width / 2, 0.3), (x + length / 2, y + width / 2, 1.0),
          mat.DIFFUSE, albedo=rng.uniform(0.2, 0.8), yaw=yaw)  # fmt: skip
    cl = length * rng.uniform(0.45, 0.55)
    b.box((x - cl / 2, y - width / 2 + 0.1, 1.0), (x + cl / 2, y + width / 2 - 0.1,
          rng.uniform(1.4, 1.6)), mat.GLASS, yaw=yaw)  # fmt: skip


def facade_glass(u: float, curtain_glass_prob: float, shop_glass_prob: float) -> str:
    """The :func:`~dlc.sim.worlds.base.facade` glass kind for a uniform draw ``u``."""
    if u < curtain_glass_prob:
        return "curtain"
    return "shop" if u < curtain_glass_prob + shop_glass_prob else "none"


def block_buildings(b: MeshBuilder, rng: np.random.Generator, lots, building_height_m,
                    lot_width_m, shop_glass_prob: float,
                    curtain_glass_prob: float) -> None:  # fmt: skip
    """Two rows of buildings (south and north) on the lots ``(x0, y0, x1, y1)`` of a block,
    with random lot widths and an alley now and then; only street-facing facades get glass."""
    bx0, by0, bx1, by1 = lots
    depth = min((by1 - by0) / 2 - 1.0, rng.uniform(10.0, 18.0))
    for ya, yb, side in ((by0, by0 + depth, "s"), (by1 - depth, by1, "n")):
        x = bx0
        while x < bx1 - 4.0:
            w = min(rng.uniform(*lot_width_m), bx1 - x)
            if bx1 - (x + w) < 6.0:
                w = bx1 - x
            faces = [side] + (["w"] if x == bx0 else []) + (["e"] if x + w >= bx1 else [])
            sides = {f: facade_glass(rng.random(), curtain_glass_prob, shop_glass_prob)
                     for f in faces}  # fmt: skip
            if rng.random() < 0.1 and x > bx0:  # an alley now and then
                x += rng.uniform(2.0, 4.0)
                continue
            building(b, x, ya, x + w, yb, rng.uniform(*building_height_m), sides, rng)
            x += w


def kerb_furniture(b: MeshBuilder, rng: np.random.Generator, rect, sidewalk_m: float,
                   pole_spacing_m: float, tree_spacing_m: float) -> None:  # fmt: skip
    """Poles 0.6 m inside the four kerbs of a block ``(x0, y0, x1, y1)`` and trees on the
    pavement behind them."""
    for a, c in rect_sides(*rect).values():
        a, u, length, n = segment_frame(a, c)  # n points into the block (the walk is ccw)
        for s in stations(rng, 3, pole_spacing_m, length):
            p = a + u * s + n * 0.6
            pole(b, p[0], p[1], rng)
        for s in stations(rng, 5, tree_spacing_m, length):
            if rng.random() < 0.6:
                p = a + u * s + n * rng.uniform(1.2, sidewalk_m - 0.8)
                tree(b, p[0], p[1], rng, scale=rng.uniform(0.7, 1.0))


def parked_cars(b: MeshBuilder, rng: np.random.Generator, grid: StreetGrid,
                car_prob: float) -> None:  # fmt: skip
    """Cars along both kerbs of every street segment, clear of the junctions."""
    half = grid.width / 2
    for a, c, _axis in street_segments(grid):
        a, u, length, n = segment_frame(a, c)
        for sgn in (-1.0, 1.0):
            s = half + 6.0
            while s < length - half - 6.0:
                if rng.random() < car_prob:
                    p = a + u * s + sgn * n * (half - 1.3)
                    parked_car(b, p[0], p[1], np.arctan2(u[1], u[0]) + rng.normal(0, 0.03), rng)
                s += rng.uniform(5.5, 9.0)


def build_urban(
    seed: int,
    blocks_x: int = 4,
    blocks_y: int = 3,
    block_size_m: tuple[float, float] = (60.0, 90.0),
    street_width_m: float = 14.0,
    sidewalk_m: float = 3.0,
    building_height_m: tuple[float, float] = (8.0, 25.0),
    lot_width_m: tuple[float, float] = (10.0, 25.0),
    shop_glass_prob: float = 0.45,
    curtain_glass_prob: float = 0.08,
    car_prob: float = 0.55,
    pole_spacing_m: float = 25.0,
    tree_spacing_m: float = 14.0,
    drive: dict | None = None,
    name: str = "urban",
) -> World:
    """Build the urban world from ``seed``; lengths in metres."""
    rng, b, grid = grid_world(seed, 1, blocks_x, blocks_y, block_size_m, street_width_m)
    for x0, y0, x1, y1, _inner in grid.block_bounds():
        b.box((x0, y0, 0.0), (x1, y1, 0.15), mat.GROUND)  # raised pavement
        sw = sidewalk_m
        block_buildings(b, rng, (x0 + sw, y0 + sw, x1 - sw, y1 - sw), building_height_m,
                        lot_width_m, shop_glass_prob, curtain_glass_prob)  # fmt: skip
        kerb_furniture(b, rng, (x0, y0, x1, y1), sidewalk_m, pole_spacing_m, tree_spacing_m)
    parked_cars(b, rng, grid, car_prob)
    return World(name, b.build(), grid, dict(drive or {}))
