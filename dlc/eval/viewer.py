"""A 3-D viewer for a run folder (``scripts/view_run.py``, ``configs/view_run.yaml``) on rerun.

What a run folder holds is documented in :mod:`dlc.slam.outputs`; the viewer reads it and logs
one rerun recording, saved as an ``.rrd`` file (open it with ``rerun RUN/run.rrd``) and/or sent
to a live viewer. Entities (world frame = the run's LiDAR world frame, metres):

- ``world/estimate``: the estimated trajectory (``poses_tum.txt``), a line strip;
- ``world/ground_truth``: the dataset's ground truth (``sequence.poses`` of the dataset in
  ``.hydra/config.yaml``, instantiated; skipped with a note when it cannot be loaded);
- ``world/keyframes``: keyframe positions (``keyframes.txt``), labelled with their ids;
- ``world/loops/accepted`` and ``world/loops/rejected``: one segment per verified candidate of
  ``loops.csv`` between the estimated positions of its two frames, labelled
  ``query->candidate`` (rejected ones with the reason);
- ``world/map``: ``map.ply``, grey by intensity;
- ``world/lidar``: the sensor pose per frame, on the ``frame`` and ``time`` (s) timelines;
- ``world/keyframe/kept`` and ``world/keyframe/removed``: each keyframe's local map after and
  before denoising, at its frame on the ``frame`` timeline, when the run wrote
  :func:`keyframe_points_path` files (else a note: the map only);
- ``timing/frame_ms``: ``timing.csv`` totals per frame; ``run/metrics``, ``run/notes``: text.
"""

from __future__ import annotations

import csv
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr
from omegaconf import DictConfig

from dlc.errors import ConfigError, DataError, DlcError
from dlc.geometry.se3 import transform_points
from dlc.io.generic import read_tum_poses
from dlc.io.ply import read_ply_points
from dlc.markdown import markdown_table
from dlc.slam.outputs import (
    KEYFRAME_POINT_KINDS,
    LoopRow,
    keyframe_points_path,
    read_loops,
)

TIMELINE = "frame"
COLORS = {
    "estimate": (31, 119, 180),
    "ground_truth": (230, 230, 230),
    "keyframes": (255, 127, 14),
    "accepted": (44, 200, 44),
    "rejected": (214, 39, 40),
    "kept": (170, 170, 170),
    "removed": (230, 30, 30),
    "lidar": (255, 220, 0),
}


@dataclass
class RunContents:
    """What a run folder holds, read back: times (s) and world_T_lidar poses per frame,
    keyframes (ids, frame indices, poses), loop rows, the map ``(N, 4)`` x y z intensity,
    ground truth ``(T, 4, 4)`` world_T_lidar, metrics, per-frame ms, and notes on what is
    missing."""

    out_dir: Path
    times: np.ndarray
    poses: np.ndarray
    keyframe_ids: np.ndarray
    keyframe_frames: np.ndarray
    keyframe_poses: np.ndarray
    loops: list[LoopRow]
    map_points: np.ndarray | None
    ground_truth: np.ndarray | None
    metrics: dict
    frame_ms: np.ndarray | None
    notes: list[str] = field(default_factory=list)


def read_keyframe_points(out_dir: str | Path, keyframe_id: int) -> dict[str, np.ndarray] | None:
    """The kept and removed points of a keyframe (LiDAR frame), None when the run did not
    write both files."""
    paths = {k: keyframe_points_path(out_dir, keyframe_id, k) for k in KEYFRAME_POINT_KINDS}
    if not all(p.is_file() for p in paths.values()):
        return None
    out = {}
    for kind, path in paths.items():
        pts = np.load(path)
        if pts.ndim != 2 or pts.shape[1] < 3:
            raise DataError(path, f"expected (N, 3+) points, got shape {pts.shape}")
        out[kind] = pts
    return out


def read_keyframe_poses(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``keyframes.txt``: ids, frame indices (``int64``) and world_T_lidar ``(K, 4, 4)``."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "keyframes file does not exist (is this a run directory?)")
    rows = np.loadtxt(path, comments="#", ndmin=2)
    rows = rows if rows.size else np.zeros((0, 15))
    if rows.shape[1] != 15:
        raise DataError(path, f"expected 15 columns (id frame time 3x4), got {rows.shape[1]}")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows[:, 3:].reshape(-1, 3, 4)
    return rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64), poses


