"""Smooth, vehicle-like trajectories on a world's street grid.

A route is a list of grid nodes ``[[i, j], ...]``. It is turned into a path of straight legs and
circular fillets (radius ``turn_radius_m``) driven ``lane_offset_m`` to the right of the street
centre line (so opposite-direction revisits are one lane apart, as on a real road). A speed profile
respects ``speed_mps`` (varied per leg), the yaw-rate limit ``max_yaw_rate_dps``, the lateral and
longitudinal acceleration limits, and is smoothed so that accelerations are continuous. Pitch and
roll follow the accelerations (suspension) plus small bumps.

Everything is sampled on a fine time grid (``dt = 2 ms``); poses at any time interpolate it.
Frame: the world (mesh) frame, z up, ground at 0; the LiDAR sits ``sensor_height_m`` above ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d, minimum_filter1d

from dlc.errors import ConfigError
from dlc.sim.worlds.base import StreetGrid

FINE_DT = 0.002
GRAVITY = 9.81

DRIVE_DEFAULTS = {
    "speed_mps": 9.0,
    "speed_jitter": 0.12,
    "lane_offset_m": 1.8,
    "turn_radius_m": 9.0,
    "max_yaw_rate_dps": 35.0,
    "max_lat_acc_mps2": 2.5,
    "max_long_acc_mps2": 1.2,
    "sensor_height_m": 1.73,
    "pitch_per_acc": 0.008,
    "roll_per_acc": 0.01,
    "bump_rad": 0.002,
}


# ----------------------------------------------------------------------------- routes
def random_route(grid: StreetGrid, rng: np.random.Generator, start=None, heading=None,
                 min_edges: int = 8) -> list[list[int]]:  # fmt: skip
    """Random walk over the grid without U-turns (straight 50 %, left/right 25 % each)."""
    nx, ny = grid.shape
    if start is None:
        start = [int(rng.integers(0, nx)), int(rng.integers(0, ny))]
    route = [[int(start[0]), int(start[1])]]
    dirs = [(1, 0), (0, 1), (-1, 0), (0, -1)]
    d = dirs.index(tuple(heading)) if heading is not None else int(rng.integers(0, 4))
    for _ in range(min_edges):
        i, j = route[-1]
        options, weights = [], []
        for turn, w in ((0, 0.5), (1, 0.25), (3, 0.25)):
            dd = (d + turn) % 4
            ni, nj = i + dirs[dd][0], j + dirs[dd][1]
            if 0 <= ni < nx and 0 <= nj < ny:
                options.append(dd)
                weights.append(w)
        if not options:  # dead end (only in 1-wide grids): turn around
            options, weights = [(d + 2) % 4], [1.0]
        weights = np.asarray(weights) / np.sum(weights)
        d = options[int(rng.choice(len(options), p=weights))]
        route.append([int(i + dirs[d][0]), int(j + dirs[d][1])])
    return route


def _expand_route(grid: StreetGrid, route) -> np.ndarray:
    """Grid nodes -> unit-step node list (L-shaped legs where two nodes differ in i and j)."""
    nx, ny = grid.shape
    out = [tuple(route[0])]
    for node in route[1:]:
        i, j = out[-1]
        ti, tj = int(node[0]), int(node[1])
        if not (0 <= ti < nx and 0 <= tj < ny):
            raise ConfigError(f"route node {node} is outside the {nx}x{ny} street grid")
        while i != ti:
            i += 1 if ti > i else -1
            out.append((i, j))
        while j != tj:
            j += 1 if tj > j else -1
            out.append((i, j))
    return np.array(out)


# ----------------------------------------------------------------------------- path geometry
@dataclass
class Path:
    """Constant-curvature pieces: start arc length ``s0``, ``length``, start point ``p0`` (2-D),
    start heading ``th0`` (rad), curvature ``k`` (1/m, > 0 turns left) and the leg index."""

    s0: np.ndarray
    length: np.ndarray
    p0: np.ndarray
    th0: np.ndarray
    k: np.ndarray
    leg: np.ndarray

    @property
    def total(self) -> float:
        return float(self.s0[-1] + self.length[-1])

    def eval(self, s: np.ndarray):
        """Position (N, 2), heading (N,), curvature (N,), leg (N,) at arc lengths ``s``."""
        idx = np.clip(np.searchsorted(self.s0, s, side="right") - 1, 0, len(self.s0) - 1)
        ds = s - self.s0[idx]
        k, th0, p0 = self.k[idx], self.th0[idx], self.p0[idx]
        th = th0 + k * ds
        straight = np.abs(k) < 1e-12
        ks = np.where(straight, 1.0, k)
        px = np.where(
            straight, p0[:, 0] + ds * np.cos(th0), p0[:, 0] + (np.sin(th) - np.sin(th0)) / ks
        )
        py = np.where(
            straight, p0[:, 1] + ds * np.sin(th0), p0[:, 1] - (np.cos(th) - np.cos(th0)) / ks
        )
        return np.stack([px, py], 1), th, k, self.leg[idx]


def build_path(points: np.ndarray, lane_offset: float, radius: float) -> Path:
    """Path through the 2-D ``points`` (axis-aligned legs), ``lane_offset`` to the right of them.

    Corners are filleted with ``radius`` (shrunk to fit short legs). A reversal of direction is a
    U-turn: a half circle of radius ``lane_offset`` (>= 0.5 m) around the node, turning left from
    one lane into the other (slow, because of the yaw-rate limit)."""
    pts = [points[0]]
    for p in points[1:]:
        if np.linalg.norm(p - pts[-1]) > 1e-9:
            pts.append(p)
    keep = [pts[0]]
    for a, b, c in zip(pts[:-2], pts[1:-1], pts[2:], strict=True):
        u, w = b - a, c - b
        if abs(u[0] * w[1] - u[1] * w[0]) > 1e-9 or np.dot(u, w) < 0:
            keep.append(b)
    keep.append(pts[-1])
    pts = np.array(keep)
    if len(pts) < 2:
        raise ConfigError("route must visit at least two different grid nodes")
    u = np.diff(pts, axis=0)
    u = u / np.linalg.norm(u, axis=1)[:, None]
    right = np.stack([u[:, 1], -u[:, 0]], 1)
    d = max(lane_offset, 0.5)
    n_legs = len(u)
    start = pts[:-1] + d * right  # offset legs
    end = pts[1:] + d * right
    # per interior node: trim of the legs and the arc joining them
    arcs = []
    for k in range(n_legs - 1):
        turn = np.arctan2(u[k, 0] * u[k + 1, 1] - u[k, 1] * u[k + 1, 0], np.dot(u[k], u[k + 1]))
        if np.dot(u[k], u[k + 1]) < -0.99:  # U-turn around the node
            arcs.append((end[k], np.pi, 1.0 / d, 0.0))
            continue
        corner = pts[k + 1] + d * (right[k] + right[k + 1]) / (1.0 + np.dot(right[k], right[k + 1]))
        end[k] = corner
        start[k + 1] = corner
        arcs.append((corner, turn, None, radius))
    seg_len = np.linalg.norm(end - start, axis=1)
    trim_in = np.zeros(n_legs)
    trim_out = np.zeros(n_legs)
    radii = []
    for k, (_, turn, kk, r) in enumerate(arcs):
        if kk is not None:
            radii.append(1.0 / kk)
            continue
        t = np.tan(abs(turn) / 2)
        r = min(r, 0.45 * seg_len[k] / t, 0.45 * seg_len[k + 1] / t)
        radii.append(r)
        trim_in[k] = r * t
        trim_out[k + 1] = r * t
    s0, lens, p0s, th0s, ks, legs = [], [], [], [], [], []
    s = 0.0
    for k in range(n_legs):
        th = np.arctan2(u[k, 1], u[k, 0])
        a = start[k] + u[k] * trim_out[k]
        b = end[k] - u[k] * trim_in[k]
        length = float(np.linalg.norm(b - a))
        s0.append(s), lens.append(length), p0s.append(a), th0s.append(th), ks.append(0.0)
        legs.append(k)
        s += length
        if k < n_legs - 1:
            turn, r = arcs[k][1], radii[k]
            kk = np.sign(turn) / r
            arc = r * abs(turn)
            s0.append(s), lens.append(arc), p0s.append(b), th0s.append(th), ks.append(kk)
            legs.append(k)
            s += arc
    return Path(np.array(s0), np.array(lens), np.array(p0s), np.array(th0s), np.array(ks),
                np.array(legs))  # fmt: skip


# ----------------------------------------------------------------------------- trajectory
@dataclass
class Trajectory:
    """Fine-grid samples (``dt = 2 ms``) of the LiDAR's motion in the world (mesh) frame."""

    t: np.ndarray  # (T,) s
    xyz: np.ndarray  # (T, 3) m
    ypr: np.ndarray  # (T, 3) yaw (unwrapped), pitch, roll, rad (R = Rz(yaw) Ry(pitch) Rx(roll))
    speed: np.ndarray  # (T,) m/s
    route: list  # grid nodes actually driven (after extension)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def _interp(self, times: np.ndarray, arr: np.ndarray) -> np.ndarray:
        times = np.asarray(times, dtype=np.float64)
        f = np.clip(times / FINE_DT, 0, len(self.t) - 1.000001)
        i = f.astype(np.int64)
        w = (f - i)[..., None]
        return arr[i] * (1 - w) + arr[i + 1] * w

    def poses(self, times: np.ndarray) -> np.ndarray:
        """``world_T_lidar`` (N, 4, 4) at ``times`` (s)."""
        times = np.atleast_1d(times)
        p = self._interp(times, self.xyz)
        a = self._interp(times, self.ypr)
        out = np.zeros((len(times), 4, 4))
        out[:, :3, :3] = euler_to_matrix(a[:, 0], a[:, 1], a[:, 2])
        out[:, :3, 3] = p
        out[:, 3, 3] = 1.0
        return out

    def imu(self, rate_hz: float, rng: np.random.Generator, gyro_noise: float, accel_noise: float,
            gyro_bias: float, accel_bias: float, gyro_bias_walk: float,
            accel_bias_walk: float) -> np.ndarray:  # fmt: skip
        """IMU samples ``(M, 7)``: t, wx, wy, wz (rad/s), ax, ay, az (m/s^2), in the LiDAR frame.

        Noise: white noise with the given densities (per sqrt(Hz)), constant initial biases drawn
        with the given sigmas, plus random-walk bias drift (per sqrt(s)). The specific force
        includes gravity (a resting IMU reads +9.81 on z)."""
        step = max(1, int(round(1.0 / (rate_hz * FINE_DT))))
        yaw, pitch, roll = self.ypr.T
        dy, dp, dr = (np.gradient(a, FINE_DT) for a in (yaw, pitch, roll))
        wx = dr - dy * np.sin(pitch)
        wy = dp * np.cos(roll) + dy * np.cos(pitch) * np.sin(roll)
        wz = -dp * np.sin(roll) + dy * np.cos(pitch) * np.cos(roll)
        acc = np.gradient(np.gradient(self.xyz, FINE_DT, axis=0), FINE_DT, axis=0)
        acc[:, 2] += GRAVITY
        rot = euler_to_matrix(yaw, pitch, roll)
        f_body = np.einsum("nji,nj->ni", rot, acc)
        sel = slice(0, None, step)
        t = self.t[sel]
        w = np.stack([wx, wy, wz], 1)[sel]
        f = f_body[sel]
        m, dt = len(t), step * FINE_DT
        bg = rng.normal(0, gyro_bias, 3) + np.cumsum(
            rng.normal(0, gyro_bias_walk * dt**0.5, (m, 3)), 0
        )
        ba = rng.normal(0, accel_bias, 3) + np.cumsum(
            rng.normal(0, accel_bias_walk * dt**0.5, (m, 3)), 0
        )
        w = w + bg + rng.normal(0, gyro_noise / dt**0.5, (m, 3))
        f = f + ba + rng.normal(0, accel_noise / dt**0.5, (m, 3))
        return np.column_stack([t, w, f])


