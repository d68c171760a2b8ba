"""One simulated LiDAR frame: cast the sweep, apply the noise models, return noisy + clean."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlc.geometry.se3 import inverse
from dlc.io.labels import CLEAN, GHOST, MIXED, OUTLIER, WEATHER
from dlc.sim import materials as mat
from dlc.sim import noise as nz
from dlc.sim.raycast import RayCaster
from dlc.sim.sensors import Sensor, Sweep
from dlc.sim.trajectory import Trajectory

EPS = 2e-3  # m, offset of secondary rays from the surface they start on


@dataclass
class Scan:
    """A frame in the sensor frame at the frame time (scan start).

    ``points`` float32 (N, 4), ``labels`` uint32 (N,), ``timestamps`` float64 (N,) s from the
    frame time; ``clean`` float32 (M >= N, 4): row i < N is the noise-free first-surface return of
    the ray behind ``points[i]``; rows N.. are the rays that hit but returned nothing.
    ``origins`` float64 (N, 3): where each ray left the sensor (scan frame; 0 without distortion).
    """

    points: np.ndarray
    labels: np.ndarray
    timestamps: np.ndarray
    clean: np.ndarray
    origins: np.ndarray


def ray_poses(traj: Trajectory, frame_time: float, sweep_times: np.ndarray, columns: int,
              rows: int, distortion: bool) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """World poses of the sensor per firing step ``(columns, 4, 4)`` and at the frame time."""
    frame_pose = traj.poses(np.array([frame_time]))[0]
    if not distortion:
        return np.broadcast_to(frame_pose, (columns, 4, 4)), frame_pose
    return traj.poses(frame_time + sweep_times[::rows]), frame_pose


@dataclass
class Primary:
    """The primary rays of one sweep and their first-surface hits (noise-free).

    Per ray ``(n,)``: world-frame ``origins``/``directions`` (m, unit), hit range ``t`` (m, inf on
    a miss), triangle ``prim`` and unit ``normal``; ``hit`` within the sensor's range limits;
    ``r_clean`` (m, inf where no hit), ``material`` (uint32), ``cos_inc`` (|cos| of the incidence
    angle), ``i_clean`` (noise-free intensity, 0 where no hit). ``l2s_r``/``l2s_t``: rotation and
    translation from the sensor frame at the ray's firing time to the scan frame (frame time).
    """

    sweep: Sweep
    origins: np.ndarray
    directions: np.ndarray
    t: np.ndarray
    prim: np.ndarray
    normal: np.ndarray
    hit: np.ndarray
    r_clean: np.ndarray
    material: np.ndarray
    cos_inc: np.ndarray
    i_clean: np.ndarray
    l2s_r: np.ndarray
    l2s_t: np.ndarray

    def to_scan(self, ranges: np.ndarray, sel: np.ndarray) -> np.ndarray:
        """Scan-frame points (m) of rays ``sel`` at ``ranges[sel]`` along their directions."""
        p_local = self.sweep.directions[sel] * ranges[sel, None]
        return np.einsum("nij,nj->ni", self.l2s_r[sel], p_local) + self.l2s_t[sel]


@dataclass
class Returns:
    """The noisy return of every ray, edited in place by the noise models: range ``r`` (m),
    intensity ``i``, noise ``label``, ``effect`` (dlc.sim.noise.EFFECTS) and ``valid``."""

    r: np.ndarray
    i: np.ndarray
    label: np.ndarray
    effect: np.ndarray
    valid: np.ndarray


def cast_primary(caster: RayCaster, traj: Trajectory, sensor: Sensor, frame_time: float,
                 rng: np.random.Generator, distortion: bool) -> Primary:  # fmt: skip
    """Draw the sweep starting at ``frame_time`` (s) and cast its rays from the per-step poses."""
    sweep = sensor.sweep(frame_time, rng)
    rows = sweep.rows
    step_poses, frame_pose = ray_poses(traj, frame_time, sweep.times, sweep.columns, rows,
                                       distortion)  # fmt: skip
    rot = np.repeat(step_poses[:, :3, :3], rows, axis=0)
    org = np.repeat(step_poses[:, :3, 3], rows, axis=0)
    d_world = np.einsum("nij,nj->ni", rot, sweep.directions)
    t, prim, normal = caster.cast(org, d_world)
    hit = np.isfinite(t) & (t >= sensor.min_range) & (t <= sensor.max_range)
    r_clean = np.where(hit, t, np.inf)
    tri = np.where(hit, prim, 0)
    material = np.where(hit, caster.materials[tri], 0).astype(np.uint32)
    albedo = caster.reflectivity[tri].astype(np.float64)
    cos_inc = np.abs(np.sum(d_world * normal, axis=1))
    i_clean = np.where(hit, nz.intensity(albedo, cos_inc, np.where(hit, t, 0.0)), 0.0)
    local_to_scan = inverse(frame_pose)[None] @ step_poses  # (columns, 4, 4)
    l2s_r = np.repeat(local_to_scan[:, :3, :3], rows, axis=0)
    l2s_t = np.repeat(local_to_scan[:, :3, 3], rows, axis=0)
    return Primary(sweep, org, d_world, t, prim, normal, hit, r_clean, material, cos_inc,
                   i_clean, l2s_r, l2s_t)  # fmt: skip


def _glass_secondary(caster: RayCaster, sensor: Sensor, p: Primary, ret: Returns, idx: np.ndarray,
                     kind: int, gain: float) -> None:  # fmt: skip
    """Cast the reflected (``nz.REFLECT``) or transmitted rays of glass hits ``idx``; their hits
    become ghosts at the total path length, the rest are lost."""
    p_hit = p.origins[idx] + p.directions[idx] * p.t[idx, None]
    if kind == nz.REFLECT:
        d2 = nz.reflect(p.directions[idx], p.normal[idx])
        o2 = p_hit - p.directions[idx] * EPS
    else:
        d2 = p.directions[idx]
        o2 = p_hit + d2 * EPS
    t2, prim2, n2 = caster.cast(o2, d2)
    total = p.t[idx] + t2 + (EPS if kind == nz.TRANSMIT else -EPS)
    ok = np.isfinite(t2) & (total <= sensor.max_range)
    good = idx[ok]
    ret.valid[idx[~ok]] = False
    ret.r[good] = total[ok]
    alb2 = caster.reflectivity[prim2[ok]].astype(np.float64)
    ret.i[good] = gain * nz.intensity(alb2, np.sum(d2[ok] * n2[ok], axis=1), total[ok])
    ret.label[good] = GHOST
    ret.effect[good] = kind


def _glass(caster: RayCaster, sensor: Sensor, p: Primary, ret: Returns, gcfg: dict,
           u_glass: np.ndarray, u_glass2: np.ndarray) -> np.ndarray:  # fmt: skip
    """Glass: reflect, transmit, echo from the surface, or lose each glass hit; returns the mask
    of the rays whose first surface is glass."""
    glass = p.hit & (p.material == mat.GLASS)
    p_ref = nz.glass_reflect_prob(p.cos_inc, gcfg)
    do_ref = glass & (u_glass < p_ref)
    rest = glass & ~do_ref
    do_tr = rest & (u_glass2 < gcfg["transmit"])
    do_surf = rest & ~do_tr & (u_glass2 < gcfg["transmit"] + gcfg["surface"])
    ret.valid &= ~(rest & ~do_tr & ~do_surf)
    ret.effect[do_surf] = nz.GLASS_ECHO
    for mask, kind, gain in ((do_ref, nz.REFLECT, gcfg["ghost_gain"]),
                             (do_tr, nz.TRANSMIT, gcfg["transmit_gain"])):  # fmt: skip
        idx = np.flatnonzero(mask)
        if len(idx):
            _glass_secondary(caster, sensor, p, ret, idx, kind, gain)
    return glass


def _mixed(p: Primary, ret: Returns, mcfg: dict, glass: np.ndarray, u_mixed: np.ndarray,
           u_frac: np.ndarray) -> None:  # fmt: skip
    """Mixed pixels at depth edges: a clean return pulled towards its neighbour's range."""
    partner = nz.depth_edge_partner(p.r_clean, p.sweep.neighbors, mcfg["edge_threshold_m"],
                                    mcfg["edge_relative"])  # fmt: skip
    cand = ret.valid & (ret.label == CLEAN) & ~glass & (partner >= 0) & (u_mixed < mcfg["prob"])
    idx = np.flatnonzero(cand)
    lo, hi = mcfg["fraction"]
    frac = lo + (hi - lo) * u_frac[idx]
    r_clean, i_clean = p.r_clean, p.i_clean
    ret.r[idx] = r_clean[idx] + frac * (r_clean[partner[idx]] - r_clean[idx])
    ret.i[idx] = (1 - frac) * i_clean[idx] + frac * i_clean[partner[idx]]
    ret.label[idx] = MIXED
    ret.effect[idx] = nz.MIXED_FX


