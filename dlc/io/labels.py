"""Noise labels: the lower 16 bits of a SemanticKITTI-style ``uint32`` label."""

from __future__ import annotations

import numpy as np

CLEAN = 0  #: a true return from the first surface hit
GHOST = 1  #: reflection ghost: multi-path behind glass / mirror-like surfaces
OUTLIER = 2  #: spurious outlier
MIXED = 3  #: mixed pixel at a depth edge
WEATHER = 4  #: return from a falling particle (snowflake, raindrop) in front of the surface

NAMES = {CLEAN: "clean", GHOST: "ghost", OUTLIER: "outlier", MIXED: "mixed", WEATHER: "weather"}


def noise_label(labels: np.ndarray) -> np.ndarray:
    """Noise class (lower 16 bits) of ``uint32`` labels."""
    return (np.asarray(labels, dtype=np.uint32) & np.uint32(0xFFFF)).astype(np.uint16)


def is_noise(labels: np.ndarray) -> np.ndarray:
    """Boolean mask of points that are not clean returns."""
    return noise_label(labels) != CLEAN
