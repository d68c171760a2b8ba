"""LiDAR scan patterns: ray directions (sensor frame) and firing times for one sweep.

Rays are in firing order. For both sensor types ray ``k`` belongs to firing step
``k // rows`` and beam ``k % rows``; all beams of one step fire at the same time.
Sensor frame: x forward, y left, z up (KITTI velodyne).

- ``spinning`` (hdl64, vlp16): ``rows`` beams at elevations evenly spaced from ``fov_up_deg`` to
  ``fov_down_deg``; ``columns`` azimuth steps per revolution. The sweep starts behind the sensor
  (azimuth +180 deg) and turns clockwise seen from above (azimuth decreasing), like a Velodyne.
  With ``azimuth_jitter`` each sweep starts at a random fraction of a column (real sensors do
  not sample the same azimuths every turn).
- ``rosette`` (livox_avia): ``rows`` beams each drawing a non-repetitive rosette (two
  counter-rotating Risley prisms at ``rosette_hz``), ``columns`` samples per beam per sweep,
  horizontal extent ``fov_h_deg`` and vertical ``fov_up_deg..fov_down_deg`` around +x. The pattern
  depends on absolute time, so it never repeats from one sweep to the next.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlc.errors import ConfigError


@dataclass
class Sweep:
    """Ray directions ``(N, 3)`` (unit, sensor frame), firing times ``(N,)`` (s from the sweep
    start), and ``neighbors`` ``(N, 2)``: previous/next ray of the same beam (for depth edges)."""

    directions: np.ndarray
    times: np.ndarray
    neighbors: np.ndarray
    rows: int
    columns: int


def _unit(az: np.ndarray, el: np.ndarray) -> np.ndarray:
    az, el = np.broadcast_arrays(az, el)
    ce = np.cos(el)
    return np.stack([ce * np.cos(az), ce * np.sin(az), np.sin(el)], -1)


class Sensor:
    """A scan pattern built from a ``configs/sensor/*.yaml`` mapping."""

    def __init__(self, cfg: dict):
        self.cfg = dict(cfg)
        self.name = str(cfg["name"])
        self.type = str(cfg["type"])
        if self.type not in ("spinning", "rosette"):
            raise ConfigError(f"sensor.type must be spinning or rosette, got {self.type!r}")
        self.rows = int(cfg["rows"])
        self.columns = int(cfg["columns"])
        self.rate_hz = float(cfg["rate_hz"])
        self.period = 1.0 / self.rate_hz
        self.min_range = float(cfg["min_range_m"])
        self.max_range = float(cfg["max_range_m"])
        self.range_sigma = float(cfg["range_sigma_m"])  # m, 1-sigma range noise
        self.intensity_sigma = float(cfg["intensity_sigma"])  # 1-sigma, intensity in [0, 1]
        up, down = np.deg2rad(float(cfg["fov_up_deg"])), np.deg2rad(float(cfg["fov_down_deg"]))
        if self.type == "spinning":
            self.elevations = np.linspace(up, down, self.rows)
        else:
            self.fov_h = np.deg2rad(float(cfg["fov_h_deg"]))
            self.el_centre, self.el_half = (up + down) / 2, (up - down) / 2
            self.f1, self.f2 = (float(v) for v in cfg.get("rosette_hz", (73.1, -49.7)))
        n = self.rows * self.columns
        k = np.arange(n)
        step, beam = k // self.rows, k % self.rows
        prev = ((step - 1) % self.columns) * self.rows + beam
        nxt = ((step + 1) % self.columns) * self.rows + beam
        if self.type == "rosette":  # the pattern does not wrap around
            prev = np.where(step == 0, k, prev)
            nxt = np.where(step == self.columns - 1, k, nxt)
        self.neighbors = np.stack([prev, nxt], 1)
        self._step_times = np.arange(self.columns) / self.columns * self.period

    @property
    def num_rays(self) -> int:
        return self.rows * self.columns

    def sweep(self, start_time: float, rng: np.random.Generator) -> Sweep:
        """Rays of the sweep that starts at absolute time ``start_time`` (s)."""
        t_step = self._step_times
        if self.type == "spinning":
            offset = rng.random() if self.cfg.get("azimuth_jitter", True) else 0.0
            az = np.pi - 2 * np.pi * (np.arange(self.columns) + offset) / self.columns
            d = _unit(az[:, None], self.elevations[None, :])
        else:
            tau = start_time + t_step[:, None]
            phase = 2 * np.pi * np.arange(self.rows)[None, :] / self.rows
            w1, w2 = 2 * np.pi * self.f1, 2 * np.pi * self.f2
            u = 0.5 * (np.cos(w1 * tau + phase) + np.cos(w2 * tau - phase))
            v = 0.5 * (np.sin(w1 * tau + phase) + np.sin(w2 * tau - phase))
            d = _unit(u * self.fov_h / 2, self.el_centre + v * self.el_half)
        times = np.repeat(t_step, self.rows)
        return Sweep(d.reshape(-1, 3), times, self.neighbors, self.rows, self.columns)
