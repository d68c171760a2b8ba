"""Loop-closure evaluation on ground truth: keyframes from GT poses, detectors run over them.

Independent of the odometry: keyframes are taken from the ground-truth trajectory (one every
``min_distance`` metres, or every ``every``-th frame), each keyframe's cloud is its scan
(``local_map_frames > 1`` accumulates the previous scans with GT poses into a local map in the
keyframe frame), optionally cleaned by a denoiser. Keyframes are
:class:`dlc.slam.keyframes.Keyframe` objects when that module exists, else
:class:`dlc.loop.base.SimpleKeyframe`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
from tqdm import tqdm

from dlc.geometry.se3 import inverse, transform_points
from dlc.loop.base import LoopDetector, SimpleKeyframe
from dlc.loop.ground_truth import select_keyframes
from dlc.loop.metrics import Detections


def _make_keyframe(kf_id: int, frame_index: int, time_s: float, pose: np.ndarray, pts):
    try:
        from dlc.slam.keyframes import Keyframe

        return Keyframe(
            id=kf_id, frame_index=frame_index, time=time_s, pose=pose, scan=pts, local_map=pts
        )
    except (ImportError, TypeError):
        return SimpleKeyframe(kf_id, pose, pts, time_s)


def keyframes_from_ground_truth(
    seq,
    min_distance: float = 2.0,
    every: int | None = None,
    max_keyframes: int | None = None,
    local_map_frames: int = 1,
    denoise: Callable[[np.ndarray], np.ndarray] | None = None,
    progress: bool = True,
) -> list:
    """Keyframes of a sequence with GT poses (``seq.poses``, world_T_lidar)."""
    idx = select_keyframes(seq.poses, min_distance=min_distance, every=every)
    if max_keyframes:
        idx = idx[: int(max_keyframes)]
    out = []
    for k, i in enumerate(tqdm(idx, desc=f"keyframes {seq.name}", disable=not progress)):
        i = int(i)
        pts = seq[i].points
        if local_map_frames > 1:
            parts = [pts]
            for j in range(max(0, i - local_map_frames + 1), i):
                rel = inverse(seq.poses[i]) @ seq.poses[j]
                parts.append(transform_points(rel, seq[j].points))
            pts = np.concatenate(parts)
        if denoise is not None:
            pts = denoise(pts)
        out.append(_make_keyframe(k, i, float(seq.times[i]), seq.poses[i], pts))
    return out


def run_detector(
    detector: LoopDetector, keyframes: Sequence, progress: bool = True, desc: str = ""
) -> Detections:
    """Query then add every keyframe in order; the top-1 candidate per query.

    Candidate ids are keyframe ids, which equal the keyframes' positions here.
    """
    n = len(keyframes)
    cand = np.full(n, -1, dtype=np.int64)
    score = np.full(n, -np.inf)
    yaw = np.zeros(n)
    ms = np.zeros(n)
    for i, kf in enumerate(tqdm(keyframes, desc=desc, disable=not progress)):
        t0 = time.perf_counter()
        found = detector.query(kf, k=1)
        ms[i] = 1e3 * (time.perf_counter() - t0)
        if found:
            cand[i], score[i], yaw[i] = found[0].candidate_id, found[0].score, found[0].yaw
        detector.add(kf)
    return Detections(cand=cand, score=score, yaw=yaw, time_ms=ms)
