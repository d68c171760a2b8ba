"""``pipeline=full``: per keyframe, denoise -> loop detection -> verification -> back end.

:class:`KeyframeSlam` is one pipeline :class:`~dlc.slam.pipeline.Stage`. The per-scan path
(odometry, keyframe selection) only hands each new keyframe over; the keyframe work runs on a
background worker thread (``asynchronous=true``, default) so it does not stall registration,
or inline (``asynchronous=false``, deterministic timing per frame). Torch, Open3D, GTSAM and
numpy release the GIL in their heavy parts, so the worker overlaps with KISS-ICP.

For keyframe ``k`` the worker:

1. cleans the local map with the ``denoiser`` (the cleaned map replaces ``k.local_map``);
2. adds an odometry factor ``k-1 -> k`` (sigmas grow with the step length) to the back end;
3. asks the ``detector`` for candidates (outside its exclusion window), and for each with a
   score above ``min_score`` registers ``k``'s local map against the candidate's local map
   plus ``candidate_neighbors`` keyframes on either side (in the candidate frame, chained
   with odometry), seeded with the detector's yaw; accepted loops become robust loop factors;
4. inserts ``k`` into the detector database.

Outputs (streamed): ``loops.csv`` (one row per verified candidate) and
``keyframe_timing.csv`` (ms per keyframe step). At the end the trajectory is replaced: each
frame's pose = its keyframe's optimised pose x the frame's odometry offset from that keyframe;
``map.ply`` holds the voxelised denoised local maps at the optimised poses.
"""

from __future__ import annotations

import csv
import inspect
import queue
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, OmegaConf

from dlc.denoise.base import Denoiser, NoDenoiser
from dlc.errors import ConfigError
from dlc.geometry.se3 import inverse, make_pose, rotation_angle, rotz, transform_points
from dlc.geometry.voxel import voxel_downsample
from dlc.keyframes import Keyframe
from dlc.slam.backend import Backend, ImuSegment, ISAM2Backend, LoopConstraint
from dlc.slam.pipeline import RunState, Stage
from dlc.slam.verification import LoopVerifier

LOOP_COLUMNS = [
    "query",
    "candidate",
    "query_frame",
    "candidate_frame",
    "score",
    "yaw_deg",
    "accepted",
    "fitness",
    "structure_fitness",
    "rmse_m",
    "tx_m",
    "ty_m",
    "tz_m",
    "gt_distance_m",
    "reason",
]
KEYFRAME_STEPS = ["denoise", "detect", "verify", "backend"]


@dataclass
class LoopRecord:
    """One verified loop candidate (a row of ``loops.csv``)."""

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
    reason: str
    query_T_candidate: np.ndarray | None = None
    gt_distance_m: float | None = None


