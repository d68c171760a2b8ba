"""The SLAM pipeline: odometry -> keyframes -> [later stages] -> outputs.

``pipeline=odometry`` is bare KISS-ICP through this harness. Later issues plug in further
stages (denoiser -> loop detector -> back end) as :class:`Stage` objects listed, in order, under
``pipeline.stages`` in the Hydra config (each a ``_target_``); every stage gets the run state on
each frame and each keyframe, and may replace the trajectory when the run finishes (a back end).
Each stage's time is written to ``timing.csv`` under its ``name``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dlc.errors import DataError
from dlc.eval.odometry import path_length, trajectory_metrics
from dlc.geometry.se3 import interpolate_pose, lidar_to_cam
from dlc.io.frame import Sequence
from dlc.keyframes import Keyframe, KeyframeBuilder
from dlc.slam.odometry import KissOdometry, OdometryResult, correct_scan
from dlc.slam.outputs import RunWriter, print_summary, write_metrics


@dataclass
class RunState:
    """What a run knows so far; stages read and extend it.

    Attributes:
        sequence: the input sequence.
        poses: world_T_lidar per frame at the frame time (None until known).
        keyframes: keyframes taken so far (with local maps when enabled).
        loops: loop closures ``(keyframe_id_a, keyframe_id_b, a_T_b (4, 4))`` found by stages.
        skipped: frames that could not be read (poses interpolated).
        degenerate: frames with too few points (poses predicted).
    """

    sequence: Sequence
    poses: list[np.ndarray | None] = field(default_factory=list)
    keyframes: list[Keyframe] = field(default_factory=list)
    loops: list[tuple] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    degenerate: list[int] = field(default_factory=list)


class Stage:
    """A pipeline stage after odometry (denoiser, loop detector, back end).

    Override the hooks you need; ``name`` is the stage's column in ``timing.csv``.
    """

    name = "stage"

    def on_frame(self, state: RunState, index: int, result: OdometryResult) -> None:
        """Called after each registered frame."""

    def on_keyframe(self, state: RunState, keyframe: Keyframe) -> None:
        """Called for each new keyframe (its local map is filled when local maps are on)."""

    def finish(self, state: RunState) -> None:
        """Called once at the end; a back end may overwrite ``state.poses``."""


class Pipeline:
    """Runs a sequence through odometry, keyframes and stages and writes the run directory.

    Args:
        odometry: the front end.
        keyframes: keyframe selection / local maps.
        stages: later stages, in order.
        scan_correction: sensor correction applied to every scan (see
            :func:`dlc.slam.odometry.correct_scan`).
        name: pipeline name recorded in ``metrics.json``.
    """

    def __init__(
        self,
        odometry: KissOdometry,
        keyframes: KeyframeBuilder,
        stages: list[Stage] | tuple = (),
        scan_correction: str = "none",
        name: str = "odometry",
    ):
        self.odometry = odometry
        self.keyframes = keyframes
        self.stages = list(stages)
        self.scan_correction = scan_correction
        self.name = name
        self.stage_names = ["load", "preprocess", "odometry", "keyframes"]
        self.stage_names += [s.name for s in self.stages] + ["write"]

    def run(
        self,
        sequence: Sequence,
        out_dir: str | Path,
        *,
        progress: bool = True,
        info: dict | None = None,
        plots: bool = True,
        realtime: bool = False,
    ) -> dict:
        """Process every frame; returns the metrics written to ``metrics.json``.

        ``realtime`` plays the sequence back like a live sensor: frame ``i`` is not processed
        before ``times[i] - times[0]`` seconds have passed since the start (a slower frame
        makes the next ones late, never early).

        A frame that cannot be read raises :class:`DataError` (after the poses so far are
        written) unless ``sequence.skip_bad_frames`` is true: then it is skipped, counted,
        and its pose interpolated between its neighbours. Ctrl-C keeps the poses so far.
        """
        run = self.start(sequence, out_dir, progress=progress, info=info, plots=plots)
        t_start, times = time.perf_counter(), np.asarray(sequence.times, float)
        try:
            for i in range(len(sequence)):
                if realtime:
                    wait = (times[i] - times[0]) - (time.perf_counter() - t_start)
                    if wait > 0:
                        time.sleep(wait)
                run.step(i)
            run.finish()
        except KeyboardInterrupt:
            run.status = "interrupted"
            raise
        except Exception as err:
            run.error = f"{type(err).__name__}: {err}"
            raise
        finally:
            metrics = run.close()
        return metrics

    def start(self, sequence: Sequence, out_dir: str | Path, **kwargs) -> PipelineRun:
        """Open a run for frame-by-frame driving (:meth:`PipelineRun.step`); see :meth:`run`."""
        return PipelineRun(self, sequence, Path(out_dir), **kwargs)

    def _keyframe(self, frame, points: np.ndarray, result: OdometryResult) -> Keyframe | None:
        kb = self.keyframes
        if not kb.build_local_maps or result.keep is None:
            return kb.add(frame.index, frame.time, result.pose)
        intensity = points[result.keep, 3]
        labels = frame.labels[result.keep] if frame.labels is not None else None
        return kb.add(
            frame.index,
            frame.time,
            result.pose,
            result.sweep_pose,
            result.deskewed,
            intensity,
            labels,
        )

    @staticmethod
    def _fill_pending(state: RunState, pending: list[int], before: int | None, after: int | None):
        times = state.sequence.times
        for j in pending:
            if before is not None and after is not None:
                alpha = (times[j] - times[before]) / max(times[after] - times[before], 1e-12)
                state.poses[j] = interpolate_pose(state.poses[before], state.poses[after], alpha)
            elif after is not None:  # leading bad frames: hold the first good pose
                state.poses[j] = state.poses[after].copy()
            elif before is not None:
                prev = before - 1
                while prev >= 0 and prev in state.skipped:
                    prev -= 1
                if prev < 0:
                    state.poses[j] = state.poses[before].copy()
                else:
                    alpha = (times[j] - times[prev]) / max(times[before] - times[prev], 1e-12)
                    state.poses[j] = interpolate_pose(state.poses[prev], state.poses[before], alpha)
            else:
                state.poses[j] = np.eye(4)

    def _metrics(self, state: RunState, frame_ms: list[float], status: str, info: dict) -> dict:
        median = float(np.median(frame_ms)) if frame_ms else None
        metrics = {
            **info,
            "status": status,
            "pipeline": self.name,
            "sequence": getattr(state.sequence, "name", ""),
            "frames": len(state.sequence),
            "frames_done": len(state.poses),
            "skipped_frames": len(state.skipped),
            "skipped_frame_indices": state.skipped,
            "degenerate_frames": len(state.degenerate),
            "keyframes": len(state.keyframes),
            "loops": len(state.loops),
            "scan_correction": self.scan_correction,
            "ms_per_frame_median": median,
            "ms_per_frame_mean": float(np.mean(frame_ms)) if frame_ms else None,
            "hz": 1000.0 / median if median else None,
            "path_length_m": None,
            "ate_rmse_m": None,
            "rpe_trans_m": None,
            "rpe_rot_deg": None,
            "t_err_pct": None,
            "r_err_deg_per_100m": None,
        }
        return metrics

    def _plots(self, out_dir: Path, sequence: Sequence, poses: np.ndarray, state: RunState):
        from dlc.eval.plots import plot_error_vs_distance, plot_trajectory

        gt = sequence.poses
        frame_of = {k.id: k.frame_index for k in state.keyframes}
        edges = [
            (frame_of[a], frame_of[b])
            for a, b, *_ in state.loops
            if a in frame_of and b in frame_of
        ]
        plot_trajectory(
            out_dir / "trajectory.png",
            poses,
            gt,
            [k.frame_index for k in state.keyframes],
            title=f"{self.name}: {getattr(sequence, 'name', '')}",
            loop_edges=edges,
        )
        if gt is not None:
            plot_error_vs_distance(out_dir / "error_vs_distance.png", poses, gt)


class PipelineRun:
    """One run of a :class:`Pipeline` over a sequence, driven frame by frame.

    ``step(i)`` for ``i = 0 .. len - 1`` in order, then ``finish()`` and ``close()`` (which
    writes the final files and ``metrics.json`` and returns the metrics). ``close()`` without
    ``finish()`` keeps the streamed poses and records ``status`` (failed / interrupted).
    """

    def __init__(
        self,
        pipeline: Pipeline,
        sequence: Sequence,
        out_dir: Path,
        *,
        progress: bool = True,
        info: dict | None = None,
        plots: bool = True,
    ):
        self.pipeline = pipeline
        self.sequence = sequence
        self.out_dir = out_dir
        self.info = info or {}
        self.plots = plots
        self.writer = RunWriter(out_dir, getattr(sequence, "tr", None), pipeline.stage_names)
        self.state = RunState(sequence=sequence)
        pipeline.odometry.set_imu(sequence.imu)
        pipeline.odometry.track_points = pipeline.keyframes.build_local_maps
        self.frame_ms: list[float] = []
        self.pending: list[int] = []  # skipped frames waiting for the next good pose
        self.last_good: int | None = None
        self.status, self.error = "failed", None
        name = f"{pipeline.name} {getattr(sequence, 'name', '')}"
        self.bar = _progress(len(sequence), progress, name)

    def step(self, i: int) -> None:
        """Read, register and record frame ``i``."""
        pipe, state, sequence, writer = self.pipeline, self.state, self.sequence, self.writer
        ms: dict[str, float] = {}
        t0 = time.perf_counter()
        try:
            frame = sequence[i]
        except DataError as err:
            if not getattr(sequence, "skip_bad_frames", False):
                raise DataError(
                    err.path,
                    f"{err.problem} (frame {i}; the poses of frames 0..{i - 1} are saved in"
                    f" {self.out_dir}; set dataset.skip_bad_frames=true to skip bad frames)",
                ) from err
            warnings.warn(f"skipping frame {i}: {err}", stacklevel=3)
            state.skipped.append(i)
            state.poses.append(pipe.odometry.skip(float(sequence.times[i])))
            self.pending.append(i)
            self.bar.update(1)
            return
        t1 = time.perf_counter()
        points = correct_scan(frame.points, pipe.scan_correction)
        t2 = time.perf_counter()
        result = pipe.odometry.register(frame, points)
        t3 = time.perf_counter()
        ms["load"], ms["preprocess"], ms["odometry"] = (
            (t1 - t0) * 1e3,
            (t2 - t1) * 1e3,
            (t3 - t2) * 1e3,
        )
        state.poses.append(result.pose)
        if result.degenerate:
            state.degenerate.append(i)
            keyframe = None
        else:
            keyframe = pipe._keyframe(frame, points, result)
        t4 = time.perf_counter()
        ms["keyframes"] = (t4 - t3) * 1e3
        for stage in pipe.stages:
            ts = time.perf_counter()
            stage.on_frame(state, i, result)
            if keyframe is not None:
                stage.on_keyframe(state, keyframe)
            ms[stage.name] = (time.perf_counter() - ts) * 1e3
        t5 = time.perf_counter()
        if self.pending:
            pipe._fill_pending(state, self.pending, self.last_good, i)
            for j in self.pending:
                writer.pose(float(sequence.times[j]), state.poses[j])
            self.pending = []
        writer.pose(frame.time, result.pose)
        if keyframe is not None:
            state.keyframes.append(keyframe)
            writer.keyframe(keyframe)
        self.last_good = i
        ms["write"] = (time.perf_counter() - t5) * 1e3
        writer.timing(i, ms)
        self.frame_ms.append(sum(ms.values()))
        self.bar.update(1)

    def finish(self) -> None:
        """After the last frame: trailing unreadable frames, then every stage's ``finish``."""
        if self.pending:  # trailing unreadable frames: extrapolate at constant velocity
            self.pipeline._fill_pending(self.state, self.pending, self.last_good, None)
            for j in self.pending:
                self.writer.pose(float(self.sequence.times[j]), self.state.poses[j])
            self.pending = []
        for stage in self.pipeline.stages:
            stage.finish(self.state)
        self.status = "ok"

    def close(self) -> dict:
        """Write the final files and ``metrics.json``; returns the metrics."""
        pipe, state, sequence = self.pipeline, self.state, self.sequence
        self.bar.close()
        self.writer.close()
        metrics = pipe._metrics(state, self.frame_ms, self.status, self.info)
        if self.error:
            metrics["error"] = self.error
        if self.status == "ok":
            poses = np.stack(state.poses)
            self.writer.finalize(sequence.times, poses)
            metrics.update(accuracy_metrics(sequence, poses))
            if self.plots:
                pipe._plots(self.out_dir, sequence, poses, state)
        write_metrics(self.out_dir / "metrics.json", metrics)
        return metrics