def _outliers(p: Primary, ret: Returns, sensor: Sensor, prob: float, u_out: np.ndarray,
              u_out_r: np.ndarray) -> None:  # fmt: skip
    """Spurious outliers: replace a clean return by one in front of the true surface."""
    cand = ret.valid & (ret.label == CLEAN) & (ret.effect == nz.NONE) & (u_out < prob)
    idx = np.flatnonzero(cand)
    ret.r[idx] = sensor.min_range + u_out_r[idx] * (p.r_clean[idx] - sensor.min_range)
    ret.i[idx] = 0.05 + 0.2 * u_out_r[idx]
    ret.label[idx] = OUTLIER
    ret.effect[idx] = nz.OUTLIER_FX


def _weather(p: Primary, ret: Returns, sensor: Sensor, wcfg: dict,
             rng: np.random.Generator) -> None:  # fmt: skip
    """Falling particles (snow, rain): a near-range return of low reflectance replaces the
    surface's return on a random share ``rate`` of the rays that hit (module docstring)."""
    n = len(ret.r)
    u_hit, u_int = rng.random((2, n))
    r_particle = sensor.min_range + rng.exponential(float(wcfg["range_scale_m"]), n)
    cand = (ret.valid & p.hit & (u_hit < float(wcfg["rate"])) & (r_particle < ret.r)
            & (r_particle <= float(wcfg["max_range_m"])))  # fmt: skip
    idx = np.flatnonzero(cand)
    lo, hi = wcfg["intensity"]
    ret.r[idx] = r_particle[idx]
    ret.i[idx] = lo + (hi - lo) * u_int[idx]
    ret.label[idx] = WEATHER
    ret.effect[idx] = nz.WEATHER_FX


