"""Scans that read fine but cannot be right: all-zero scans and exact repeats of the scan
before (a stalled driver, a broken export, copied files). A run counts them (``metrics.json``:
``zero_frames``, ``repeated_frames`` and their indices) and warns once per kind at the end."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

#: frame indices shown in a warning
SHOWN = 5


@dataclass
class ScanChecks:
    """Counts suspicious scans of one run, frame by frame (:meth:`check`).

    Attributes:
        zero: frames whose every point is at the sensor origin (x = y = z = 0).
        repeated: frames whose points equal the previous readable frame's, bit for bit.
    """

    zero: list[int] = field(default_factory=list)
    repeated: list[int] = field(default_factory=list)
    _previous: np.ndarray | None = None

    def check(self, index: int, points: np.ndarray) -> None:
        """Look at frame ``index``'s ``(N, 4)`` points as read."""
        if len(points) and not np.any(points[:, :3]):
            self.zero.append(index)
        previous = self._previous
        if (
            previous is not None
            and len(points)
            and previous.shape == points.shape
            and np.array_equal(previous, points)
        ):
            self.repeated.append(index)
        self._previous = points

    def summary(self) -> dict:
        """The ``metrics.json`` entries."""
        return {
            "zero_frames": len(self.zero),
            "zero_frame_indices": self.zero,
            "repeated_frames": len(self.repeated),
            "repeated_frame_indices": self.repeated,
        }

    def messages(self) -> list[str]:
        """One line per kind found, with the count and the first frame indices."""
        out = []
        for frames, what in (
            (self.zero, "are all zeros (every point at the sensor origin)"),
            (self.repeated, "repeat the scan before them exactly"),
        ):
            if frames:
                shown = ", ".join(map(str, frames[:SHOWN])) + (
                    ", ..." if len(frames) > SHOWN else ""
                )
                out.append(
                    f"{len(frames)} scan(s) {what}: frames {shown}; their poses cannot be "
                    "trusted (check the recording or its export)"
                )
        return out

    def warn(self) -> None:
        """:meth:`messages` as warnings."""
        for line in self.messages():
            warnings.warn(line, stacklevel=3)
