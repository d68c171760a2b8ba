"""``pipeline=full``: per keyframe, denoise -> back end -> loop closing.

:class:`KeyframeSlam` is one pipeline :class:`~dlc.slam.stage.Stage`. The per-scan path
(odometry, keyframe selection) only ties GPS / IMU samples to each new keyframe
(:class:`~dlc.slam.sensor_factors.SensorFactors`) and hands a copy over; the keyframe work
runs on a background worker (:class:`~dlc.slam.async_stage.AsyncStage`, ``asynchronous=true``)
so it does not stall registration, or inline (``asynchronous=false``, deterministic timing
per frame). Torch, Open3D, GTSAM and numpy release the GIL in their heavy parts, so the worker
overlaps with KISS-ICP.

For keyframe ``k`` the worker:

1. cleans the local map with the ``denoiser`` (the cleaned map replaces the copy's local map);
2. adds an odometry factor ``k-1 -> k`` (sigmas grow with the step length), the IMU segment
   and the GPS factors to the back end;
3. runs the :class:`~dlc.slam.loop_closer.LoopCloser` (detector, drift gate, verification);
   accepted loops become robust loop factors;
4. inserts ``k`` into the detector database.

Outputs (streamed from :meth:`KeyframeSlam.start` on, :mod:`dlc.slam.outputs`): ``loops.csv``
(one row per verified candidate) and ``keyframe_timing.csv`` (ms per keyframe step). At the
end the trajectory is replaced: each frame's pose = its keyframe's optimised pose x the frame's
odometry offset from that keyframe; ``map.ply`` holds the voxelised denoised local maps at the
optimised poses.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np

from dlc.denoise.base import Denoiser, NoDenoiser
from dlc.errors import ConfigError
from dlc.geometry.se3 import rotation_angle
from dlc.keyframes import Keyframe
from dlc.slam.async_stage import AsyncStage, Handover
from dlc.slam.backend import Backend
from dlc.slam.keyframe_history import KeyframeHistory
from dlc.slam.loop_closer import LoopCloser
from dlc.slam.loop_record import LoopRecord
from dlc.slam.outputs import (
    KEYFRAME_STEPS,
    KeyframeTimingWriter,
    LoopWriter,
    write_keyframe_points,
    write_map,
)
from dlc.slam.sensor_factors import SensorData, SensorFactors, add_gps_factors
from dlc.slam.stage import RunState, Stage
from dlc.slam.trajectory import corrected_trajectory

#: ``verification_target`` options: the candidates' maps a loop's query registers against
VERIFICATION_TARGETS = ("denoised", "unfiltered")


class KeyframeSlam(Stage):
    """Denoiser + loop closing + back end, run per keyframe (see the module docstring).

    Args:
        out_dir: run directory (``loops.csv``, ``keyframe_timing.csv``, ``map.ply``).
        backend: a :class:`dlc.slam.backend.Backend` (``backend=`` group).
        denoiser: a :class:`dlc.denoise.base.Denoiser` (``denoiser=`` group); None = none.
        loop_closer: a :class:`LoopCloser`; None = no loop closing.
        odometry_sigma_per_m: ``(rot_rad, trans_m)`` added per metre of the step to the back
            end's ``odometry_sigmas`` (the base sigmas of an odometry factor).
        gps: add a GPS factor per sample of the sequence's ``gps.txt``
            (:class:`~dlc.slam.sensor_factors.SensorFactors`); IMU factors follow
            ``backend.imu``.
        gps_max_dt_s: largest time gap between a GPS sample and its frame (seconds).
        max_backlog: per-keyframe budget of the background worker: when more than this many
            keyframes wait in its queue, the keyframe at hand is not denoised (loop closing
            and the back end still run), so a slow denoiser cannot make the worker fall ever
            further behind a live sensor. None: denoise every keyframe.
        asynchronous: run the keyframe work on a background thread.
        map_voxel_m: voxel size of ``map.ply`` (metres); None: no map.
        save_keyframe_points: write each denoised keyframe's kept and removed local-map points
            (``keyframes/NNNNNN_{kept,removed}.npy``, LiDAR frame) for ``view_run.py``.
        verification_target: what a loop's query (its denoised local map) registers against:
            the candidates' ``unfiltered`` local maps (as before the denoiser: the kept and
            the removed points; the detector still describes the denoised maps) or their
            ``denoised`` ones. A denoiser removes different real points from two visits of a
            place, so two denoised maps agree less than a denoised query and the full map it
            was cut from (validation: more revisits linked, no false loop; docs/benchmarks.md).
    """

    name = "slam"

    def __init__(
        self,
        out_dir: str | Path,
        backend: Backend,
        denoiser: Denoiser | None = None,
        loop_closer: LoopCloser | None = None,
        odometry_sigma_per_m: tuple[float, float] = (0.001, 0.01),
        gps: bool = False,
        gps_max_dt_s: float = 0.05,
        max_backlog: int | None = None,
        asynchronous: bool = True,
        map_voxel_m: float | None = 0.2,
        save_keyframe_points: bool = False,
        verification_target: str = "unfiltered",
    ):
        if verification_target not in VERIFICATION_TARGETS:
            raise ConfigError(
                f"pipeline verification_target={verification_target!r}: use one of "
                f"{list(VERIFICATION_TARGETS)}"
            )
        self.out_dir = Path(out_dir)
        self.backend = backend
        self.denoiser = denoiser if denoiser is not None else NoDenoiser()
        self.loop_closer = loop_closer
        self.odometry_sigma_per_m = tuple(odometry_sigma_per_m)
        self.sensors = SensorFactors(gps, gps_max_dt_s, backend.imu)
        self.max_backlog = None if max_backlog is None else int(max_backlog)
        self.map_voxel_m = None if map_voxel_m is None else float(map_voxel_m)
        self.save_keyframe_points = bool(save_keyframe_points)
        self.keep_unfiltered = verification_target == "unfiltered"
        self.history = KeyframeHistory()  # the worker's keyframes (denoised copies)
        self.loops: list[LoopRecord] = []
        self.asynchronous = bool(asynchronous)
        self._loops_log: LoopWriter | None = None  # opened by start()
        self._timing_log: KeyframeTimingWriter | None = None
        self.worker: AsyncStage[tuple[Keyframe, SensorData]] | None = None

    # -- Stage hooks (per-scan path) --------------------------------------------------------
    def start(self, state: RunState) -> None:
        """Open ``loops.csv`` / ``keyframe_timing.csv`` and start the worker."""
        if self.loop_closer is not None:
            self.loop_closer.start(state.sequence)
        self._loops_log = LoopWriter(self.out_dir / "loops.csv")
        self._timing_log = KeyframeTimingWriter(self.out_dir / "keyframe_timing.csv")
        self.worker = AsyncStage(
            self.process, copy.deepcopy, self.asynchronous, name="dlc-keyframes"
        )

    def on_keyframe(self, state: RunState, keyframe: Keyframe) -> None:
        sensors = self.sensors.collect(state.sequence, state.poses, keyframe)
        self.worker.submit((keyframe, sensors))

    def finish(self, state: RunState) -> None:
        self.worker.close()
        self.backend.finish()
        self.close()
        if not len(self.history):
            return
        optimised = self.backend.poses()
        frames = {k: kf.frame_index for k, kf in self.history.keyframes.items()}
        state.poses = corrected_trajectory(
            state.poses, frames, self.history.odometry_pose, optimised
        )
        for kf in state.keyframes:
            if kf.id in optimised:
                kf.pose = optimised[kf.id]
        state.loops = [
            (r.query, r.candidate, r.query_T_candidate) for r in self.loops if r.accepted
        ]
        if self.map_voxel_m is not None:
            keyframes = self.history.keyframes.values()
            write_map(self.out_dir / "map.ply", keyframes, optimised, self.map_voxel_m)

    def close(self) -> None:
        """Join the worker (queued keyframes dropped when the run stopped early), close logs."""
        if self.worker is not None:
            self.worker.cancel()
        for log in (self._loops_log, self._timing_log):
            if log is not None:
                log.close()

    # -- keyframe work (worker) ---------------------------------------------------------------
    def process(self, handover: Handover[tuple[Keyframe, SensorData]]) -> None:
        """Run the keyframe steps on the handed-over copy (denoise, back end, loops)."""
        kf, sensors = handover.item
        ms = dict.fromkeys(KEYFRAME_STEPS, 0.0)
        t0 = time.perf_counter()
        over_budget = self.max_backlog is not None and handover.waiting > self.max_backlog
        denoised = kf.local_map is not None and len(kf.local_map) > 0 and not over_budget
        if denoised:
            result = self.denoiser(kf.local_map)
            # the removed points are cut only for what consumes them
            wanted = self.save_keyframe_points or self.keep_unfiltered
            removed = kf.local_map[~result.kept] if wanted else None
            if self.save_keyframe_points:
                write_keyframe_points(self.out_dir, kf.id, result.points, removed)
            if self.keep_unfiltered:
                kf.removed_points = removed
            if kf.local_map_labels is not None:
                kf.local_map_labels = kf.local_map_labels[result.kept]
            kf.local_map = result.points
        t1 = time.perf_counter()
        ms["denoise"] = (t1 - t0) * 1e3
        self._add_to_graph(kf, sensors)
        t2 = time.perf_counter()
        ms["backend"] += (t2 - t1) * 1e3
        records: list[LoopRecord] = []
        if self.loop_closer is not None:
            candidates = self.loop_closer.detect(kf, self.history, self.backend.pose)
            t3 = time.perf_counter()
            ms["detect"] += (t3 - t2) * 1e3
            records = self.loop_closer.verify(kf, candidates, self.history, self.backend.pose)
            t4 = time.perf_counter()
            ms["verify"] += (t4 - t3) * 1e3
            for record in records:
                if record.accepted:
                    self.backend.add_loop(record.constraint())
            t5 = time.perf_counter()
            ms["backend"] += (t5 - t4) * 1e3
            self.loop_closer.add(kf)
            ms["detect"] += (time.perf_counter() - t5) * 1e3
        self.loops.extend(records)
        latency = (time.perf_counter() - handover.queued_at) * 1e3
        self._loops_log.write(records)
        self._timing_log.write(kf, ms, denoised, latency)

    def _add_to_graph(self, kf: Keyframe, sensors: SensorData) -> None:
        """The keyframe, its odometry factor (sigmas grown with the step), IMU and GPS."""
        previous = self.history.last()
        rel = self.history.add(kf)
        if sensors.gravity_up is not None:
            self.backend.set_gravity(sensors.gravity_up)
        if rel is None:
            self.backend.add_keyframe(kf.id, kf.pose, imu=sensors.imu)
        else:
            step_m = float(np.linalg.norm(rel[:3, 3]))
            step_rad = float(rotation_angle(rel[:3, :3]))
            base, per_m = self.backend.odometry_sigmas, self.odometry_sigma_per_m
            sigmas = (base[0] + per_m[0] * (step_m + step_rad), base[1] + per_m[1] * step_m)
            guess = self.backend.pose(previous) @ rel
            self.backend.add_keyframe(
                kf.id, guess, odometry=(previous, rel), sigmas=sigmas, imu=sensors.imu
            )
        add_gps_factors(self.backend, kf.id, sensors)
