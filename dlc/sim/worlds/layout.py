"""2-D layout helpers of the worlds: the sides of a block, a segment's local frame, and the
stations along a side where street furniture stands (metres, world x/y)."""

from __future__ import annotations

import numpy as np


def rect_sides(x0: float, y0: float, x1: float, y1: float) -> dict[str, tuple]:
    """The sides ``"s" | "e" | "n" | "w"`` of an axis-aligned rectangle as 2-D ``(a, c)`` end
    points, in that order: a counter-clockwise walk, so the interior is on the left."""
    return {"s": ((x0, y0), (x1, y0)), "e": ((x1, y0), (x1, y1)),
            "n": ((x1, y1), (x0, y1)), "w": ((x0, y1), (x0, y0))}  # fmt: skip


#: Outward unit normal of each side of :func:`rect_sides`.
OUTWARD = {"s": (0, -1), "e": (1, 0), "n": (0, 1), "w": (-1, 0)}


def segment_frame(a, c) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """``(a, u, length, left)`` of the 2-D segment ``a -> c``: its start (float array), unit
    direction, length (m) and the unit normal on its left (``u`` turned by +90 degrees)."""
    a, c = np.asarray(a, float), np.asarray(c, float)
    length = float(np.linalg.norm(c - a))
    u = (c - a) / length
    return a, u, length, np.array([-u[1], u[0]])


def stations(rng: np.random.Generator, margin: float, spacing: float, length: float) -> np.ndarray:
    """Distances (m) along a side of ``length`` every ``spacing``, from a random start in
    ``[margin, spacing)`` to ``margin`` before the end (poles, trees)."""
    return np.arange(rng.uniform(margin, spacing), length - margin, spacing)
