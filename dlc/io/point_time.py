"""Per-point time fields of LiDAR drivers, read the same way from ROS bags and scan files.

A driver stores each point's time in a field (``t``, ``time``, ``timestamp``, ``offset_time``;
:data:`TIME_FIELDS`), in nanoseconds or seconds, relative to the cloud's stamp or absolute. A
:class:`PointTimeRule` says which, decided once from the first cloud
(:func:`detect_point_time`), and turns a cloud's values into ``Frame.timestamps``: float64
seconds relative to the frame time.

- unit: integer fields count nanoseconds, floating-point fields seconds, unless that puts a
  point over :data:`MAX_POINT_OFFSET_S` from the reference and the other unit does not;
- reference, with a stamp (a ROS message's header): absolute when the field's median lies
  nearer the stamp than zero, else relative to it;
- reference, without one (a ``.pcd`` / ``.ply`` file): relative when the values fit within
  :data:`MAX_POINT_OFFSET_S` of zero, else absolute, counted from the scan's earliest point.

So ``t`` uint32 ns relative (Ouster), ``time`` float32 s relative (Velodyne), ``timestamp``
float64 s absolute (Hesai), ``offset_time`` uint32 ns relative (Livox) and ``timestamp`` float64
ns absolute (livox_ros_driver2) all come out right; a field that fits no rule stops with a
:class:`~dlc.errors.DataError` (``dataset.time_field=none`` ignores it).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dlc.errors import DataError

#: per-point time fields of common drivers, in the order ``time_field=auto`` tries them
TIME_FIELDS = ("t", "time", "timestamp", "offset_time")
#: largest plausible distance (s) of a point's time from its reference (one sweep is ~0.1 s)
MAX_POINT_OFFSET_S = 1.0
UNIT_SECONDS = {"s": 1.0, "ns": 1e-9}


def _finite(values: np.ndarray) -> np.ndarray:
    return values[np.isfinite(values)] if values.dtype.kind == "f" else values


@dataclass(frozen=True)
class PointTimeRule:
    """How a cloud's per-point time field maps to seconds relative to the frame time."""

    field: str
    unit: str  # "s" or "ns"
    absolute: bool

    def offsets(self, values: np.ndarray, stamp_ns: int | None) -> np.ndarray:
        """``float64 (N,)`` seconds relative to the stamp ``stamp_ns`` (ns); ``None`` (a file
        without one): an absolute field counts from the scan's earliest point."""
        values = np.asarray(values).reshape(-1)
        if not self.absolute:
            return values.astype(np.float64) * UNIT_SECONDS[self.unit]
        if stamp_ns is None:
            finite = _finite(values)
            if len(finite) == 0:
                return values.astype(np.float64)
            if values.dtype.kind in "iu":
                return (values.astype(np.int64) - int(finite.min())) * UNIT_SECONDS[self.unit]
            return (values.astype(np.float64) - float(finite.min())) * UNIT_SECONDS[self.unit]
        if self.unit == "s":  # whole seconds first: keeps float64 precision at epoch times
            sec, nsec = divmod(stamp_ns, 10**9)
            return (values.astype(np.float64) - sec) - nsec * 1e-9
        if values.dtype.kind in "iu":
            return (values.astype(np.int64) - stamp_ns) * 1e-9
        return (values.astype(np.float64) - float(stamp_ns)) * 1e-9

    def describe(self) -> dict:
        reference = "absolute" if self.absolute else "relative"
        return {"field": self.field, "unit": self.unit, "reference": reference}


def detect_point_time(
    values: np.ndarray, field: str, stamp_ns: int | None, path: str | Path, where: str
) -> PointTimeRule:
    """The :class:`PointTimeRule` of ``values`` (one cloud's time field; ``where`` names the
    cloud in errors), by the module rules; ``stamp_ns`` None for a file without a stamp."""
    values = np.asarray(values).reshape(-1)
    finite = _finite(values)
    natural = "ns" if values.dtype.kind in "iu" else "s"
    if len(finite) == 0:
        return PointTimeRule(field, natural, absolute=False)
    median = float(np.median(finite.astype(np.float64)))
    for unit in (natural, "s" if natural == "ns" else "ns"):
        if stamp_ns is None:
            rules = [PointTimeRule(field, unit, absolute=False), PointTimeRule(field, unit, True)]
        else:
            seconds = median * UNIT_SECONDS[unit]
            rules = [PointTimeRule(field, unit, abs(seconds - stamp_ns * 1e-9) < abs(seconds))]
        for rule in rules:
            if np.abs(rule.offsets(finite, stamp_ns)).max() <= MAX_POINT_OFFSET_S:
                return rule
    reference = "the header stamp" if stamp_ns is not None else "zero or the scan's first point"
    raise DataError(
        path,
        f"{where}: per-point time field {field!r} ({values.dtype}, {finite.min()} .. "
        f"{finite.max()}) is more than {MAX_POINT_OFFSET_S} s from {reference} in seconds"
        " and in nanoseconds, relative or absolute; set dataset.time_field=none to ignore it",
    )
