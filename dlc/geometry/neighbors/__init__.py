"""Neighbour search behind one narrow interface, with backends chosen by name.

Callers build an index with :func:`build` (``backend="octree"``, the native octree of
:mod:`dlc.geometry.neighbors.octree` and the default when built, or ``"kdtree"``, scipy;
more with :func:`register_backend`) and use only the methods of
:class:`~dlc.geometry.neighbors.base.NeighborIndex` (radius, knn, sample_within,
sample_two_radii). Distances are Euclidean in the frame of the indexed points (metres).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dlc.errors import ConfigError
from dlc.geometry.neighbors import octree
from dlc.geometry.neighbors.base import (
    DEFAULT_MAX_CANDIDATES,
    NeighborIndex,
    as_rng,
    sample_from_candidates,
)
from dlc.geometry.neighbors.kdtree import KDTreeIndex

__all__ = [
    "BACKENDS",
    "DEFAULT_MAX_CANDIDATES",
    "KDTreeIndex",
    "NeighborIndex",
    "as_rng",
    "build",
    "default_backend",
    "register_backend",
    "sample_from_candidates",
]

BACKENDS: dict[str, Callable[..., NeighborIndex]] = {
    "kdtree": KDTreeIndex,
    "octree": octree.OctreeIndex,
}


def register_backend(name: str, factory: Callable[..., NeighborIndex]) -> None:
    """Make ``factory(points, **kwargs) -> NeighborIndex`` available as ``backend=name``."""
    BACKENDS[name] = factory


def default_backend() -> str:
    """``"octree"`` when its native module is built (make setup), else ``"kdtree"``."""
    return "octree" if octree.available() else "kdtree"


def build(points: np.ndarray, backend: str | None = None, **kwargs) -> NeighborIndex:
    """Build a neighbour index over ``(N, >=3)`` points with the named backend (default:
    :func:`default_backend`, the octree: faster, and exact uniform sampling in the ball)."""
    if backend is None:
        backend = default_backend()
    if backend not in BACKENDS:
        raise ConfigError(
            f"unknown neighbour-search backend {backend!r}; available: {sorted(BACKENDS)}"
        )
    return BACKENDS[backend](points, **kwargs)
