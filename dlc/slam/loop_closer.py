"""Loop closing per keyframe: detector -> drift gate -> verification -> loop constraints.

For keyframe ``k`` the :class:`LoopCloser` asks the detector for candidates (keyframes at least
``min_time_gap_s`` older and ``min_travelled_m`` back along the trajectory); each candidate
with a score of at least ``min_score`` that passes the drift gate is verified by registering
``k``'s local map against the candidate's local map plus ``candidate_neighbors`` keyframes on
either side (in the candidate frame, chained with odometry), seeded with the detector's yaw.
Every verified candidate becomes a :class:`LoopRecord` (a row of ``loops.csv``); accepted ones
give a :class:`~dlc.slam.backend.LoopConstraint` for the back end.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from dlc.geometry.se3 import inverse, make_pose, rotz
from dlc.io.frame import Sequence
from dlc.keyframes import Keyframe
from dlc.loop.base import LoopCandidate, LoopDetector
from dlc.loop.range_image import sequence_sensor
from dlc.slam.keyframe_history import KeyframeHistory
from dlc.slam.loop_record import LoopRecord
from dlc.slam.verification import LoopVerifier, VerificationResult

#: current world_T_lidar estimate of a keyframe id (the back end's)
PoseEstimate = Callable[[int], np.ndarray]


#: two passing registrations of one candidate ending farther apart than this (metres) leave
#: the loop ambiguous: rejected. A true loop's two starts converge (within the voxel size)
AMBIGUOUS_M = 1.0


def register_candidate(
    verifier: LoopVerifier,
    query_cloud: np.ndarray,
    cand: LoopCandidate,
    history: KeyframeHistory,
    neighbors: int,
    odometry_guess: np.ndarray | None = None,
    join_nearest: bool = True,
) -> tuple[VerificationResult, int, np.ndarray]:
    """Register a query keyframe's cloud to candidate ``cand``'s neighbourhood map (its local
    map and ``neighbors`` keyframes' on either side, in its frame, chained with odometry),
    seeded with the detector's yaw and, when given, with ``odometry_guess``
    (candidate_T_query); the better registration stands (accepted first, then fitness).

    Both registrations passing but ending more than :data:`AMBIGUOUS_M` apart is no loop:
    the place aligns equally well at two positions (a street of flat facades, a corridor).

    Returns ``(result, joined, query_T_joined)``: the loop joins the query to ``joined``, with
    ``join_nearest`` the neighbourhood keyframe that holds most of the query's inliers (beyond
    the verifier's cap: the nearest), else the candidate."""
    cand_map, owners = history.neighbourhood_map(cand.candidate_id, neighbors, owners=True)
    near = history.neighbourhood(cand.candidate_id, neighbors)
    anchors = np.array([T[:3, 3] for T in near.values()])
    if not join_nearest:
        anchors, owners = anchors[:1], np.zeros_like(owners)
    # LoopCandidate.yaw: query_T_candidate ~ rotz(yaw), so candidate_T_query ~ rotz(-yaw).
    guesses = [make_pose(rotz(-cand.yaw), np.zeros(3))]
    if odometry_guess is not None:
        guesses.append(np.asarray(odometry_guess, dtype=np.float64))
    target = verifier.prepare(cand_map)  # once for every start
    results = [
        verifier.verify(query_cloud, target, initial_guess=g, anchors=anchors, owners=owners)
        for g in guesses
    ]  # fmt: skip
    result = max(results, key=lambda r: (bool(r.accepted), r.fitness))
    ends = [r.candidate_T_query[:3, 3] for r in results if r.accepted]
    spread = max((float(np.linalg.norm(a - b)) for a in ends for b in ends), default=0.0)
    if spread > AMBIGUOUS_M:  # two starts, two good alignments: a street that repeats
        result = replace(result, accepted=False, reason=(
            f"ambiguous: registrations from the detector's yaw and from the estimate both "
            f"fit, {spread:.1f} m apart"))  # fmt: skip
    joined, cand_T_joined = list(near.items())[result.anchor]
    # query_T_joined = query_T_cand @ cand_T_joined
    return result, joined, inverse(result.candidate_T_query) @ cand_T_joined


class LoopCloser:
    """Loop detection, drift gate and verification of one keyframe at a time.

    Args:
        detector: a factory of the :class:`dlc.loop.base.LoopDetector` (``loop=`` group, a
            ``_partial_`` node), called once per run with ``sensor=`` (the sequence's sensor
            config; LC-Net projects range images with it).
        verifier: scan-to-map verification (``verification=`` group); per run, the sensor's
            ``verification`` thresholds (``configs/sensor/*.yaml``, chosen on its validation
            sequences) replace the group's (:meth:`LoopVerifier.for_sensor`).
        sensor: the ``sensor=`` config.
        sensor_from_meta: prefer the sensor recorded in a simulator sequence's ``meta.yaml``.
        min_score: candidates below this detector score are not verified (None: verify all
            the detector returns; verification is the gate).
        candidate_neighbors: keyframes on each side of the candidate merged into its map.
        drift_floor_m, drift_ratio: candidates whose current estimated distance from the query
            exceeds ``drift_floor_m + drift_ratio x`` (path length between them) are rejected
            before registration: odometry cannot have drifted that far, so the place only
            looks alike (long straight streets, corridors). ``drift_ratio=None`` disables it.
        search_within_gate: a detector that can (LC-Net) ranks only the keyframes that pass
            the drift gate, so its best answer is one the gate lets through: on a real
            narrow-field recording every top answer to its revisits was a look-alike place
            10-16 m away that the gate then refused. The baselines rank as published.
        odometry_guess: verification also starts from the current estimate of the two
            poses (candidate_T_query), not only from the detector's yaw: a detector's yaw on
            a sparse cloud can be far off while the odometry, inside the drift gate, is not.
        join_nearest: the loop joins the keyframe of the candidate's neighbourhood map that
            holds most of the query's inliers, or where that one lies beyond
            ``max_translation_m`` the one the query registers nearest to; the cap is measured
            to it (false: always the candidate). A detector answer one keyframe along the path
            from the place is still the place; the keyframe the query overlaps is the one the
            registration measured (its neighbours are placed by odometry alone, wrong at a
            run's first keyframes before the motion is known).
    """

    def __init__(
        self,
        detector: Callable[..., LoopDetector],
        verifier: LoopVerifier,
        sensor: Mapping[str, Any] | None = None,
        sensor_from_meta: bool = True,
        min_score: float | None = None,
        candidate_neighbors: int = 2,
        drift_floor_m: float = 5.0,
        drift_ratio: float | None = 0.1,
        search_within_gate: bool = True,
        odometry_guess: bool = True,
        join_nearest: bool = True,
    ):
        self.factory = detector
        self.detector: LoopDetector | None = None
        self.base_verifier = verifier
        self.verifier = verifier
        self.sensor = OmegaConf.to_container(sensor, resolve=True) if isinstance(
            sensor, DictConfig) else sensor  # fmt: skip
        self.sensor_from_meta = bool(sensor_from_meta)
        self.min_score = min_score
        self.candidate_neighbors = int(candidate_neighbors)
        self.drift_floor_m = float(drift_floor_m)
        self.drift_ratio = None if drift_ratio is None else float(drift_ratio)
        self.search_within_gate = bool(search_within_gate) and self.drift_ratio is not None
        self.odometry_guess = bool(odometry_guess)
        self.join_nearest = bool(join_nearest)
        self.gt_poses: np.ndarray | None = None  # evaluation only: LoopRecord.gt_distance_m

    def start(self, sequence: Sequence | None) -> None:
        """Build the detector for ``sequence``'s sensor; keep its ground truth (loops.csv)."""
        sensor = self.sensor
        if self.sensor_from_meta and sensor is not None and sequence is not None:
            sensor = sequence_sensor(sequence, sensor)
        self.detector = self.factory(sensor=sensor)
        self.verifier = self.base_verifier.for_sensor(sensor)
        self.gt_poses = None if sequence is None else sequence.poses

    def detect(self, kf: Keyframe, history: KeyframeHistory | None = None,
               estimate: PoseEstimate | None = None) -> list[LoopCandidate]:  # fmt: skip
        """The detector's candidates for ``kf`` (not yet in its database). With ``history``
        and ``estimate`` (``kf`` already in both) and ``search_within_gate``, a detector that
        can (:attr:`~dlc.loop.base.LoopDetector.searches_within`) ranks only the keyframes
        the drift gate lets through."""
        within = None
        if self.search_within_gate and history is not None and estimate is not None:
            within = self.within_gate(kf.id, history, estimate)
        return self.detector.query(kf, within=within)

    def within_gate(self, query: int, history: KeyframeHistory,
                    estimate: PoseEstimate) -> list[int]:  # fmt: skip
        """The keyframes of ``history`` (but ``query``) that pass :meth:`drift_gate`."""
        ids = [c for c in history.keyframes if c != query]
        if not ids:
            return []
        here = estimate(query)[:3, 3]
        where = np.array([estimate(c)[:3, 3] for c in ids])
        path = history.path_m[query] - np.array([history.path_m[c] for c in ids])
        near = np.linalg.norm(where - here, axis=1) <= self._drift_allowed_m(path)
        return [c for c, ok in zip(ids, near, strict=True) if ok]

    def add(self, kf: Keyframe) -> None:
        """Insert ``kf`` into the detector database (after :meth:`detect`)."""
        self.detector.add(kf)

    def verify(self, kf: Keyframe, candidates: list[LoopCandidate], history: KeyframeHistory,
               estimate: PoseEstimate) -> list[LoopRecord]:  # fmt: skip
        """Gate and verify ``candidates`` of ``kf`` against the keyframes in ``history``."""
        records = []
        for cand in candidates:
            if self.min_score is not None and cand.score < self.min_score:
                continue
            if cand.candidate_id not in history:
                continue
            gate = self.drift_gate(kf.id, cand.candidate_id, history, estimate)
            if gate is None:
                records.append(self._register(kf, cand, history, estimate))
            else:
                nan = float("nan")
                rejected = dict(fitness=nan, structure_fitness=nan, rmse_m=nan,
                                distinctiveness=nan, reason=gate)  # fmt: skip
                records.append(self._record(kf, cand, history, accepted=False, **rejected))
        return records

    def drift_gate(self, query: int, candidate: int, history: KeyframeHistory,
                   estimate: PoseEstimate) -> str | None:  # fmt: skip
        """Why the pair cannot be a loop given the current estimate, or None when it can."""
        if self.drift_ratio is None:
            return None
        distance = float(np.linalg.norm(estimate(query)[:3, 3] - estimate(candidate)[:3, 3]))
        allowed = float(self._drift_allowed_m(history.path_m[query] - history.path_m[candidate]))
        if distance <= allowed:
            return None
        return f"estimated {distance:.1f} m apart, drift gate {allowed:.1f} m"

    def _drift_allowed_m(self, path_m):
        """How far apart (metres, current estimate) the drift gate lets two keyframes be,
        ``path_m`` (metres, a number or an array) of odometry between them."""
        return self.drift_floor_m + self.drift_ratio * path_m

    def _register(self, kf: Keyframe, cand: LoopCandidate, history: KeyframeHistory,
                  estimate: PoseEstimate):  # fmt: skip
        """Register ``kf`` to the candidate (:func:`register_candidate`), from the current
        estimate too with ``odometry_guess``."""
        guess = None
        if self.odometry_guess:
            guess = inverse(estimate(cand.candidate_id)) @ estimate(kf.id)
        result, joined, query_T_joined = register_candidate(
            self.verifier, kf.cloud(), cand, history, self.candidate_neighbors, guess,
            self.join_nearest,
        )  # fmt: skip
        return self._record(
            kf, cand._replace(candidate_id=joined), history, accepted=bool(result.accepted),
            fitness=float(result.fitness), structure_fitness=float(result.structure_fitness),
            rmse_m=float(result.rmse_m), distinctiveness=float(result.distinctiveness),
            reason=result.reason, query_T_candidate=query_T_joined,
        )  # fmt: skip

    def _record(self, kf: Keyframe, cand: LoopCandidate, history: KeyframeHistory, **result):
        candidate = history.keyframes[cand.candidate_id]
        gt = None
        if self.gt_poses is not None:
            gt_xyz = self.gt_poses[:, :3, 3]
            gt = float(np.linalg.norm(gt_xyz[kf.frame_index] - gt_xyz[candidate.frame_index]))
        return LoopRecord(
            query=kf.id, candidate=candidate.id, query_frame=kf.frame_index,
            candidate_frame=candidate.frame_index, score=float(cand.score),
            yaw_deg=float(np.degrees(cand.yaw)), gt_distance_m=gt, **result,
        )  # fmt: skip
