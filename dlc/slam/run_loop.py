"""The one run loop: frames -> front end -> keyframes -> stages -> streamed outputs.

A :class:`Pipeline` is a front end (:class:`~dlc.slam.frontend.FrontEnd`: the harness's
KISS-ICP odometry, bare KISS-ICP or KISS-SLAM), an optional keyframe selection and the later
stages (:class:`~dlc.slam.stage.Stage`, in order). :class:`RunLoop` drives it over a
sequence: it reads each frame, applies the scan correction, skips unreadable frames (with
``sequence.skip_bad_frames``, up to ``sequence.max_bad_frames`` of them) and interpolates their
poses (:func:`~dlc.slam.trajectory.fill_skipped`), counts all-zero and repeated scans
(:class:`~dlc.slam.scan_checks.ScanChecks`), streams poses, keyframes and per-stage timing
(``timing.csv``) with :class:`~dlc.slam.outputs.RunWriter`, and rewrites the pose files with
the final trajectory. Claiming the run folder and scoring it (``metrics.json``, plots) is the
evaluation's job: :func:`dlc.eval.run.run_and_score`.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dlc.errors import DataError
from dlc.io.frame import Frame, Sequence
from dlc.keyframes import Keyframe, KeyframeBuilder
from dlc.slam.frontend import FrontEnd, OdometryResult
from dlc.slam.odometry import correct_scan
from dlc.slam.outputs import RunWriter
from dlc.slam.scan_checks import ScanChecks
from dlc.slam.stage import RunState, Stage
from dlc.slam.trajectory import fill_skipped, refill_skipped


@dataclass
class Pipeline:
    """What runs over a sequence.

    Attributes:
        front_end: registers the scans.
        keyframes: keyframe selection / local maps (None: no keyframes, e.g. the baselines).
        stages: later stages, in order.
        scan_correction: sensor correction applied to every scan
            (:func:`dlc.slam.odometry.correct_scan`).
        name: pipeline name recorded in the run summary.
    """

    front_end: FrontEnd
    keyframes: KeyframeBuilder | None = None
    stages: list[Stage] = field(default_factory=list)
    scan_correction: str = "none"
    name: str = "odometry"

    def stage_names(self) -> list[str]:
        """The columns of ``timing.csv``, in order."""
        names = ["load", "preprocess", self.front_end.name]
        names += ["keyframes"] if self.keyframes is not None else []
        return names + [s.name for s in self.stages] + ["write"]

    def start(self, sequence: Sequence, out_dir: str | Path, *, progress: bool = True) -> RunLoop:
        """Open a run for frame-by-frame driving (:meth:`RunLoop.step`)."""
        return RunLoop(self, sequence, Path(out_dir), progress=progress)


@dataclass
class RunResult:
    """What a closed run hands to its scoring.

    Attributes:
        summary: the run's bookkeeping (status, counts, ms per frame) for ``metrics.json``.
        error: ``"Type: message"`` of the error that stopped the run, else None.
        poses: ``(T, 4, 4)`` final world_T_lidar per frame; None unless the run finished.
        keyframe_frames: frame index of every keyframe.
        loop_frames: ``(frame_a, frame_b)`` of every accepted loop closure.
    """

    summary: dict
    error: str | None
    poses: np.ndarray | None
    keyframe_frames: list[int]
    loop_frames: list[tuple[int, int]]


class RunLoop:
    """One run of a :class:`Pipeline` over a sequence, driven frame by frame.

    :meth:`drive` (every frame, then finish and close), or ``step(i)`` for ``i = 0 .. len - 1``
    in order, then :meth:`finish` and :meth:`close`. ``status`` is ``running`` until then:
    ``ok`` after ``finish()``; ``close()`` without ``finish()`` keeps the streamed poses and
    records ``failed`` (or ``interrupted`` when set so). The run folder is expected to exist.
    """

    def __init__(self, pipeline: Pipeline, sequence: Sequence, out_dir: Path, *,
                 progress: bool = True):  # fmt: skip
        self.pipeline = pipeline
        self.sequence = sequence
        self.out_dir = out_dir
        self.times = np.asarray(sequence.times, float)
        self.writer = RunWriter(out_dir, getattr(sequence, "tr", None), pipeline.stage_names())
        self.state = RunState(sequence=sequence)
        self.started = False  # front end and stages started (at the first step)
        self.frame_ms: list[float] = []
        self.pending: list[int] = []  # skipped frames waiting for the next good pose
        self.first_bad: str | None = None  # the error of the first unreadable frame
        self.checks = ScanChecks()
        self.last_good: int | None = None
        self.front_end_loops = 0
        self.front_end_replayed = False
        self.status, self.error = "running", None
        self.result: RunResult | None = None  # set by close()
        self.bar = _progress(len(sequence), progress, f"{pipeline.name} {_name(sequence)}")

    def drive(self, realtime: bool = False) -> RunResult:
        """Every frame, then :meth:`finish`; always :meth:`close` (also when an error stops
        the run: :attr:`result` then holds what was done). Returns the result.

        ``realtime`` plays the sequence back like a live sensor: frame ``i`` is not processed
        before ``times[i] - times[0]`` seconds have passed since the start (a slower frame
        makes the next ones late, never early). Errors and Ctrl-C (status ``interrupted``)
        propagate after the poses so far are written and every stage is closed.
        """
        t_start = time.perf_counter()
        try:
            for i in range(len(self.sequence)):
                if realtime:
                    wait = (self.times[i] - self.times[0]) - (time.perf_counter() - t_start)
                    if wait > 0:
                        time.sleep(wait)
                self.step(i)
            self.finish()
        except KeyboardInterrupt:
            self.status = "interrupted"
            raise
        except Exception as err:
            self.status = "failed"
            self.error = f"{type(err).__name__}: {err}"
            raise
        finally:
            self.close()
        return self.result

    def step(self, i: int) -> None:
        """Read, register and record frame ``i``.

        A frame that cannot be read raises :class:`DataError` (the poses so far are kept)
        unless ``sequence.skip_bad_frames`` is true: then it is skipped, counted, and its pose
        interpolated between its neighbours once the next good pose is known.
        """
        pipe, state = self.pipeline, self.state
        if not self.started:
            self._start()
        ms: dict[str, float] = {}
        t0 = time.perf_counter()
        try:
            frame = self.sequence[i]
        except DataError as err:
            self._skip(i, err)
            return
        self.checks.check(i, frame.points)
        t1 = time.perf_counter()
        points = correct_scan(frame.points, pipe.scan_correction)
        t2 = time.perf_counter()
        result = pipe.front_end.register(frame, points)
        t3 = time.perf_counter()
        ms["load"], ms["preprocess"] = (t1 - t0) * 1e3, (t2 - t1) * 1e3
        ms[pipe.front_end.name] = (t3 - t2) * 1e3
        state.poses.append(result.pose)
        if result.degenerate:
            state.degenerate.append(i)
        keyframe = None
        if pipe.keyframes is not None:
            keyframe = None if result.degenerate else self._keyframe(frame, points, result)
            ms["keyframes"] = (time.perf_counter() - t3) * 1e3
        for stage in pipe.stages:
            ts = time.perf_counter()
            stage.on_frame(state, i, result)
            if keyframe is not None:
                stage.on_keyframe(state, keyframe)
            ms[stage.name] = (time.perf_counter() - ts) * 1e3
        t5 = time.perf_counter()
        if self.pending:
            self._fill_pending(i)
        self.writer.pose(frame.time, result.pose)
        if keyframe is not None:
            state.keyframes.append(keyframe)
            self.writer.keyframe(keyframe)
        self.last_good = i
        ms["write"] = (time.perf_counter() - t5) * 1e3
        self.writer.timing(i, ms)
        self.frame_ms.append(sum(ms.values()))
        self.bar.update(1)

    def finish(self) -> None:
        """After the last frame: trailing unreadable frames (extrapolated at constant
        velocity), the front end's final trajectory, then every stage's ``finish``. A sequence
        none of whose frames could be read raises :class:`DataError`."""
        state = self.state
        if not self.started:
            self._start()
        if state.skipped and len(state.skipped) == len(state.poses):
            problem = f"none of its {len(state.poses)} frames could be read; the first: "
            raise DataError(self.sequence.path, problem + str(self.first_bad))
        if self.pending:
            self._fill_pending(None)
        final = self.pipeline.front_end.finish()
        if final.poses is not None:
            skipped = set(state.skipped)
            registered = [i for i in range(len(state.poses)) if i not in skipped]
            for i, pose in zip(registered, final.poses, strict=True):
                state.poses[i] = pose
            refill_skipped(state.poses, self.times, state.skipped)
        self.front_end_loops = final.loops
        self.front_end_replayed = final.replayed
        for stage in self.pipeline.stages:
            stage.finish(state)
        self.status = "ok"

    def close(self) -> RunResult:
        """Close every stage (threads joined) and the streamed files; with a finished run,
        rewrite the pose files whole. Warns once per kind of suspicious scan."""
        state = self.state
        if self.status == "running":
            self.status = "failed"
        self.bar.close()
        for stage in self.pipeline.stages:
            stage.close()
        self.writer.close()
        self.checks.warn()
        poses = None
        if self.status == "ok":
            poses = np.stack(state.poses)
            self.writer.finalize(self.sequence.times, poses)
        frame_of = {k.id: k.frame_index for k in state.keyframes}
        loop_frames = [
            (frame_of[a], frame_of[b])
            for a, b, *_ in state.loops
            if a in frame_of and b in frame_of
        ]
        keyframe_frames = [k.frame_index for k in state.keyframes]
        self.result = RunResult(self.summary(), self.error, poses, keyframe_frames, loop_frames)
        return self.result

    def summary(self) -> dict:
        """The run's bookkeeping: status, frame / keyframe / loop counts, ms per frame (None
        when the front end replayed its poses: the odometry was not timed)."""
        state = self.state
        frame_ms = [] if self.front_end_replayed else self.frame_ms
        median = float(np.median(frame_ms)) if frame_ms else None
        return {
            "status": self.status,
            "pipeline": self.pipeline.name,
            "sequence": _name(self.sequence),
            "frames": len(self.sequence),
            "frames_done": self.writer.poses_written,
            "skipped_frames": len(state.skipped),
            "skipped_frame_indices": state.skipped,
            "degenerate_frames": len(state.degenerate),
            **self.checks.summary(),
            "keyframes": len(state.keyframes) if self.pipeline.keyframes is not None else None,
            "loops": len(state.loops) + self.front_end_loops,
            "scan_correction": self.pipeline.scan_correction,
            "odometry_replayed": self.front_end_replayed,
            "ms_per_frame_median": median,
            "ms_per_frame_mean": float(np.mean(frame_ms)) if frame_ms else None,
            "hz": 1000.0 / median if median else None,
        }

    # -- internals ------------------------------------------------------------------------------
    def _start(self) -> None:
        """Before the first frame: the front end's and every stage's ``start``."""
        keyframes = self.pipeline.keyframes
        local_maps = keyframes is not None and keyframes.build_local_maps
        self.pipeline.front_end.start(self.sequence, local_maps)
        for stage in self.pipeline.stages:
            stage.start(self.state)
        self.started = True

    def _skip(self, i: int, err: DataError) -> None:
        """Skip unreadable frame ``i``, or raise: without ``skip_bad_frames``, or once more
        than ``max_bad_frames`` (a fraction) of the sequence's frames were unreadable."""
        seq, skipped = self.sequence, self.state.skipped
        if not seq.skip_bad_frames:
            raise DataError(
                err.path,
                f"{err.problem} (frame {i}; the poses of frames 0..{i - 1} are saved in"
                f" {self.out_dir}; set dataset.skip_bad_frames=true to skip bad frames)",
            ) from err
        self.first_bad = self.first_bad or str(err)
        if len(skipped) + 1 > seq.max_bad_frames * len(seq):
            raise DataError(
                seq.path,
                f"{len(skipped) + 1} of its {len(seq)} frames could not be read by frame {i},"
                f" more than dataset.max_bad_frames={seq.max_bad_frames:g} of them; the"
                f" first: {self.first_bad}; repair those scans or raise dataset.max_bad_frames",
            ) from err
        warnings.warn(f"skipping frame {i}: {err}", stacklevel=4)
        skipped.append(i)
        self.state.poses.append(self.pipeline.front_end.skip(float(self.sequence.times[i])))
        self.pending.append(i)
        self.bar.update(1)

    def _fill_pending(self, after: int | None) -> None:
        state = self.state
        fill_skipped(state.poses, self.times, self.pending, self.last_good, after, state.skipped)
        for j in self.pending:
            self.writer.pose(float(self.sequence.times[j]), state.poses[j])
        self.pending = []

    def _keyframe(
        self, frame: Frame, points: np.ndarray, result: OdometryResult
    ) -> Keyframe | None:
        kb = self.pipeline.keyframes
        if not kb.build_local_maps or result.keep is None:
            return kb.add(frame.index, frame.time, result.pose)
        intensity = points[result.keep, 3]
        labels = frame.labels[result.keep] if frame.labels is not None else None
        return kb.add(frame.index, frame.time, result.pose, result.sweep_pose, result.deskewed,
                      intensity, labels)  # fmt: skip


def _name(sequence: Sequence) -> str:
    return getattr(sequence, "name", "")


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool, desc: str):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="frame", dynamic_ncols=True)
