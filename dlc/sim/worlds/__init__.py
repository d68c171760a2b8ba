"""Procedural worlds. Each builder takes a seed and its scene-config keys and returns a
:class:`~dlc.sim.worlds.base.World` (mesh + drivable street grid)."""

from dlc.sim.worlds.base import StreetGrid, World
from dlc.sim.worlds.corridor import build_corridor
from dlc.sim.worlds.garden import build_garden
from dlc.sim.worlds.urban import build_urban

__all__ = ["StreetGrid", "World", "build_urban", "build_garden", "build_corridor"]
