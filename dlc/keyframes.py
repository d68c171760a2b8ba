"""Keyframes and their local maps: the one keyframe type, rule and local-map builder.

A new keyframe is taken when the LiDAR has moved ``distance_m`` or turned ``rotation_deg``
since the previous one (the first frame is always a keyframe). Keyframe ``k`` owns the
**local map** built from the scans since the previous keyframe (frames
``prev.frame_index + 1 .. k.frame_index``, its own scan included), expressed in the
keyframe's LiDAR frame and voxel-downsampled (first point per voxel, so intensities and
labels stay those of real returns).

The same rule cuts the pipeline's keyframes (:class:`KeyframeBuilder`), the denoising data
and evaluation maps (:func:`keyframe_windows`) and the loop-closure keyframes built from
ground truth (:func:`select_keyframes`, distance only).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from dlc.errors import DataError
from dlc.geometry.se3 import inverse, relative, rotation_angle
from dlc.geometry.voxel import voxel_downsample_indices


@dataclass
class Keyframe:
    """One keyframe.

    Attributes:
        id: running keyframe number (0, 1, ...).
        frame_index: index of its frame in the sequence.
        time: frame time in seconds since the sequence start.
        pose: ``float64 (4, 4)`` world_T_lidar at the frame time (odometry estimate; a back end
            may update it).
        scan: ``float32 (N, 4)`` the keyframe's own deskewed scan (x, y, z, intensity) in its
            LiDAR frame, or None when local maps are off.
        local_map: ``float32 (M, 4)`` x, y, z, intensity in the keyframe's LiDAR frame, or None.
        local_map_labels: ``uint32 (M,)`` labels of the local-map points (evaluation only;
            None without labels).
        source_frames: frame indices whose scans built the local map.
        removed_points: ``float32 (R, 3+)`` the local-map points the denoiser removed (LiDAR
            frame), kept only where loop verification registers against the unfiltered map
            (``pipeline=full`` ``verification_target: unfiltered``); None otherwise.
    """

    id: int
    frame_index: int
    time: float
    pose: np.ndarray
    scan: np.ndarray | None = None
    local_map: np.ndarray | None = None
    local_map_labels: np.ndarray | None = None
    source_frames: list[int] = field(default_factory=list)
    removed_points: np.ndarray | None = None

    @classmethod
    def of_cloud(
        cls,
        id: int,  # noqa: A002 - the field's name
        pose: np.ndarray,
        points: np.ndarray,
        frame_index: int | None = None,
        time: float = 0.0,
    ) -> Keyframe:
        """A keyframe at ``pose`` (world_T_lidar) whose scan and local map are ``points``
        (``(N, 3+)``, LiDAR frame); its frame index defaults to its id."""
        pose = np.asarray(pose)
        frame = id if frame_index is None else frame_index
        return cls(id, frame, float(time), pose, scan=points, local_map=points)

    def cloud(self) -> np.ndarray:
        """``float32 (N, 4)`` the local map, else the scan (x, y, z, intensity; LiDAR frame)."""
        return self._xyzi(self.local_map if self.local_map is not None else self.scan)

    def verification_cloud(self) -> np.ndarray:
        """What a loop registers against in this keyframe's neighbourhood map, ``float32 (N,
        4)``: the local map before the denoiser (:meth:`cloud` plus :attr:`removed_points`)
        where those were kept, else :meth:`cloud`."""
        if self.removed_points is None:
            return self.cloud()
        return np.concatenate([self.cloud(), self._xyzi(self.removed_points)])

    def _xyzi(self, pts: np.ndarray | None) -> np.ndarray:
        """``pts`` ``(N, 3+)`` as ``(N, 4)`` (zero intensity added to x, y, z)."""
        if pts is None:
            return np.zeros((0, 4), np.float32)
        pts = np.asarray(pts)
        if pts.ndim != 2 or pts.shape[1] < 3:
            raise DataError(f"<keyframe {self.id}>", f"points must be (N, 3+), got {pts.shape}")
        if pts.shape[1] == 3:
            pts = np.concatenate([pts, np.zeros((len(pts), 1), pts.dtype)], axis=1)
        return pts


class KeyframeRule:
    """Whether a pose is far enough from the previous keyframe to start a new one.

    Args:
        distance_m: translation since the last keyframe that triggers a new one (metres).
        rotation_deg: rotation since the last keyframe that triggers a new one (degrees);
            None: distance only.
    """

    def __init__(self, distance_m: float = 2.0, rotation_deg: float | None = 15.0):
        self.distance_m = float(distance_m)
        self.rotation_rad = None if rotation_deg is None else float(np.radians(rotation_deg))

    def is_new(self, last: np.ndarray | None, pose: np.ndarray) -> bool:
        """Whether ``pose`` (world_T_lidar) starts a keyframe after the keyframe at ``last``."""
        if last is None:
            return True
        rel = relative(last, pose)
        if np.linalg.norm(rel[:3, 3]) >= self.distance_m:
            return True
        return self.rotation_rad is not None and rotation_angle(rel[:3, :3]) >= self.rotation_rad

    def select(self, poses: np.ndarray) -> list[int]:
        """Indices of the keyframes along ``poses`` ``(T, 4, 4)`` world_T_lidar."""
        keep: list[int] = []
        for i, pose in enumerate(np.asarray(poses)):
            if self.is_new(poses[keep[-1]] if keep else None, pose):
                keep.append(i)
        return keep


def merge_local_map(
    keyframe_pose: np.ndarray,
    poses: Sequence[np.ndarray],
    clouds: Sequence[np.ndarray],
    voxel_size_m: float | None = None,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Clouds ``(N_i, 3+)`` seen from ``poses`` (world_T_sensor) merged in the keyframe frame.

    Returns the merged cloud (columns after xyz pass through) and, with ``voxel_size_m``, the
    indices it kept of the concatenation (first point per voxel), else None.
    """
    kf_inv = inverse(keyframe_pose)
    parts = []
    for pose, cloud in zip(poses, clouds, strict=True):
        kf_T_sensor = kf_inv @ pose
        out = np.array(cloud, copy=True)
        out[:, :3] = (
            np.asarray(cloud)[:, :3].astype(np.float64) @ kf_T_sensor[:3, :3].T + kf_T_sensor[:3, 3]
        ).astype(out.dtype)
        parts.append(out)
    merged = np.concatenate(parts)
    if voxel_size_m is None:
        return merged, None
    keep = voxel_downsample_indices(merged, voxel_size_m, rng)
    return merged[keep], keep


