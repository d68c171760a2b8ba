"""One simulated LiDAR frame: cast the sweep, apply the noise models, return noisy + clean."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dlc.geometry.se3 import inverse
from dlc.io.labels import CLEAN, GHOST, MIXED, OUTLIER
from dlc.sim import materials as mat
from dlc.sim import noise as nz
from dlc.sim.raycast import RayCaster
from dlc.sim.sensors import Sensor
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


def simulate_scan(caster: RayCaster, traj: Trajectory, sensor: Sensor, noise: dict,
                  frame_time: float, rng: np.random.Generator, distortion: bool = True,
                  bare: bool = False) -> Scan:  # fmt: skip
    """Simulate the sweep starting at ``frame_time``; ``noise`` is a merged noise config.

    ``bare=True`` only casts the primary rays and returns the clean scan (benchmark baseline).
    """
    sweep = sensor.sweep(frame_time, rng)
    n, rows = len(sweep.times), sweep.rows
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

    def to_scan(ranges: np.ndarray, sel: np.ndarray) -> np.ndarray:
        p_local = sweep.directions[sel] * ranges[sel, None]
        return np.einsum("nij,nj->ni", l2s_r[sel], p_local) + l2s_t[sel]

    if bare or not noise.get("enabled", True):
        sel = np.flatnonzero(hit)
        pts = np.column_stack([to_scan(r_clean, sel), i_clean[sel]]).astype(np.float32)
        labels = (material[sel] << 16).astype(np.uint32)
        return Scan(pts, labels, sweep.times[sel], pts.copy(), l2s_t[sel])

    # all random draws have fixed shapes, so results do not depend on which branch a ray takes
    u_glass, u_glass2, u_mixed, u_frac = rng.random((4, n))
    u_out, u_out_r, u_drop = rng.random((3, n))
    g_noise = rng.standard_normal(n)
    i_noise = rng.standard_normal(n)

    r_noisy = r_clean.copy()
    i_noisy = i_clean.copy()
    label = np.full(n, CLEAN, np.uint32)
    effect = np.full(n, nz.NONE, np.uint32)
    valid = hit.copy()

    # 1. glass
    gcfg = noise["glass"]
    glass = hit & (material == mat.GLASS)
    p_ref = nz.glass_reflect_prob(cos_inc, gcfg)
    do_ref = glass & (u_glass < p_ref)
    rest = glass & ~do_ref
    do_tr = rest & (u_glass2 < gcfg["transmit"])
    do_surf = rest & ~do_tr & (u_glass2 < gcfg["transmit"] + gcfg["surface"])
    valid &= ~(rest & ~do_tr & ~do_surf)
    effect[do_surf] = nz.GLASS_ECHO
    for mask, kind in ((do_ref, nz.REFLECT), (do_tr, nz.TRANSMIT)):
        idx = np.flatnonzero(mask)
        if len(idx) == 0:
            continue
        p_hit = org[idx] + d_world[idx] * t[idx, None]
        if kind == nz.REFLECT:
            d2 = nz.reflect(d_world[idx], normal[idx])
            o2 = p_hit - d_world[idx] * EPS
            gain = gcfg["ghost_gain"]
        else:
            d2 = d_world[idx]
            o2 = p_hit + d2 * EPS
            gain = gcfg["transmit_gain"]
        t2, prim2, n2 = caster.cast(o2, d2)
        total = t[idx] + t2 + (EPS if kind == nz.TRANSMIT else -EPS)
        ok = np.isfinite(t2) & (total <= sensor.max_range)
        good = idx[ok]
        valid[idx[~ok]] = False
        r_noisy[good] = total[ok]
        alb2 = caster.reflectivity[prim2[ok]].astype(np.float64)
        i_noisy[good] = gain * nz.intensity(alb2, np.sum(d2[ok] * n2[ok], axis=1), total[ok])
        label[good] = GHOST
        effect[good] = kind

    # 2. mixed pixels at depth edges (rays still clean)
    mcfg = noise["mixed"]
    partner = nz.depth_edge_partner(r_clean, sweep.neighbors, mcfg["edge_threshold_m"],
                                    mcfg.get("edge_relative", 0.0))  # fmt: skip
    cand = valid & (label == CLEAN) & ~glass & (partner >= 0) & (u_mixed < mcfg["prob"])
    idx = np.flatnonzero(cand)
    lo, hi = mcfg["fraction"]
    frac = lo + (hi - lo) * u_frac[idx]
    r_noisy[idx] = r_clean[idx] + frac * (r_clean[partner[idx]] - r_clean[idx])
    i_noisy[idx] = (1 - frac) * i_clean[idx] + frac * i_clean[partner[idx]]
    label[idx] = MIXED
    effect[idx] = nz.MIXED_FX

    # 3. spurious outliers (replace the return by one in front of the true surface)
    cand = valid & (label == CLEAN) & (effect == nz.NONE) & (u_out < noise["outlier"]["prob"])
    idx = np.flatnonzero(cand)
    r_noisy[idx] = sensor.min_range + u_out_r[idx] * (r_clean[idx] - sensor.min_range)
    i_noisy[idx] = 0.05 + 0.2 * u_out_r[idx]
    label[idx] = OUTLIER
    effect[idx] = nz.OUTLIER_FX

    # 4. dropout
    dcfg = noise["dropout"]
    p_drop = dcfg["prob"] + dcfg["low_intensity_prob"] * (i_noisy < dcfg["low_intensity"])
    valid &= ~(u_drop < p_drop)

    # 5. range and intensity noise
    sigma = float(sensor.cfg.get("range_sigma_m", 0.02)) + noise["foliage_extra_sigma_m"] * (
        material == mat.FOLIAGE
    )
    noisy_sel = valid & (label != OUTLIER)
    r_noisy = np.where(noisy_sel, r_noisy + sigma * g_noise, r_noisy)
    r_noisy = np.maximum(r_noisy, 0.05)
    i_noisy = np.clip(i_noisy + float(sensor.cfg.get("intensity_sigma", 0.02)) * i_noise, 0, 1)

    sel = np.flatnonzero(valid)
    lost = np.flatnonzero(hit & ~valid)
    pts = np.column_stack([to_scan(r_noisy, sel), i_noisy[sel]]).astype(np.float32)
    clean_sel = np.concatenate([sel, lost])
    clean = np.column_stack([to_scan(r_clean, clean_sel), i_clean[clean_sel]]).astype(np.float32)
    labels = (label[sel] | (material[sel] << 16) | (effect[sel] << 24)).astype(np.uint32)
    return Scan(pts, labels, sweep.times[sel].astype(np.float64), clean, l2s_t[sel])