def run_ground_truth(out_dir: Path) -> tuple[np.ndarray | None, str | None]:
    """``sequence.poses`` (world_T_lidar) of the dataset in the run's ``.hydra/config.yaml``,
    or None and a note saying why not (relative dataset paths resolve from the current
    directory, as when the run was started)."""
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    cfg_path = out_dir / ".hydra" / "config.yaml"
    if not cfg_path.is_file():
        return None, f"no ground truth: {cfg_path} does not exist"
    try:
        cfg = OmegaConf.load(cfg_path)
        sequence = instantiate(cfg.dataset)
    except (InstantiationException, OmegaConfBaseException, DlcError, OSError) as err:
        reason = str(err.__cause__ or err).strip() or type(err).__name__  # the dataset's own
        return None, f"no ground truth: the dataset of {cfg_path} is unavailable ({reason})"
    if sequence.poses is None:
        return None, "no ground truth: the run's dataset has no poses"
    return np.asarray(sequence.poses, dtype=np.float64), None


def _frame_ms(path: Path) -> np.ndarray | None:
    if not path.is_file():
        return None
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([[int(r["frame"]), float(r["total"])] for r in rows]).reshape(-1, 2)


def read_run(out_dir: str | Path, ground_truth: bool) -> RunContents:
    """Read a run folder (see :mod:`dlc.slam.outputs`); ``ground_truth``: load the dataset's
    poses through the run's config (:func:`run_ground_truth`)."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        raise DataError(out_dir, "run directory does not exist")
    times, poses = read_tum_poses(out_dir / "poses_tum.txt")
    ids, frames, kf_poses = read_keyframe_poses(out_dir / "keyframes.txt")
    notes = []
    map_path = out_dir / "map.ply"
    map_points = read_ply_points(map_path) if map_path.is_file() else None
    if map_points is None:
        notes.append(f"no map: {map_path} does not exist")
    gt = None
    if ground_truth:
        gt, note = run_ground_truth(out_dir)
        notes += [note] if note else []
    metrics_path = out_dir / "metrics.json"
    metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
    return RunContents(
        out_dir=out_dir,
        times=times,
        poses=poses,
        keyframe_ids=ids,
        keyframe_frames=frames,
        keyframe_poses=kf_poses,
        loops=read_loops(out_dir / "loops.csv"),
        map_points=map_points,
        ground_truth=None if gt is None else gt[: len(poses)],  # the frames the run covered
        metrics=metrics,
        frame_ms=_frame_ms(out_dir / "timing.csv"),
        notes=notes,
    )


def _intensity_grey(intensity: np.ndarray) -> np.ndarray:
    grey = (60 + 170 * np.clip(intensity, 0.0, 1.0)).astype(np.uint8)
    return np.repeat(grey[:, None], 3, axis=1)


def _log_trajectories(rec: rr.RecordingStream, run: RunContents) -> None:
    rec.log("world/estimate", rr.LineStrips3D([run.poses[:, :3, 3]],
            colors=COLORS["estimate"]), static=True)  # fmt: skip
    if run.ground_truth is not None:
        rec.log("world/ground_truth", rr.LineStrips3D([run.ground_truth[:, :3, 3]],
                colors=COLORS["ground_truth"]), static=True)  # fmt: skip
    rec.log("world/keyframes", rr.Points3D(run.keyframe_poses[:, :3, 3],
            colors=COLORS["keyframes"], labels=[f"kf {i}" for i in run.keyframe_ids]),
            static=True)  # fmt: skip
    index = [rr.TimeColumn(TIMELINE, sequence=np.arange(len(run.poses))),
             rr.TimeColumn("time", duration=run.times)]  # fmt: skip
    rec.send_columns("world/lidar", indexes=index,
                     columns=rr.Transform3D.columns(translation=run.poses[:, :3, 3],
                                                    mat3x3=run.poses[:, :3, :3]))  # fmt: skip
    rec.log("world/lidar/sensor", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.5,
            colors=COLORS["lidar"]), static=True)  # fmt: skip
    if run.frame_ms is not None and len(run.frame_ms):
        rec.send_columns("timing/frame_ms", indexes=[rr.TimeColumn(TIMELINE,
                         sequence=run.frame_ms[:, 0].astype(np.int64))],
                         columns=rr.Scalars.columns(scalars=run.frame_ms[:, 1]))  # fmt: skip


def _log_loops(rec: rr.RecordingStream, run: RunContents) -> None:
    n = len(run.poses)
    for accepted, name in ((True, "accepted"), (False, "rejected")):
        rows = [r for r in run.loops if r.accepted == accepted
                and 0 <= r.query_frame < n and 0 <= r.candidate_frame < n]  # fmt: skip
        if not rows:
            continue
        strips = [run.poses[[r.query_frame, r.candidate_frame], :3, 3] for r in rows]
        labels = [f"{r.query}->{r.candidate}" + ("" if accepted else f" {r.reason}")
                  for r in rows]  # fmt: skip
        rec.log(f"world/loops/{name}", rr.LineStrips3D(strips, colors=COLORS[name],
                labels=labels), static=True)  # fmt: skip


def _log_keyframe_points(rec: rr.RecordingStream, run: RunContents, stride: int) -> int:
    """Kept / removed points of every ``stride``-th keyframe; returns how many were shown."""
    shown = 0
    for i in range(0, len(run.keyframe_ids), stride):
        points = read_keyframe_points(run.out_dir, run.keyframe_ids[i])
        if points is None:
            continue
        rec.set_time(TIMELINE, sequence=int(run.keyframe_frames[i]))
        for kind, pts in points.items():
            world = transform_points(run.keyframe_poses[i], pts[:, :3].astype(np.float32))
            rec.log(f"world/keyframe/{kind}", rr.Points3D(world, colors=COLORS[kind]))
        shown += 1
    rec.reset_time()
    return shown


def _metrics_text(metrics: dict) -> str:
    rows = [(k, json.dumps(v)) for k, v in metrics.items() if not isinstance(v, dict | list)]
    return markdown_table(["metric", "value"], rows, "lr") if rows else "no metrics.json"


def log_run(
    rec: rr.RecordingStream, run: RunContents, *, keyframe_points: bool, keyframe_stride: int
) -> list[str]:
    """Log ``run`` to the rerun recording stream ``rec`` (entities: module docstring);
    returns the notes (what could not be shown), also logged as ``run/notes``."""
    notes = list(run.notes)
    _log_trajectories(rec, run)
    _log_loops(rec, run)
    if run.map_points is not None:
        rec.log("world/map", rr.Points3D(run.map_points[:, :3],
                colors=_intensity_grey(run.map_points[:, 3])), static=True)  # fmt: skip
    if keyframe_points:
        if _log_keyframe_points(rec, run, keyframe_stride) == 0:
            where = keyframe_points_path(run.out_dir, 0, "kept").parent
            notes.append(f"no per-keyframe kept/removed points ({where}/NNNNNN_kept.npy, "
                         "_removed.npy): showing the map only")  # fmt: skip
    rec.log("run/metrics", rr.TextDocument(_metrics_text(run.metrics),
            media_type=rr.MediaType.MARKDOWN), static=True)  # fmt: skip
    rec.log("run/notes", rr.TextDocument("\n".join(notes) or "none"), static=True)
    return notes


def _has_display() -> bool:
    return sys.platform in ("darwin", "win32") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


def _open_stream(cfg: DictConfig, notes: list[str]) -> rr.RecordingStream:
    """A recording stream whose sinks are the ``save`` file and the live viewer (a note in
    ``notes`` when ``live`` finds no display)."""
    rec = rr.RecordingStream("dlc_run")
    sinks = [rr.FileSink(str(cfg.save))] if cfg.save else []
    if cfg.connect:
        sinks.append(rr.GrpcSink(str(cfg.connect)))
    elif cfg.live and _has_display():
        rec.spawn(connect=False)
        sinks.append(rr.GrpcSink())
    elif cfg.live:
        notes.append("live=true but no display (DISPLAY / WAYLAND_DISPLAY unset): saved only")
    if not sinks:
        raise ConfigError("view_run: nothing to do (save=null and no live viewer)")
    if cfg.save:
        Path(cfg.save).parent.mkdir(parents=True, exist_ok=True)
    rec.set_sinks(*sinks)
    return rec


def view_run(cfg: DictConfig) -> dict:
    """``scripts/view_run.py``: read ``cfg.out_dir``, log it (:func:`log_run`) to the sinks of
    ``cfg`` (``save`` .rrd file, ``live`` spawned viewer, ``connect`` gRPC URL), print the
    notes; returns ``{"rrd": path or None, "notes": [...]}``."""
    if cfg.keyframe_stride < 1:
        raise ConfigError(f"keyframe_stride must be >= 1, got {cfg.keyframe_stride}")
    run = read_run(cfg.out_dir, ground_truth=cfg.ground_truth)
    rec = _open_stream(cfg, run.notes)
    notes = log_run(rec, run, keyframe_points=cfg.keyframe_points,
                    keyframe_stride=cfg.keyframe_stride)  # fmt: skip
    rec.flush()
    rec.disconnect()
    for note in notes:
        print(f"note: {note}")
    rrd = str(cfg.save) if cfg.save else None
    if rrd:
        print(f"wrote {rrd} (open it with: rerun {rrd})")
    return {"rrd": rrd, "notes": notes}