@dataclass
class _Buffered:
    frame_index: int
    sweep_pose: np.ndarray
    points: np.ndarray  # float32 (M, 4) deskewed, in the sweep frame
    labels: np.ndarray | None


class KeyframeBuilder:
    """Selects keyframes from the odometry stream and assembles their local maps.

    Args:
        distance_m: translation since the last keyframe that triggers a new one (metres).
        rotation_deg: rotation since the last keyframe that triggers a new one (degrees).
        local_map: build local maps (and keep the keyframe scan); off for bare odometry.
        voxel_size_m: voxel size of the local-map downsampling (metres).
    """

    def __init__(
        self,
        distance_m: float = 2.0,
        rotation_deg: float = 15.0,
        local_map: bool = True,
        voxel_size_m: float = 0.2,
    ):
        self.rule = KeyframeRule(distance_m, rotation_deg)
        self.build_local_maps = bool(local_map)
        self.voxel_size_m = float(voxel_size_m)
        self.keyframes: list[Keyframe] = []
        self._buffer: list[_Buffered] = []

    def is_keyframe(self, pose: np.ndarray) -> bool:
        """Whether a frame at ``pose`` (world_T_lidar) is far enough from the last keyframe."""
        return self.rule.is_new(self.keyframes[-1].pose if self.keyframes else None, pose)

    def add(
        self,
        frame_index: int,
        time: float,
        pose: np.ndarray,
        sweep_pose: np.ndarray | None = None,
        deskewed: np.ndarray | None = None,
        intensity: np.ndarray | None = None,
        labels: np.ndarray | None = None,
    ) -> Keyframe | None:
        """Feed one registered frame; returns the new :class:`Keyframe` when one is taken.

        ``deskewed`` (``(M, 3)``, in the frame of ``sweep_pose``), ``intensity`` and ``labels``
        (``(M,)``) are buffered until the next keyframe when local maps are on.
        """
        if self.build_local_maps and deskewed is not None:
            points = np.empty((len(deskewed), 4), dtype=np.float32)
            points[:, :3] = deskewed
            points[:, 3] = 0.0 if intensity is None else intensity
            sweep = np.asarray(sweep_pose if sweep_pose is not None else pose)
            self._buffer.append(_Buffered(frame_index, sweep, points, labels))
        if not self.is_keyframe(pose):
            return None
        keyframe = Keyframe(len(self.keyframes), frame_index, float(time), np.array(pose))
        if self.build_local_maps:
            self._assemble(keyframe)
        self.keyframes.append(keyframe)
        return keyframe

    def _assemble(self, keyframe: Keyframe) -> None:
        buffered, self._buffer = self._buffer, []
        keyframe.source_frames = [item.frame_index for item in buffered]
        if not buffered:
            keyframe.local_map = np.zeros((0, 4), dtype=np.float32)
            return
        merged, _ = merge_local_map(
            keyframe.pose, [b.sweep_pose for b in buffered], [b.points for b in buffered]
        )
        offsets = np.cumsum([0] + [len(b.points) for b in buffered])
        for item, start, stop in zip(buffered, offsets[:-1], offsets[1:], strict=True):
            if item.frame_index == keyframe.frame_index:
                keyframe.scan = merged[start:stop].copy()
        keep = voxel_downsample_indices(merged, self.voxel_size_m)
        keyframe.local_map = merged[keep]
        if all(b.labels is not None for b in buffered):
            keyframe.local_map_labels = np.concatenate([b.labels for b in buffered])[keep]


def keyframe_windows(
    poses: np.ndarray, distance_m: float = 2.0, rotation_deg: float = 15.0
) -> list[tuple[int, int]]:
    """``(first, last)`` frame indices of every keyframe's local map under the keyframe rule
    applied to ``poses`` ``(T, 4, 4)`` world_T_lidar: keyframe ``last`` owns the scans
    ``first .. last`` (those since the previous keyframe). Lets the denoising data and
    evaluation build local maps exactly as the pipeline does."""
    keys = KeyframeRule(distance_m, rotation_deg).select(poses)
    return [(previous + 1, last) for previous, last in zip([-1, *keys[:-1]], keys, strict=True)]


def select_keyframes(
    poses: np.ndarray, min_distance: float = 1.0, every: int | None = None
) -> np.ndarray:
    """Indices of keyframes along a trajectory ``(T, 4, 4)``: every ``every``-th frame, else
    the keyframe rule by distance alone (a new keyframe each ``min_distance`` metres)."""
    if every is not None and every > 0:
        return np.arange(0, len(poses), int(every))
    return np.asarray(KeyframeRule(min_distance, None).select(poses), dtype=np.int64)
