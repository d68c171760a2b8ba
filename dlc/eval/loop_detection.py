"""Loop-closure evaluation on ground truth: keyframes from GT poses, detectors run over them.

Independent of the odometry: keyframes are taken from the ground-truth trajectory (one every
``min_distance`` metres, or every ``every``-th frame), each keyframe's cloud is its scan
(``local_map_frames > 1`` accumulates the previous scans with GT poses into a local map in the
keyframe frame), optionally cleaned by a denoiser (its ``DenoiseResult.points``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from hydra.utils import instantiate, to_absolute_path
from omegaconf import DictConfig
from tqdm import tqdm

from dlc.denoise.base import Denoiser
from dlc.eval.loop_metrics import Detections
from dlc.keyframes import Keyframe, merge_local_map, select_keyframes
from dlc.loop.base import LoopDetector


def make_detector(node: DictConfig, sensor: dict) -> LoopDetector:
    """A detector from its ``configs/loop`` node (checkpoint paths taken from the working
    directory), built as a factory called with ``sensor`` (the ``configs/sensor`` mapping;
    every detector takes it, those that do not project with it ignore it)."""
    for key in ("checkpoint", "narrow_fov_checkpoint"):
        if node.get(key):
            node[key] = to_absolute_path(str(node[key]))
    return instantiate(node, _partial_=True)(sensor=sensor)


def keyframes_from_ground_truth(
    seq,
    min_distance: float = 2.0,
    every: int | None = None,
    max_keyframes: int | None = None,
    local_map_frames: int = 1,
    denoiser: Denoiser | None = None,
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
        earlier = list(range(max(0, i - local_map_frames + 1), i))
        if earlier:
            merged, _ = merge_local_map(
                seq.poses[i], seq.poses[earlier], [seq[j].points for j in earlier]
            )
            pts = np.concatenate([pts, merged])
        if denoiser is not None:
            pts = denoiser(pts).points.astype(np.float32)
        out.append(Keyframe.of_cloud(k, seq.poses[i], pts, i, float(seq.times[i])))
    return out


def run_detector(
    detector: LoopDetector, keyframes: Sequence, progress: bool = True, desc: str = "",
    k: int = 1,
) -> Detections:  # fmt: skip
    """Query then add every keyframe in order; the top-1 candidate per query (with ``k`` > 1
    also the best ``k``, :attr:`Detections.ranked`).

    Candidate ids are keyframe ids, which equal the keyframes' positions here.
    """
    n = len(keyframes)
    cand = np.full(n, -1, dtype=np.int64)
    score = np.full(n, -np.inf)
    yaw = np.zeros(n)
    ms = np.zeros(n)
    ranked = [] if k > 1 else None
    for i, kf in enumerate(tqdm(keyframes, desc=desc, disable=not progress)):
        t0 = time.perf_counter()
        found = detector.query(kf, k=k)
        ms[i] = 1e3 * (time.perf_counter() - t0)
        if found:
            cand[i], score[i], yaw[i] = found[0].candidate_id, found[0].score, found[0].yaw
        if ranked is not None:
            ranked.append([(c.candidate_id, c.score, c.yaw) for c in found])
        detector.add(kf)
    return Detections(cand=cand, score=score, yaw=yaw, time_ms=ms, ranked=ranked)
