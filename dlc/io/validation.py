"""Checks of loaded scans. Bad input fails early with a :class:`DataError` naming the file."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from dlc.errors import ConfigError, DataError

#: what ``dataset.nonfinite`` may be: stop on NaN/inf rows, or drop them with a counted warning
NONFINITE = ("raise", "drop")
#: what ``dataset.poses_format`` may be (``auto``: by suffix or column count)
POSES_FORMATS = ("auto", "kitti", "tum")


def check_choice(setting: str, value: object, choices: tuple[str, ...]) -> None:
    """Raise :class:`ConfigError` naming ``setting`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ConfigError(f"{setting}={value!r}: use {' or '.join(choices)}")


def check_scan_period(scan_period_s: float) -> None:
    """``dataset.scan_period_s``: the nominal time between scans (seconds), positive."""
    if not scan_period_s > 0:
        raise ConfigError(f"dataset.scan_period_s={scan_period_s!r}: use a period > 0 s")


def check_scan(
    points: np.ndarray,
    path: str | Path,
    *,
    nonfinite: str = "raise",
    allow_empty: bool = False,
) -> np.ndarray:
    """Validate a ``(N, 4)`` scan read from ``path``.

    Args:
        nonfinite: ``"raise"`` (default) or ``"drop"`` rows with NaN/inf (a warning counts them).
        allow_empty: accept a scan with no points.

    Returns the (possibly filtered) scan; ``keep`` mask is not returned since labels of
    dropped rows are filtered by :func:`finite_rows` callers.
    """
    if points.ndim != 2 or points.shape[1] != 4:
        raise DataError(path, f"expected an (N, 4) scan, got shape {points.shape}")
    finite = np.isfinite(points).all(axis=1)
    bad = int((~finite).sum())
    check_choice("dataset.nonfinite", nonfinite, NONFINITE)
    if bad:
        if nonfinite == "drop":
            warnings.warn(f"{path}: dropped {bad} rows with NaN/inf values", stacklevel=3)
            points = points[finite]
        else:
            rows = np.flatnonzero(~finite)[:5].tolist()
            raise DataError(
                path,
                f"{bad} rows contain NaN/inf (first rows {rows}); "
                "set dataset.nonfinite=drop to drop them",
            )
    if len(points) == 0 and not allow_empty:
        raise DataError(path, "scan is empty (0 points)")
    return points


def finite_rows(points: np.ndarray) -> np.ndarray:
    """Mask of rows without NaN/inf."""
    return np.isfinite(points).all(axis=1)


def check_count(path: str | Path, what: str, got: int, expected: int, expected_what: str) -> None:
    """Raise when two counts that must agree (scans vs poses vs times) differ."""
    if got != expected:
        raise DataError(path, f"{what} has {got} entries but there are {expected} {expected_what}")


def unpadded_names(paths: list[Path]) -> str | None:
    """The problem when scan names sort differently as text and as numbers (not zero-padded:
    ``10.bin`` before ``2.bin`` as text); dlc reads them naturally. None when they agree."""
    names = [p.name for p in paths]
    if names == sorted(names):
        return None
    return (
        f"scan names are not zero-padded ({names[0]} .. {names[-1]}); they are read in natural"
        " order (2.bin before 10.bin), which text order would break in other tools: rename them"
        " to a fixed width (000000.bin)"
    )