def _dropout_and_jitter(p: Primary, ret: Returns, sensor: Sensor, noise: dict, u_drop: np.ndarray,
                        g_noise: np.ndarray, i_noise: np.ndarray) -> None:  # fmt: skip
    """Dropout (more likely at low intensity), then Gaussian range and intensity noise."""
    dcfg = noise["dropout"]
    p_drop = dcfg["prob"] + dcfg["low_intensity_prob"] * (ret.i < dcfg["low_intensity"])
    ret.valid &= ~(u_drop < p_drop)
    sigma = sensor.range_sigma + noise["foliage_extra_sigma_m"] * (p.material == mat.FOLIAGE)
    noisy_sel = ret.valid & (ret.label != OUTLIER)
    r_noisy = np.where(noisy_sel, ret.r + sigma * g_noise, ret.r)
    ret.r = np.maximum(r_noisy, 0.05)
    ret.i = np.clip(ret.i + sensor.intensity_sigma * i_noise, 0, 1)


def _bare_scan(p: Primary) -> Scan:
    """The clean scan: every primary hit, labelled clean with its material."""
    sel = np.flatnonzero(p.hit)
    pts = np.column_stack([p.to_scan(p.r_clean, sel), p.i_clean[sel]]).astype(np.float32)
    labels = (p.material[sel] << 16).astype(np.uint32)
    return Scan(pts, labels, p.sweep.times[sel], pts.copy(), p.l2s_t[sel])


def _noisy_scan(p: Primary, ret: Returns) -> Scan:
    """The valid noisy returns, and clean/ rows for them followed by the lost hits."""
    sel = np.flatnonzero(ret.valid)
    lost = np.flatnonzero(p.hit & ~ret.valid)
    pts = np.column_stack([p.to_scan(ret.r, sel), ret.i[sel]]).astype(np.float32)
    clean_sel = np.concatenate([sel, lost])
    clean = np.column_stack([p.to_scan(p.r_clean, clean_sel), p.i_clean[clean_sel]])
    labels = (ret.label[sel] | (p.material[sel] << 16) | (ret.effect[sel] << 24)).astype(np.uint32)
    return Scan(pts, labels, p.sweep.times[sel].astype(np.float64), clean.astype(np.float32),
                p.l2s_t[sel])  # fmt: skip


def simulate_scan(caster: RayCaster, traj: Trajectory, sensor: Sensor, noise: dict,
                  frame_time: float, rng: np.random.Generator, distortion: bool = True,
                  bare: bool = False) -> Scan:  # fmt: skip
    """Simulate the sweep starting at ``frame_time`` (s); ``noise`` is a merged noise config.

    ``bare=True`` only casts the primary rays and returns the clean scan (benchmark baseline).
    The noise models run in order: glass, mixed pixels, outliers, weather, dropout,
    range/intensity noise.
    """
    p = cast_primary(caster, traj, sensor, frame_time, rng, distortion)
    if bare or not noise.get("enabled", True):
        return _bare_scan(p)
    n = len(p.sweep.times)
    # all random draws have fixed shapes, so results do not depend on which branch a ray takes
    u_glass, u_glass2, u_mixed, u_frac = rng.random((4, n))
    u_out, u_out_r, u_drop = rng.random((3, n))
    g_noise = rng.standard_normal(n)
    i_noise = rng.standard_normal(n)
    ret = Returns(p.r_clean.copy(), p.i_clean.copy(), np.full(n, CLEAN, np.uint32),
                  np.full(n, nz.NONE, np.uint32), p.hit.copy())  # fmt: skip
    glass = _glass(caster, sensor, p, ret, noise["glass"], u_glass, u_glass2)
    _mixed(p, ret, noise["mixed"], glass, u_mixed, u_frac)
    _outliers(p, ret, sensor, noise["outlier"]["prob"], u_out, u_out_r)
    if noise.get("weather") and noise["weather"]["rate"] > 0:  # drawn after the rest: clear
        _weather(p, ret, sensor, noise["weather"], rng)  # sequences keep their scans
    _dropout_and_jitter(p, ret, sensor, noise, u_drop, g_noise, i_noise)
    return _noisy_scan(p, ret)