class KeyframeSlam(Stage):
    """Denoiser + loop detector + verification + back end, run per keyframe.

    Components are objects or Hydra nodes (``_target_``), built here; the detector is built at
    the first keyframe with the sequence's sensor (the simulator's ``meta.yaml`` sensor when
    ``sensor_from_meta``, else ``sensor``), which LC-Net needs for its range-image projection.

    Args:
        out_dir: run directory (``loops.csv``, ``keyframe_timing.csv``, ``map.ply``).
        denoiser: a :class:`dlc.denoise.base.Denoiser` (``denoiser=`` group); None = none.
        detector: a :class:`dlc.loop.base.LoopDetector` (``loop=`` group); None = no loops.
        verifier: a :class:`LoopVerifier` (``verification=`` group).
        backend: a :class:`dlc.slam.backend.Backend` (``backend=`` group).
        sensor: the ``sensor=`` config (range-image projection of learned detectors).
        sensor_from_meta: prefer the sensor recorded in a simulator sequence's ``meta.yaml``.
        min_score: candidates below this detector score are not verified (None: verify all
            the detector returns; verification is the gate).
        candidate_neighbors: keyframes on each side of the candidate merged into its map.
        drift_floor_m, drift_ratio: candidates whose current estimated distance from the query
            exceeds ``drift_floor_m + drift_ratio x`` (path length between them) are rejected
            before registration: odometry cannot have drifted that far, so the place only
            looks alike (long straight streets, corridors). ``drift_ratio=null`` disables it.
        odometry_sigma_per_m: ``(rot_rad, trans_m)`` added per metre of the step to the back
            end's ``odometry_sigmas`` (the base sigmas of an odometry factor).
        gps: add a GPS factor per sample of the sequence's ``gps.txt`` (``t x y z``, metres, the
            LiDAR origin in the poses' world frame): the sample is tied to the frame nearest in
            time (within ``gps_max_dt_s``) and moved to that frame's keyframe with the odometry
            offset between them.
        gps_max_dt_s: largest time gap between a GPS sample and its frame (seconds).
        max_backlog: per-keyframe budget of the background worker: when more than this many
            keyframes wait in its queue, the keyframe at hand is not denoised (loop detection,
            verification and the back end still run), so a slow denoiser cannot make the
            worker fall ever further behind a live sensor. None: denoise every keyframe.
        asynchronous: run the keyframe work on a background thread.
        write_map: write ``map.ply`` at the end.
        map_voxel_m: voxel size of ``map.ply``.

    With ``backend.imu`` set, the samples of the sequence's ``imu.txt`` between consecutive
    keyframes become IMU preintegration factors (gravity: ``backend.imu.gravity_direction``, or
    with ``gravity_from_start`` the mean accelerometer reading of the first half second).
    """

    name = "slam"

    def __init__(
        self,
        out_dir: str | Path,
        denoiser: Denoiser | DictConfig | None = None,
        detector: Any = None,
        verifier: LoopVerifier | DictConfig | None = None,
        backend: Backend | DictConfig | None = None,
        sensor: DictConfig | dict | None = None,
        sensor_from_meta: bool = True,
        min_score: float | None = None,
        candidate_neighbors: int = 2,
        drift_floor_m: float = 5.0,
        drift_ratio: float | None = 0.1,
        odometry_sigma_per_m: tuple[float, float] = (0.001, 0.01),
        gps: bool = False,
        gps_max_dt_s: float = 0.05,
        max_backlog: int | None = None,
        asynchronous: bool = True,
        write_map: bool = True,
        map_voxel_m: float = 0.2,
    ):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.denoiser = _build(denoiser) if denoiser is not None else NoDenoiser()
        self.verifier = _build(verifier) if verifier is not None else LoopVerifier()
        self.backend = _build(backend) if backend is not None else ISAM2Backend()
        self._detector_spec = detector
        self.detector = None
        self.sensor = (
            OmegaConf.to_container(sensor, resolve=True)
            if isinstance(sensor, DictConfig)
            else sensor
        )
        self.sensor_from_meta = bool(sensor_from_meta)
        self.min_score = min_score
        self.candidate_neighbors = int(candidate_neighbors)
        self.drift_floor_m = float(drift_floor_m)
        self.drift_ratio = None if drift_ratio is None else float(drift_ratio)
        self.path_m: dict[int, float] = {}  # keyframe id -> odometry path length so far
        self.odometry_sigma_per_m = tuple(odometry_sigma_per_m)
        self.use_gps = bool(gps)
        self.gps_max_dt_s = float(gps_max_dt_s)
        self._gps_next = 0  # first gps.txt row not yet tied to a keyframe
        self._sensor_factors: dict[int, dict] = {}  # keyframe id -> GPS / IMU data (main thread)
        self._last_keyframe: Keyframe | None = None
        self.max_backlog = None if max_backlog is None else int(max_backlog)
        self._queued_at: dict[int, float] = {}  # keyframe id -> perf_counter when handed over
        self.asynchronous = bool(asynchronous)
        self.write_map = bool(write_map)
        self.map_voxel_m = float(map_voxel_m)
        self.keyframes: dict[int, Keyframe] = {}
        self.gt_poses: np.ndarray | None = None  # evaluation only: loops.csv gt_distance_m
        self.odometry_pose: dict[int, np.ndarray] = {}  # keyframe id -> odometry world_T_lidar
        self.loops: list[LoopRecord] = []
        self._loops_file = open(self.out_dir / "loops.csv", "w", newline="")  # noqa: SIM115
        self._loops_csv = csv.DictWriter(self._loops_file, fieldnames=LOOP_COLUMNS)
        self._loops_csv.writeheader()
        self._loops_file.flush()
        self._timing_file = open(self.out_dir / "keyframe_timing.csv", "w")  # noqa: SIM115
        self._timing_file.write(
            ",".join(["keyframe", "frame", *KEYFRAME_STEPS, "total", "denoised", "latency_ms"])
            + "\n"
        )
        self._queue: queue.Queue = queue.Queue()
        self._error: BaseException | None = None
        self._worker: threading.Thread | None = None
        if self.asynchronous:
            self._worker = threading.Thread(target=self._work, name="dlc-keyframes", daemon=True)
            self._worker.start()

    # -- Stage hooks ----------------------------------------------------------------------
    def on_keyframe(self, state: RunState, keyframe: Keyframe) -> None:
        self._raise_worker_error()
        if self._detector_spec is not None:
            self.detector = self._make_detector(state.sequence)
            self._detector_spec = None
            self.gt_poses = state.sequence.poses
        self._sensor_factors[keyframe.id] = self._collect_sensor_factors(state, keyframe)
        self._last_keyframe = keyframe
        self._queued_at[keyframe.id] = time.perf_counter()
        if self.asynchronous:
            self._queue.put(keyframe)
        else:
            self.process(keyframe)

    def finish(self, state: RunState) -> None:
        if self._worker is not None:
            self._queue.put(None)
            self._worker.join()
            self._worker = None
        self._raise_worker_error()
        self.backend.finish()
        self._close_files()
        if not self.keyframes:
            return
        optimised = self.backend.poses()
        corrections = {k: optimised[k] @ inverse(self.odometry_pose[k]) for k in optimised}
        frame_keyframe = self._frame_to_keyframe(len(state.poses))
        state.poses = [
            corrections[frame_keyframe[i]] @ pose if frame_keyframe[i] in corrections else pose
            for i, pose in enumerate(state.poses)
        ]
        for kf in state.keyframes:
            if kf.id in optimised:
                kf.pose = optimised[kf.id]
        state.loops = [
            (r.query, r.candidate, r.query_T_candidate) for r in self.loops if r.accepted
        ]
        if self.write_map:
            self._write_map(optimised)

    def _collect_sensor_factors(self, state: RunState, kf: Keyframe) -> dict:
        """GPS measurements and the IMU segment of a new keyframe (main thread: it reads the
        odometry poses of the frames since the previous keyframe)."""
        seq, out = state.sequence, {}
        if self.use_gps:
            if seq.gps is None:
                raise ConfigError(f"pipeline gps=true, but {seq.path} has no gps.txt")
            out["gps"] = []
            while self._gps_next < len(seq.gps):
                t, *xyz = seq.gps[self._gps_next]
                j = int(np.argmin(np.abs(seq.times - t)))
                if j > kf.frame_index:
                    break  # belongs to a later keyframe
                self._gps_next += 1
                if abs(seq.times[j] - t) <= self.gps_max_dt_s and state.poses[j] is not None:
                    offset = (inverse(kf.pose) @ state.poses[j])[:3, 3]
                    out["gps"].append((np.array(xyz), offset))
        if self.backend.imu is not None:
            if seq.imu is None or not len(seq.imu):
                raise ConfigError(f"backend.imu is set, but {seq.path} has no imu.txt")
            prev = self._last_keyframe
            if prev is None:
                if self.backend.imu.gravity_from_start:
                    start = seq.imu[seq.imu[:, 0] <= seq.imu[0, 0] + 0.5, 4:7].mean(axis=0)
                    self.backend.set_gravity(kf.pose[:3, :3] @ start)
                out["imu"] = ImuSegment(None, kf.time, kf.time, np.zeros(3))
            else:
                t0, t1 = prev.time, kf.time
                lo, hi = np.searchsorted(seq.imu[:, 0], [t0, t1])
                rows = seq.imu[max(lo - 1, 0) : hi + 1]
                velocity = (kf.pose[:3, 3] - prev.pose[:3, 3]) / max(t1 - t0, 1e-3)
                out["imu"] = ImuSegment(rows if len(rows) else None, t0, t1, velocity)
        return out

    def _make_detector(self, sequence):
        spec = self._detector_spec
        if not isinstance(spec, DictConfig | dict):
            detector = spec
        else:
            sensor = self.sensor
            if self.sensor_from_meta and sensor is not None:
                from dlc.loop.range_image import sequence_sensor

                sensor = sequence_sensor(sequence, sensor)
            detector = _build(spec, sensor=sensor)
        return None if getattr(detector, "name", "") == "none" else detector

    # -- keyframe work ----------------------------------------------------------------------
    def _work(self) -> None:
        while True:
            keyframe = self._queue.get()
            if keyframe is None:
                return
            if self._error is not None:
                continue  # drain after a failure; the main thread re-raises it
            try:
                self.process(keyframe)
            except BaseException as err:  # noqa: BLE001 - handed to the main thread
                err.add_note(traceback.format_exc())
                self._error = err

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            raise RuntimeError(f"keyframe worker failed: {err}") from err

    def process(self, kf: Keyframe) -> list[LoopRecord]:
        """Run the keyframe steps on ``kf`` (denoise, odometry factor, loops, database)."""
        ms = dict.fromkeys(KEYFRAME_STEPS, 0.0)
        t0 = time.perf_counter()
        over_budget = self.max_backlog is not None and self._queue.qsize() > self.max_backlog
        denoised = kf.local_map is not None and len(kf.local_map) > 0 and not over_budget
        if denoised:
            result = self.denoiser(kf.local_map)
            if kf.local_map_labels is not None:
                kf.local_map_labels = kf.local_map_labels[result.kept]
            kf.local_map = result.points
        t1 = time.perf_counter()
        ms["denoise"] = (t1 - t0) * 1e3

        previous = max(self.keyframes) if self.keyframes else None
        self.keyframes[kf.id] = kf
        self.odometry_pose[kf.id] = kf.pose.copy()
        sensors = self._sensor_factors.pop(kf.id, {})
        if previous is None:
            self.backend.add_keyframe(kf.id, kf.pose, imu=sensors.get("imu"))
            self.path_m[kf.id] = 0.0
        else:
            rel = inverse(self.odometry_pose[previous]) @ kf.pose
            step_m = float(np.linalg.norm(rel[:3, 3]))
            self.path_m[kf.id] = self.path_m[previous] + step_m
            step_rad = float(rotation_angle(rel[:3, :3]))
            base = self.backend.odometry_sigmas
            sigmas = (
                base[0] + self.odometry_sigma_per_m[0] * (step_m + step_rad),
                base[1] + self.odometry_sigma_per_m[1] * step_m,
            )
            guess = self.backend.pose(previous) @ rel
            self.backend.add_keyframe(
                kf.id, guess, odometry=(previous, rel), sigmas=sigmas, imu=sensors.get("imu")
            )
        for position, offset in sensors.get("gps", []):
            # the sample is the frame's position: keyframe + rotated odometry offset
            self.backend.add_gps(kf.id, position - self.backend.pose(kf.id)[:3, :3] @ offset)
        t2 = time.perf_counter()
        ms["backend"] += (t2 - t1) * 1e3

        records: list[LoopRecord] = []
        if self.detector is not None:
            candidates = self.detector.query(kf)
            t3 = time.perf_counter()
            ms["detect"] += (t3 - t2) * 1e3
            for cand in candidates:
                if self.min_score is not None and cand.score < self.min_score:
                    continue
                if cand.candidate_id not in self.keyframes:
                    continue
                gate = self._drift_gate(kf.id, cand.candidate_id)
                records.append(
                    self._verify(kf, cand) if gate is None else self._reject(kf, cand, gate)
                )
            t4 = time.perf_counter()
            ms["verify"] += (t4 - t3) * 1e3
            for record in records:
                if record.accepted:
                    self.backend.add_loop(
                        LoopConstraint(record.query, record.candidate, record.query_T_candidate)
                    )
            t5 = time.perf_counter()
            ms["backend"] += (t5 - t4) * 1e3
            self.detector.add(kf)
            ms["detect"] += (time.perf_counter() - t5) * 1e3
        self.loops.extend(records)
        queued = self._queued_at.pop(kf.id, None)
        latency = (time.perf_counter() - queued) * 1e3 if queued is not None else float("nan")
        self._log(kf, records, ms, denoised, latency)
        return records

    def _verify(self, kf: Keyframe, cand) -> LoopRecord:
        """Register ``kf``'s local map against the candidate's neighbourhood map."""
        cand_map = self._neighbourhood_map(cand.candidate_id)
        # LoopCandidate.yaw: query_T_candidate ~ rotz(yaw), so candidate_T_query ~ rotz(-yaw).
        result = self.verifier.verify(
            kf.cloud(), cand_map, initial_guess=make_pose(rotz(-cand.yaw), np.zeros(3))
        )
        return self._record(
            kf, cand, accepted=bool(result.accepted), fitness=float(result.fitness),
            structure_fitness=float(result.structure_fitness), rmse_m=float(result.rmse_m),
            reason=result.reason, query_T_candidate=inverse(result.candidate_T_query),
        )  # fmt: skip

    def _reject(self, kf: Keyframe, cand, reason: str) -> LoopRecord:
        """A candidate rejected without registration."""
        nan = float("nan")
        return self._record(kf, cand, accepted=False, fitness=nan, structure_fitness=nan,
                            rmse_m=nan, reason=reason)  # fmt: skip

    def _record(self, kf: Keyframe, cand, **result) -> LoopRecord:
        candidate = self.keyframes[cand.candidate_id]
        return LoopRecord(
            query=kf.id, candidate=candidate.id, query_frame=kf.frame_index,
            candidate_frame=candidate.frame_index, score=float(cand.score),
            yaw_deg=float(np.degrees(cand.yaw)), gt_distance_m=self._gt_distance(kf, candidate),
            **result,
        )  # fmt: skip

    def _drift_gate(self, query: int, candidate: int) -> str | None:
        """Why the pair cannot be a loop given the current estimate, or None when it can."""
        if self.drift_ratio is None:
            return None
        distance = float(
            np.linalg.norm(self.backend.pose(query)[:3, 3] - self.backend.pose(candidate)[:3, 3])
        )
        allowed = self.drift_floor_m + self.drift_ratio * (
            self.path_m[query] - self.path_m[candidate]
        )
        if distance <= allowed:
            return None
        return f"estimated {distance:.1f} m apart, drift gate {allowed:.1f} m"

    def _gt_distance(self, kf: Keyframe, candidate: Keyframe) -> float | None:
        if self.gt_poses is None:
            return None
        offset = self.gt_poses[kf.frame_index, :3, 3] - self.gt_poses[candidate.frame_index, :3, 3]
        return float(np.linalg.norm(offset))

    def _neighbourhood_map(self, centre: int) -> np.ndarray:
        """Local maps of keyframes ``centre +- candidate_neighbors`` in ``centre``'s frame."""
        base = inverse(self.odometry_pose[centre])
        parts = []
        for k in range(centre - self.candidate_neighbors, centre + self.candidate_neighbors + 1):
            if k in self.keyframes:
                parts.append(
                    transform_points(base @ self.odometry_pose[k], self.keyframes[k].cloud())
                )
        return np.concatenate(parts) if parts else np.zeros((0, 4), np.float32)

    # -- outputs ------------------------------------------------------------------------------
    def _log(self, kf: Keyframe, records: list[LoopRecord], ms: dict[str, float],
             denoised: bool, latency_ms: float) -> None:  # fmt: skip
        for r in records:
            t = r.query_T_candidate[:3, 3] if r.query_T_candidate is not None else [np.nan] * 3
            values = {
                **{c: getattr(r, c) for c in LOOP_COLUMNS if hasattr(r, c)},
                "accepted": int(r.accepted),
                "tx_m": round(float(t[0]), 3),
                "ty_m": round(float(t[1]), 3),
                "tz_m": round(float(t[2]), 3),
                "gt_distance_m": "" if r.gt_distance_m is None else round(r.gt_distance_m, 3),
            }
            for key, digits in (
                ("score", 6),
                ("yaw_deg", 3),
                ("fitness", 4),
                ("structure_fitness", 4),
                ("rmse_m", 4),
            ):
                values[key] = round(float(values[key]), digits)
            self._loops_csv.writerow(values)
        self._loops_file.flush()
        cells = [f"{ms[s]:.3f}" for s in KEYFRAME_STEPS]
        total = sum(ms.values())
        self._timing_file.write(
            ",".join(
                [
                    str(kf.id),
                    str(kf.frame_index),
                    *cells,
                    f"{total:.3f}",
                    str(int(denoised)),
                    f"{latency_ms:.1f}",
                ]
            )
            + "\n"  # fmt: skip
        )
        self._timing_file.flush()

    def _close_files(self) -> None:
        for f in (self._loops_file, self._timing_file):
            if not f.closed:
                f.close()

    def _frame_to_keyframe(self, n_frames: int) -> list[int]:
        """For every frame, the id of the latest keyframe at or before it."""
        by_frame = sorted((kf.frame_index, kf.id) for kf in self.keyframes.values())
        out, j, current = [], 0, by_frame[0][1]
        for i in range(n_frames):
            while j < len(by_frame) and by_frame[j][0] <= i:
                current = by_frame[j][1]
                j += 1
            out.append(current)
        return out

    def _write_map(self, optimised: dict[int, np.ndarray]) -> None:
        from dlc.io.ply import write_ply

        parts = [
            transform_points(optimised[k], kf.cloud())
            for k, kf in self.keyframes.items()
            if k in optimised and kf.local_map is not None and len(kf.local_map)
        ]
        if not parts:
            return
        cloud = voxel_downsample(np.concatenate(parts), self.map_voxel_m)
        write_ply(
            self.out_dir / "map.ply",
            {"x": cloud[:, 0], "y": cloud[:, 1], "z": cloud[:, 2], "intensity": cloud[:, 3]},
        )

    def __del__(self):
        try:
            self._close_files()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


def _build(spec: Any, **optional) -> Any:
    """Instantiate a Hydra node (objects pass through); ``optional`` kwargs are passed only
    to targets whose constructor takes them (e.g. ``sensor`` for LC-Net)."""
    if not isinstance(spec, DictConfig | dict):
        return spec
    node = OmegaConf.create(spec) if isinstance(spec, dict) else spec
    params = inspect.signature(get_class(node._target_)).parameters
    kwargs = {k: v for k, v in optional.items() if k in params and k not in node}
    return instantiate(node, **kwargs)

