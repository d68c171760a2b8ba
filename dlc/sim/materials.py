"""Surface materials of the synthetic worlds (one ``uint8`` id per mesh triangle).

The ids are what ``sequences/XX/mesh.ply`` stores per face and what the simulator writes into
bits 16-23 of every label (the material of the first surface the ray met).
"""

from __future__ import annotations

DIFFUSE = 0  # walls, cars, poles, trunks: opaque Lambertian
GLASS = 1  # glass / mirror-like: reflection ghosts, transmission, weak surface return
FOLIAGE = 2  # tree crowns, hedges: opaque here, but noisier ranges
GROUND = 3  # roads, lawns, pavements

NAMES = {DIFFUSE: "diffuse", GLASS: "glass", FOLIAGE: "foliage", GROUND: "ground"}

#: RGB colours used by the overview plots.
COLORS = {
    DIFFUSE: (0.55, 0.55, 0.6),
    GLASS: (0.2, 0.6, 0.95),
    FOLIAGE: (0.2, 0.65, 0.25),
    GROUND: (0.85, 0.85, 0.8),
}
