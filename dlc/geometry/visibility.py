"""Line-of-sight cue of a cloud seen from its frame's origin (the sensor at the keyframe).

A LiDAR return is the first surface along its ray, so nothing else was seen in front of it in
that direction. A return behind glass (a reflection ghost placed at the total path length, or a
return transmitted through the pane) often has the pane's own weak echoes, or the real surface
it mirrors, in front of it. :func:`occlusion_gap` measures that per point: the cloud is binned by
azimuth and elevation around the origin, and each point gets ``1 - r_near / r``. Here ``r`` is its
range and ``r_near`` the smallest range in its elevation bin within ``azimuth_window`` azimuth
bins around its own. So the gap is 0 for the nearest return in its direction and approaches 1
for a point far behind another one. Points at the origin (a driver's "no return" zeros) take
no part and get 0. Depth edges and a local map merged from several poses give
real points a gap too, so it is a cue for D-Net's head (``visibility_feature``), not a decision.
"""

from __future__ import annotations

import numpy as np


def occlusion_gap(
    xyz: np.ndarray,
    azimuth_step_deg: float = 1.0,
    elevation_step_deg: float = 0.5,
    azimuth_window: int = 3,
) -> np.ndarray:
    """``float32 (N,)`` in ``[0, 1)``: each point's relative range gap to the nearest point in
    front of it along nearly the same ray (see the module docstring).

    Args:
        xyz: ``(N, >=3)`` points, metres, in the frame whose origin is the sensor.
        azimuth_step_deg / elevation_step_deg: bin size, degrees.
        azimuth_window: odd number of azimuth bins searched, centred on the point's own.
    """
    if azimuth_step_deg <= 0 or elevation_step_deg <= 0:
        raise ValueError("occlusion_gap: bin sizes must be positive degrees")
    if azimuth_window < 1 or azimuth_window % 2 == 0:
        raise ValueError(f"occlusion_gap: azimuth_window must be odd, got {azimuth_window}")
    p = np.asarray(xyz, dtype=np.float64)[:, :3]
    n = len(p)
    if n == 0:
        return np.zeros(0, np.float32)
    r = np.linalg.norm(p, axis=1)
    safe = np.maximum(r, 1e-9)
    n_az = max(1, int(round(360.0 / azimuth_step_deg)))
    n_el = max(1, int(np.ceil(180.0 / elevation_step_deg)))
    az = (np.degrees(np.arctan2(p[:, 1], p[:, 0])) + 180.0) / (360.0 / n_az)
    el = (np.degrees(np.arcsin(np.clip(p[:, 2] / safe, -1.0, 1.0))) + 90.0) / elevation_step_deg
    ia = np.floor(az).astype(np.int64) % n_az
    ie = np.clip(np.floor(el).astype(np.int64), 0, n_el - 1)
    seen = r > 1e-6  # zeros are no returns: they would hide every point in their direction
    image = np.full(n_el * n_az, np.inf)
    np.minimum.at(image, (ie * n_az + ia)[seen], r[seen])
    image = image.reshape(n_el, n_az)
    nearest = image.copy()
    for shift in range(1, azimuth_window // 2 + 1):  # azimuth wraps around
        nearest = np.minimum(nearest, np.roll(image, shift, axis=1))
        nearest = np.minimum(nearest, np.roll(image, -shift, axis=1))
    gap = np.where(seen, 1.0 - nearest[ie, ia] / safe, 0.0)
    return np.clip(gap, 0.0, 1.0).astype(np.float32)


__all__ = ["occlusion_gap"]
