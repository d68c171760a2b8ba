"""Keyframes and their local maps (what Denoise-Net and LC-Net consume).

A new keyframe is taken when the LiDAR has moved ``distance_m`` or turned ``rotation_deg``
since the previous one (the first frame is always a keyframe). Keyframe ``k`` owns the
**local map** built from the scans since the previous keyframe (frames
``prev.frame_index + 1 .. k.frame_index``, its own scan included), deskewed, expressed in the
keyframe's LiDAR frame and voxel-downsampled (first point per voxel, so intensities and
labels stay those of real returns).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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
    """

    id: int
    frame_index: int
    time: float
    pose: np.ndarray
    scan: np.ndarray | None = None
    local_map: np.ndarray | None = None
    local_map_labels: np.ndarray | None = None
    source_frames: list[int] = field(default_factory=list)


@dataclass
class _Buffered:
    frame_index: int
    sweep_pose: np.ndarray
    points: np.ndarray  # float32 (M, 4) deskewed, in the sweep frame
    labels: np.ndarray | None


class KeyframeBuilder:
    """Selects keyframes from the odometry stream and assembles their local maps.

    Args:
        distance_m: translation since the last keyframe that triggers a new one.
        rotation_deg: rotation since the last keyframe that triggers a new one.
        local_map: build local maps (and keep the keyframe scan); off for bare odometry.
        voxel_size_m: voxel size of the local-map downsampling.
    """

    def __init__(
        self,
        distance_m: float = 2.0,
        rotation_deg: float = 15.0,
        local_map: bool = True,
        voxel_size_m: float = 0.2,
    ):
        self.distance_m = float(distance_m)
        self.rotation_rad = float(np.radians(rotation_deg))
        self.build_local_maps = bool(local_map)
        self.voxel_size_m = float(voxel_size_m)
        self.keyframes: list[Keyframe] = []
        self._buffer: list[_Buffered] = []

    def is_keyframe(self, pose: np.ndarray) -> bool:
        """Whether a frame at ``pose`` (world_T_lidar) is far enough from the last keyframe."""
        if not self.keyframes:
            return True
        rel = relative(self.keyframes[-1].pose, pose)
        return bool(
            np.linalg.norm(rel[:3, 3]) >= self.distance_m
            or rotation_angle(rel[:3, :3]) >= self.rotation_rad
        )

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
            self._buffer.append(
                _Buffered(
                    frame_index,
                    np.asarray(sweep_pose if sweep_pose is not None else pose),
                    points,
                    labels,
                )
            )
        if not self.is_keyframe(pose):
            return None
        keyframe = Keyframe(len(self.keyframes), frame_index, float(time), np.array(pose))
        if self.build_local_maps:
            self._assemble(keyframe)
        self.keyframes.append(keyframe)
        return keyframe

    def _assemble(self, keyframe: Keyframe) -> None:
        world_T_kf_inv = inverse(keyframe.pose)
        clouds, labels = [], []
        for item in self._buffer:
            kf_T_sweep = world_T_kf_inv @ item.sweep_pose
            cloud = item.points.copy()
            cloud[:, :3] = (
                item.points[:, :3].astype(np.float64) @ kf_T_sweep[:3, :3].T + kf_T_sweep[:3, 3]
            )
            clouds.append(cloud)
            labels.append(item.labels)
            if item.frame_index == keyframe.frame_index:
                keyframe.scan = cloud
        keyframe.source_frames = [item.frame_index for item in self._buffer]
        self._buffer = []
        if not clouds:
            keyframe.local_map = np.zeros((0, 4), dtype=np.float32)
            return
        merged = np.concatenate(clouds)
        keep = voxel_downsample_indices(merged, self.voxel_size_m)
        keyframe.local_map = merged[keep]
        if all(lab is not None for lab in labels):
            keyframe.local_map_labels = np.concatenate(labels)[keep]


def keyframe_windows(
    poses: np.ndarray, distance_m: float = 2.0, rotation_deg: float = 15.0
) -> list[tuple[int, int]]:
    """``(first, last)`` frame indices of every keyframe's local map under the
    :class:`KeyframeBuilder` rule applied to ``poses`` ``(T, 4, 4)`` world_T_lidar: keyframe
    ``last`` owns the scans ``first .. last`` (those since the previous keyframe). Lets the
    denoising data and evaluation build local maps exactly as the pipeline does."""
    builder = KeyframeBuilder(distance_m, rotation_deg, local_map=False)
    windows, previous = [], -1
    for i, pose in enumerate(np.asarray(poses)):
        if builder.add(i, 0.0, pose) is not None:
            windows.append((previous + 1, i))
            previous = i
    return windows