def accuracy_metrics(sequence: Sequence, poses: np.ndarray) -> dict:
    """Trajectory metrics of ``poses`` (world_T_lidar) against the sequence's ground truth.

    Computed in the frame convention of the ground-truth file (camera frame for KITTI layout,
    so t_err / r_err equal the devkit's); only ``path_length_m`` (of the estimate) without GT.
    """
    gt = sequence.poses
    if gt is None:
        return {"path_length_m": path_length(poses), "ground_truth": False}
    tr = getattr(sequence, "tr", None)
    est_f, gt_f = (poses, gt) if tr is None else (lidar_to_cam(poses, tr), lidar_to_cam(gt, tr))
    times = np.asarray(sequence.times)
    period = float(np.median(np.diff(times))) if len(times) > 1 else 0.1
    return {**trajectory_metrics(est_f, gt_f, frame_period_s=period), "ground_truth": True}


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


def summarize(metrics: dict, title: str = "run summary") -> None:
    """Print the closing summary table of a run."""
    print_summary(metrics, title)


def build_pipeline(cfg, sequence: Sequence, dataset_choice: str | None = None) -> Pipeline:
    """The :class:`Pipeline` of a resolved ``run_slam`` config (groups odometry, pipeline)."""
    from hydra.utils import instantiate

    from dlc.slam.odometry import resolve_deskew, resolve_scan_correction

    odometry = instantiate(cfg.odometry, deskew=resolve_deskew(cfg.odometry.deskew, sequence))
    keyframes = KeyframeBuilder(**cfg.pipeline.keyframes)
    stages = [instantiate(stage) for stage in cfg.pipeline.get("stages", [])]
    correction = resolve_scan_correction(cfg.scan_correction, dataset_choice, sequence)
    return Pipeline(odometry, keyframes, stages, correction, name=cfg.pipeline.name)
