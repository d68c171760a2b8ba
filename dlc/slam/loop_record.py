"""What one verified loop candidate is: the fields of a ``loops.csv`` row and the record the
loop closer keeps (with the measured relative pose)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlc.slam.backend import LoopConstraint


@dataclass(frozen=True)
class LoopPair:
    """A (query, candidate) keyframe pair as verification judged it: keyframe ids and frame
    indices, the detector's score and yaw (degrees), whether the loop was accepted, and the
    registration's fitness / structure fitness / RMSE (metres) / distinctiveness (NaN when
    rejected before registration)."""

    query: int
    candidate: int
    query_frame: int
    candidate_frame: int
    score: float
    yaw_deg: float
    accepted: bool
    fitness: float
    structure_fitness: float
    rmse_m: float
    distinctiveness: float


@dataclass(frozen=True)
class LoopRecord(LoopPair):
    """One verified loop candidate as the loop closer keeps it (a row of ``loops.csv``, written
    by :mod:`dlc.slam.outputs`): why it was judged so, the measured query_T_candidate
    ``(4, 4)`` (None without registration) and the ground-truth distance of the two keyframes
    (metres; None without ground truth)."""

    reason: str = ""
    query_T_candidate: np.ndarray | None = None
    gt_distance_m: float | None = None

    def constraint(self) -> LoopConstraint:
        """The back-end factor of an accepted loop."""
        return LoopConstraint(self.query, self.candidate, self.query_T_candidate)