def euler_to_matrix(yaw, pitch, roll) -> np.ndarray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` for arrays of angles (rad) -> (N, 3, 3)."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    r = np.empty(np.shape(yaw) + (3, 3))
    r[..., 0, 0] = cy * cp
    r[..., 0, 1] = cy * sp * sr - sy * cr
    r[..., 0, 2] = cy * sp * cr + sy * sr
    r[..., 1, 0] = sy * cp
    r[..., 1, 1] = sy * sp * sr + cy * cr
    r[..., 1, 2] = sy * sp * cr - cy * sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


def _profile(path: Path, drive: dict, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Speed limit per 0.25 m of arc length -> (s grid, speed) after accel limiting."""
    ds = 0.25
    s = np.arange(0.0, path.total, ds)
    _, _, k, leg = path.eval(s)
    n_legs = int(path.leg.max()) + 1
    jitter = np.random.default_rng([seed, 12]).uniform(-1, 1, n_legs)  # prefix-stable per leg
    cruise = drive["speed_mps"] * (1 + jitter * drive["speed_jitter"])
    v = cruise[leg].astype(np.float64)
    ak = np.abs(k)
    with np.errstate(divide="ignore"):
        v = np.minimum(v, np.deg2rad(drive["max_yaw_rate_dps"]) / ak)
        v = np.minimum(v, np.sqrt(drive["max_lat_acc_mps2"] / ak))
    # reach the curve speed a few metres early: the s(t) smoothing below spreads speed changes
    v = minimum_filter1d(v, size=int(3.0 / ds) | 1, mode="nearest")
    acc = drive["max_long_acc_mps2"]
    # widen the curve limits forward/backward so accelerations are bounded
    for i in range(1, len(v)):
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * acc * ds))
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * acc * ds))
    return s, np.maximum(v, 0.5)


def make_trajectory(grid: StreetGrid, drive: dict, duration_s: float | None, seed: int,
                    route=None) -> Trajectory:  # fmt: skip
    """Trajectory of at least ``duration_s`` seconds following ``route`` (grid nodes); when the
    route is missing or too short it is extended by a seeded random walk without U-turns.
    ``duration_s=None``: exactly as long as it takes to drive ``route`` (``Trajectory.duration``).
    """
    d = {**DRIVE_DEFAULTS, **(drive or {})}
    rng = np.random.default_rng([seed, 11])
    if route is None or len(route) == 0:
        if duration_s is None:
            raise ConfigError("frames: route needs a route")
        route = random_route(grid, rng, min_edges=4)
    route = [list(map(int, n)) for n in route]
    nodes = _expand_route(grid, route)
    while True:
        pts = np.array([grid.node(i, j) for i, j in nodes])
        path = build_path(pts, d["lane_offset_m"], d["turn_radius_m"])
        s_grid, v_grid = _profile(path, d, seed)
        t_grid = np.concatenate(
            [[0.0], np.cumsum(np.diff(s_grid) * 2 / (v_grid[1:] + v_grid[:-1]))]
        )
        if duration_s is None:
            duration_s = float(t_grid[-1]) - 1.0
            break
        if t_grid[-1] >= duration_s + 3.0:
            break
        last = nodes[-1]
        heading = np.sign(nodes[-1] - nodes[-2])
        ext = random_route(grid, rng, start=last, heading=heading, min_edges=6)
        nodes = np.concatenate([nodes, _expand_route(grid, ext)[1:]])
        route = route + ext[1:]
    # fine grid; smooth s(t) so that speed and acceleration are continuous
    t = np.arange(0.0, duration_s + 1.0, FINE_DT)
    pad = 1.5
    tt = np.arange(-pad, duration_s + 1.0 + pad, FINE_DT)
    s_t = np.interp(tt, t_grid, s_grid, left=np.nan)
    s_t = np.where(np.isnan(s_t), v_grid[0] * tt, s_t)  # constant speed before t = 0
    after = tt > t_grid[-1]  # and after the end of the path (straight on)
    s_t[after] = s_grid[-1] + v_grid[-1] * (tt[after] - t_grid[-1])
    s_t = gaussian_filter1d(s_t, sigma=0.3 / FINE_DT, mode="nearest")
    n_pad = int(round(pad / FINE_DT))
    s_t = s_t[n_pad : n_pad + len(t)]
    s_t = s_t - s_t[0] + 1e-6
    xy, th, k, _ = path.eval(s_t)
    speed = np.gradient(s_t, FINE_DT)
    a_long = np.gradient(speed, FINE_DT)
    a_lat = speed**2 * k
    bumps = np.zeros((len(t), 2))
    for c in range(2):
        for _ in range(3):
            f = rng.uniform(0.4, 2.5)
            bumps[:, c] += d["bump_rad"] / 3 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    sig = 0.15 / FINE_DT
    pitch = gaussian_filter1d(-d["pitch_per_acc"] * a_long, sig, mode="nearest") + bumps[:, 0]
    roll = gaussian_filter1d(d["roll_per_acc"] * a_lat, sig, mode="nearest") + bumps[:, 1]
    yaw = gaussian_filter1d(np.unwrap(th), 0.05 / FINE_DT, mode="nearest")
    xyz = np.column_stack([xy, np.full(len(t), d["sensor_height_m"])])
    return Trajectory(t, xyz, np.column_stack([yaw, pitch, roll]), speed, route)
