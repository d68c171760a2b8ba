"""Keyframe cloud -> LC-Net input (range image or downsampled points), shared by training
(:mod:`dlc.data.loop_pairs`) and the detector (:mod:`dlc.loop.lcnet`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from dlc.errors import ConfigError
from dlc.loop.range_image import RangeProjection, projection_from_sensor
from dlc.models.lc_net import LCNetConfig


def network_projection(
    sensor: Mapping[str, Any] | str | None,
    model_cfg: LCNetConfig,
    sample_points: np.ndarray | None = None,
) -> RangeProjection:
    """The network's range-image grid: the sensor's vertical field of view, the model's
    ``rows x cols``, ``max_range`` and ``pixel_return``."""
    base = projection_from_sensor(sensor, sample_points, cols=model_cfg.cols, rows=model_cfg.rows)
    return replace(base, rows=model_cfg.rows, cols=model_cfg.cols, max_range=model_cfg.max_range,
                   pixel_return=model_cfg.pixel_return)  # fmt: skip


def downsample_points(
    points: np.ndarray, n: int, voxel: float = 0.4, max_range: float = 80.0, seed: int = 0
) -> np.ndarray:
    """``float32 (n, 4)``: one point per ``voxel`` metre cell, then a random subset of ``n``
    (zero rows pad when fewer)."""
    pts = np.asarray(points, dtype=np.float32)
    if pts.shape[1] == 3:
        pts = np.concatenate([pts, np.zeros((len(pts), 1), np.float32)], 1)
    r = np.linalg.norm(pts[:, :3], axis=1)
    pts = pts[(r > 0.5) & (r < max_range)]
    if len(pts) == 0:
        return np.zeros((n, 4), np.float32)
    keys = np.floor(pts[:, :3] / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    pts = pts[np.sort(first)]
    if len(pts) > n:
        pts = pts[np.random.default_rng(seed).choice(len(pts), n, replace=False)]
    out = np.zeros((n, 4), np.float32)
    out[: len(pts)] = pts
    if out[:, 3].max() > 1.5:
        out[:, 3] /= 255.0
    return out


class Preprocessor:
    """Points ``(N, 4)`` (sensor frame) -> the model's input ``float32`` array.

    ``encoder=range``: ``(C, rows, cols)`` with the model's channels; ``encoder=point``:
    ``(num_points, 4)``.
    """

    def __init__(self, model_cfg: LCNetConfig, projection: RangeProjection):
        self.cfg = model_cfg
        self.projection = projection
        if model_cfg.encoder == "range" and projection.shape != (model_cfg.rows, model_cfg.cols):
            raise ConfigError(
                f"range image {projection.shape} does not match the model's "
                f"{(model_cfg.rows, model_cfg.cols)}"
            )

    def __call__(self, points: np.ndarray) -> np.ndarray:
        if self.cfg.encoder == "range":
            return self.projection.image(points, tuple(self.cfg.channels))
        return downsample_points(points, self.cfg.num_points, max_range=self.cfg.max_range)

    @staticmethod
    def rotate_input(x: np.ndarray, encoder: str, shift_cols: int, cols: int) -> np.ndarray:
        """Yaw-rotate one input by ``shift_cols * 360 / cols`` degrees (roll or rotation)."""
        if encoder == "range":
            return np.roll(x, shift_cols, axis=-1)
        yaw = 2 * np.pi * shift_cols / cols
        c, s = np.cos(yaw), np.sin(yaw)
        out = x.copy()
        out[:, 0] = c * x[:, 0] - s * x[:, 1]
        out[:, 1] = s * x[:, 0] + c * x[:, 1]
        return out
