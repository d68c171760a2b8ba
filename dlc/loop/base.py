"""One interface for every loop-closure detector (``loop=`` group).

A detector keeps a database of keyframes. The SLAM loop and the evaluation call, per new
keyframe, ``query(kf)`` (candidates among the searchable database entries) and then
``add(kf)``.

Searchable: a database keyframe is a candidate for a query only when it is at least
``min_time_gap_s`` seconds older (:attr:`~dlc.keyframes.Keyframe.time`) and at least
``min_travelled_m`` metres back along the trajectory (:func:`travelled_m`: the sum of the
translations between consecutive keyframe poses, world_T_lidar at insertion; the query's is
the last added keyframe's plus the step from there to the query pose). Both grow along the
database, so the searchable entries are always a prefix of it (:meth:`LoopDetector.
n_searchable`). The defaults equal the evaluation's ground truth
(:mod:`dlc.eval.loop_ground_truth`: a loop is older by more than 30 s and more than 8 m of
travel): the travel keeps a vehicle that stood still for longer than the time gap from
matching the keyframe it left from.

Keyframes are :class:`dlc.keyframes.Keyframe` objects; a detector reads ``id``, ``time``,
``pose`` (world_T_lidar, for the distance travelled and the trailing context) and the cloud
(:meth:`~dlc.keyframes.Keyframe.cloud`: the local map, else the scan, ``(N, 4)`` in the
keyframe's LiDAR frame).

Described cloud: with ``context_m`` > 0 (default 0; ``auto``: 40 m for a narrow horizontal
field of view, none for sensors that see all around; :mod:`dlc.loop.context`), a keyframe is
described by its cloud merged with the keyframes of the last ``context_m`` metres of travel.
The keyframes of a recording's first ``context_m`` metres have less of it; with ``start_alone``
(off by default: measured, not kept, docs/loop-closing.md) they are also described alone, and
every query is also matched alone against them (:meth:`LoopDetector.query`).

Search within: the SLAM loop may pass ``within``, the keyframes its drift gate can still
accept; a detector that :attr:`~LoopDetector.searches_within` (LC-Net) ranks only those.

Heading consistency: a candidate's yaw (in the query frame) must agree with the heading change
between the query's and the candidate's poses to within ``heading_tolerance_deg``; the others
are dropped before the best ones are taken (LC-Net's default :data:`HEADING_TOLERANCE_DEG`;
the baselines' None: no check). Odometry drifts in heading far less than a look-alike place
can be turned: on the Livox Avia validation sequences 39 + 58, 24 of LC-Net's 42 wrong top-1
answers to revisits came with a yaw 51-90 deg (a cross street) or 180 deg off the poses', and
nearly all right ones within a degree (:func:`heading_disagreement_deg`).

Refinement: with ``refine`` on (LC-Net's default; :mod:`dlc.loop.refine`), each returned
candidate is replaced by the searchable keyframe nearest to where registering the query's
described cloud to the candidate's puts the query (database poses, world_T_lidar), its score
weighted down when the alignment is not distinctive (it still holds with the query moved along
its least constrained direction); candidates are then sorted by that score.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from bisect import bisect_right
from collections.abc import Collection, Mapping
from typing import Any, NamedTuple

import numpy as np

from dlc.errors import ConfigError, DataError
from dlc.keyframes import Keyframe
from dlc.loop.context import TrailingContext, resolve_context_m
from dlc.loop.overlap import relative_yaw, wrap_angle
from dlc.loop.refine import CandidateRefiner, make_refiner

#: default candidate exclusion: seconds between a candidate and the query (and the ground
#: truth's ``min_time_gap``)
MIN_TIME_GAP_S = 30.0
#: default candidate exclusion: metres travelled between a candidate and the query (twice the
#: 4 m loop radius; the ground truth's ``min_travelled_m``)
MIN_TRAVELLED_M = 8.0
#: default heading consistency (degrees): half way between the right answers (a few degrees
#: off: detector yaw error plus the poses' heading drift between the two keyframes) and a cross
#: street (90 deg). Chosen on the validation sequences (HDL-64 19, VLP-16 35, Ouster 38, Livox
#: Avia 39 + 58), where 20, 45 and 90 deg were compared: see the README's loop-closure section.
HEADING_TOLERANCE_DEG = 45.0


def step_m(from_pose: np.ndarray, to_pose: np.ndarray) -> float:
    """Translation (metres) between two world_T_lidar poses."""
    return float(np.linalg.norm(np.asarray(to_pose)[:3, 3] - np.asarray(from_pose)[:3, 3]))


def travelled_m(poses: np.ndarray) -> np.ndarray:
    """``float64 (N,)`` distance travelled (metres) from the first of ``poses`` ``(N, 4, 4)``
    (world_T_lidar) to each, summed step by step as the detectors do."""
    out = np.zeros(len(poses))
    for i in range(1, len(poses)):
        out[i] = out[i - 1] + step_m(poses[i - 1], poses[i])
    return out


def heading_disagreement_deg(yaw: float, query_pose: np.ndarray, cand_pose: np.ndarray) -> float:
    """Degrees (0-180) between a detector's ``yaw`` (radians, the candidate's heading in the
    query frame) and the one the poses give (world_T_lidar,
    :func:`dlc.loop.overlap.relative_yaw`)."""
    error = wrap_angle(float(yaw) - relative_yaw(np.asarray(query_pose), np.asarray(cand_pose)))
    return float(np.degrees(abs(error)))


def _heading_tolerance(value: Any) -> float | None:
    """``loop.heading_tolerance_deg`` checked: degrees in (0, 180], or None."""
    if value is None:
        return None
    try:
        degrees = float(value)
    except (TypeError, ValueError):
        degrees = float("nan")
    if isinstance(value, bool) or not 0 < degrees <= 180:
        raise ConfigError(
            f"loop.heading_tolerance_deg must be in (0, 180] degrees or null (no heading "
            f"check), got {value!r}"
        )
    return degrees


class LoopCandidate(NamedTuple):
    """A detector's answer: database keyframe id, score (higher = more likely a loop) and the
    candidate's yaw in the query frame (radians; ``query_T_cand ~ rotz(yaw)``, the initial
    guess for scan-to-map ICP)."""

    candidate_id: int
    score: float
    yaw: float


class LoopDetector(ABC):
    """Base class: database bookkeeping, the candidate exclusion and the too-few-points guard.

    Args:
        min_time_gap_s: a candidate is at least this many seconds older than the query.
        min_travelled_m: and at least this many metres back along the trajectory.
        min_points: keyframes with fewer returns get no descriptor (never candidates, queries
            return ``[]``).
        top_k: how many candidates ``query`` returns at most.
        sensor: the recording's sensor config (``configs/sensor``). Every detector takes it:
            the ``loop=`` configs are factories (``_partial_``) called with ``sensor=``;
            detectors that do not project with it ignore it.
        context_m: metres of trailing context in a keyframe's description (0: the keyframe
            alone), or ``auto`` (:func:`dlc.loop.context.resolve_context_m`: by the sensor's
            horizontal field of view, else by the first keyframe's azimuth coverage).
        refine: candidate refinement (:mod:`dlc.loop.refine`): ``auto`` (on when keyframes are
            described with trailing context), true, false, or a mapping of
            :class:`~dlc.loop.refine.CandidateRefiner` fields (on).
        heading_tolerance_deg: candidates whose yaw disagrees with the poses' heading change
            by more than this (degrees, 0-180) are dropped; None: no heading check. The
            poses' heading drift between a loop's two keyframes must stay below it. LC-Net's
            default is :data:`HEADING_TOLERANCE_DEG`; the baselines run as published (None).
        start_alone: with trailing context, keyframes of the first ``context_m`` metres of
            travel (less context than the rest: a return to the start of a recording finds
            its trailing keyframes nowhere in theirs) are also described alone, and each
            query described alone is matched against them (:meth:`query`). Implementations
            that support it define :meth:`_add_start` and :meth:`_query_start`.
    """

    name = "base"
    #: whether :meth:`query` ranks only the ``within`` keyframes it is given (the subclass's
    #: ``_query`` and ``_query_start`` take ``within``: database positions)
    searches_within = False

    def __init__(
        self,
        min_time_gap_s: float = MIN_TIME_GAP_S,
        min_travelled_m: float = MIN_TRAVELLED_M,
        min_points: int = 100,
        top_k: int = 1,
        sensor: Mapping[str, Any] | None = None,
        context_m: float | str = 0.0,
        refine: bool | str | Mapping[str, Any] | None = False,
        heading_tolerance_deg: float | None = None,
        start_alone: bool = False,
    ):
        if isinstance(refine, str) and refine != "auto":
            raise ConfigError(f"loop.refine must be auto, true, false or a mapping, got {refine!r}")
        self.heading_tolerance_deg = _heading_tolerance(heading_tolerance_deg)
        self.refine_setting = refine
        self._refiner: CandidateRefiner | None = None
        self._start_refiner: CandidateRefiner | None = None  # start_alone: clouds alone
        self._refine_decided = False
        self.sensor = sensor
        self.context_setting = context_m
        self.context_m = resolve_context_m(context_m, sensor)  # None: on the first cloud
        self._context: TrailingContext | None = None
        self._described: tuple[Keyframe, np.ndarray] | None = None  # the last, with context
        self.min_time_gap_s = float(min_time_gap_s)
        self.min_travelled_m = float(min_travelled_m)
        self.min_points = int(min_points)
        self.top_k = int(top_k)
        self.ids: list[int] = []  # database order (insertion)
        self._times: list[float] = []  # per entry: Keyframe.time (s), non-decreasing
        self._travelled: list[float] = []  # per entry: metres travelled since the first entry
        self._last_pose: np.ndarray | None = None  # world_T_lidar of the last entry
        self._poses: list[np.ndarray] = []  # per entry: world_T_lidar at insertion
        self._position_of: dict[int, int] = {}  # keyframe id -> database position
        self._skipped: set[int] = set()
        #: ``start_alone``: the first database entries (a prefix) also described alone
        self._start_open = bool(start_alone)
        self._n_start = 0

    def __len__(self) -> int:
        return len(self.ids)

    def _usable(self, pts: np.ndarray) -> bool:
        return len(pts) >= self.min_points

    def travelled_to(self, pose: np.ndarray) -> float:
        """Metres travelled from the first database entry to ``pose`` (world_T_lidar) via the
        last entry."""
        if self._last_pose is None:
            return 0.0
        return self._travelled[-1] + step_m(self._last_pose, pose)

    def n_searchable(self, keyframe: Keyframe) -> int:
        """How many database entries (a prefix) may be candidates for ``keyframe``: at least
        ``min_time_gap_s`` older and ``min_travelled_m`` back along the trajectory."""
        by_time = bisect_right(self._times, float(keyframe.time) - self.min_time_gap_s)
        by_path = bisect_right(
            self._travelled, self.travelled_to(keyframe.pose) - self.min_travelled_m
        )
        return min(by_time, by_path)

    def _record(self, keyframe: Keyframe) -> None:
        """Append ``keyframe`` to the database order with its time and distance travelled."""
        time = float(keyframe.time)
        if self._times and time < self._times[-1]:
            raise DataError(
                f"<keyframe {keyframe.id}>",
                f"time {time} s is before the previous keyframe's {self._times[-1]} s: "
                "keyframes must reach the loop detector in time order",
            )
        self._travelled.append(self.travelled_to(keyframe.pose))
        self._times.append(time)
        self._last_pose = np.asarray(keyframe.pose, dtype=np.float64)
        self._poses.append(self._last_pose)
        self._position_of[int(keyframe.id)] = len(self.ids)
        self.ids.append(int(keyframe.id))

    def described_cloud(self, keyframe: Keyframe) -> np.ndarray:
        """``float32 (N, 4)`` the cloud a detector describes ``keyframe`` by (LiDAR frame): its
        own, merged with the trailing context when ``context_m`` > 0."""
        if self._described is not None and self._described[0] is keyframe:
            return self._described[1]  # query(kf) then add(kf): merged once
        pts = keyframe.cloud()
        if self.context_m is None:
            self.context_m = self._decide_context(pts)
        if self.context_m > 0:
            if self._context is None:
                self._context = TrailingContext(self.context_m)
            pts = self._context.describe(pts, keyframe.pose, self.travelled_to(keyframe.pose))
            self._described = (keyframe, pts)
        return pts

    def refiner(self) -> CandidateRefiner | None:
        """The candidate refiner, decided with the context (``refine=auto``: on when
        keyframes are described with trailing context); None before that or when off."""
        if not self._refine_decided and self.context_m is not None:
            setting = self.refine_setting
            if setting == "auto":
                setting = self.context_m > 0
            self._refiner = make_refiner(setting)
            self._start_refiner = make_refiner(setting) if self._start_open else None
            self._refine_decided = True
            earlier = ((self._refiner, len(self.ids)), (self._start_refiner, self._n_start))
            for refiner, n in earlier:
                for _ in range(n if refiner is not None else 0):
                    refiner.add(None)  # entries added before: keyframes without a description
        return self._refiner

    def add(self, keyframe: Keyframe) -> None:
        """Insert a keyframe into the database."""
        own = keyframe.cloud()
        if not self._usable(own):
            self._skipped.add(int(keyframe.id))
            self._add_empty(int(keyframe.id))
            described = None
        else:
            described = self.described_cloud(keyframe)
            self._add(int(keyframe.id), described)
        if self.refiner() is not None:
            self._refiner.add(described)
        if self._context is not None:
            self._context.push(own, keyframe.pose, self.travelled_to(keyframe.pose))
        if self._starts_alone(keyframe):
            alone = own if self._usable(own) else None
            self._add_start(int(keyframe.id), alone)
            if self._start_refiner is not None:
                self._start_refiner.add(alone)
            self._n_start += 1
        self._described = None
        self._record(keyframe)

    def _starts_alone(self, keyframe: Keyframe) -> bool:
        """Whether ``keyframe`` (being added) is described alone too: ``start_alone`` is on and
        it lies within the first ``context_m`` metres of travel, so with less trailing context
        than the keyframes after it (entries while the context is undecided count too)."""
        if not self._start_open:
            return False
        if self.context_m is not None and not (
            self.context_m > 0 and self.travelled_to(keyframe.pose) < self.context_m
        ):
            self._start_open = False  # travel only grows: no later keyframe is a start one
        return self._start_open

    def query(
        self, keyframe: Keyframe, k: int | None = None, within: Collection[int] | None = None
    ) -> list[LoopCandidate]:
        """Best candidates for ``keyframe`` (not added), best first; ``[]`` when no database
        entry is searchable or the keyframe has too few points of its own. With ``start_alone``
        the best ``k`` of the keyframe described alone against the start of the recording
        come with the best ``k`` of its described cloud against every searchable entry.

        ``within``: keyframe ids the caller can still accept (the SLAM loop's drift gate);
        a detector that :attr:`searches_within` ranks only those, the others ignore it."""
        k = self.top_k if k is None else int(k)
        n_searchable = self.n_searchable(keyframe)
        own = keyframe.cloud()
        if n_searchable == 0 or not self._usable(own):
            return []
        extra = {}
        if within is not None and self.searches_within:
            positions = [self._position_of[i] for i in within if i in self._position_of]
            extra["within"] = np.array(sorted(p for p in positions if p < n_searchable), int)
            if len(extra["within"]) == 0:
                return []
        described = self.described_cloud(keyframe)
        found = self._query(int(keyframe.id), described, k, n_searchable, **extra)
        paths = [(described, found, self.refiner(), n_searchable)]
        n_start = min(self._n_start, n_searchable)
        if n_start and self.context_m:
            found = self._query_start(int(keyframe.id), own, k, n_start, **extra)
            paths.append((own, found, self._start_refiner, n_start))
        best: dict[int, LoopCandidate] = {}
        for cloud, found, refiner, n in paths:
            for c in self._best(keyframe.pose, cloud, found, k, refiner, n):
                earlier = best.get(c.candidate_id)  # two answers for one keyframe
                if earlier is None or c.score > earlier.score:
                    best[c.candidate_id] = c
        return sorted(best.values(), key=lambda c: -c.score)

    def _best(self, query_pose: np.ndarray, cloud: np.ndarray, found: list[LoopCandidate],
              k: int, refiner: CandidateRefiner | None, n: int) -> list[LoopCandidate]:  # fmt: skip
        """The best ``k`` heading-consistent of ``found``, refined with the query's ``cloud``
        by ``refiner`` (None: as found) among the first ``n`` database entries."""
        out = sorted(self._heading_consistent(query_pose, found), key=lambda c: -c.score)[:k]
        if refiner is None or not out:
            return out
        poses = np.stack(self._poses[:n])
        refined = []
        for c in out:
            r = refiner.refine(cloud, self._position_of[c.candidate_id], c.yaw, poses)
            refined.append(LoopCandidate(self.ids[r.index], c.score * r.weight, r.yaw))
        return refined

    def _heading_consistent(
        self, query_pose: np.ndarray, candidates: list[LoopCandidate]
    ) -> list[LoopCandidate]:
        """The ``candidates`` whose yaw agrees with the poses (``heading_tolerance_deg``)."""
        if self.heading_tolerance_deg is None:
            return list(candidates)
        return [
            c for c in candidates
            if heading_disagreement_deg(
                c.yaw, query_pose, self._poses[self._position_of[c.candidate_id]]
            ) <= self.heading_tolerance_deg
        ]  # fmt: skip

    # --- implementations -------------------------------------------------------------
    def _decide_context(self, points: np.ndarray) -> float:
        """Metres of context when the constructor could not tell (``auto`` without the
        sensor's ``fov_h_deg``), from the first keyframe's ``points``."""
        return float(resolve_context_m(self.context_setting, self.sensor, points))

    @abstractmethod
    def _add(self, kf_id: int, points: np.ndarray) -> None: ...

    def _add_empty(self, kf_id: int) -> None:
        """Called for a keyframe without a descriptor; keep database positions aligned."""
        raise NotImplementedError

    def _add_start(self, kf_id: int, points: np.ndarray | None) -> None:
        """``start_alone``: describe a start keyframe alone (``points`` None: too few points)."""
        raise ConfigError(f"loop={self.name} does not support start_alone")

    def _query_start(
        self, kf_id: int, points: np.ndarray, k: int, n_start: int
    ) -> list[LoopCandidate]:
        """``start_alone``: up to ``k`` candidates among the first ``n_start`` entries for the
        query described alone (``points``)."""
        raise ConfigError(f"loop={self.name} does not support start_alone")

    @abstractmethod
    def _query(
        self, kf_id: int, points: np.ndarray, k: int, n_searchable: int
    ) -> list[LoopCandidate]:
        """Up to ``k`` candidates among the first ``n_searchable`` (> 0) database entries."""


class NoLoopDetector(LoopDetector):
    """``loop=none``: never proposes a candidate."""

    name = "none"

    def _add(self, kf_id: int, points: np.ndarray) -> None:
        pass

    def _add_empty(self, kf_id: int) -> None:
        pass

    def _query(
        self, kf_id: int, points: np.ndarray, k: int, n_searchable: int
    ) -> list[LoopCandidate]:
        return []
