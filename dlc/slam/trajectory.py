"""Trajectory bookkeeping of a run: poses of unreadable frames, back-end corrections.

Poses are ``(4, 4)`` world_T_lidar at the frame times ``times`` (seconds).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence

import numpy as np

from dlc.geometry.se3 import interpolate_pose, inverse


def fill_skipped(poses: list, times: np.ndarray, pending: Sequence[int], before: int | None,
                 after: int | None, skipped: Collection[int]) -> None:  # fmt: skip
    """Poses of the unreadable frames ``pending`` (in place) from the good frames around them.

    Between two good frames ``before`` and ``after``: interpolated in time. Leading frames
    (no ``before``) hold the first good pose; trailing frames (no ``after``) are extrapolated
    at the constant velocity of the last two good frames (``skipped``: every unreadable frame
    so far, never used as a support); with no good frame at all, the identity.
    """
    for j in pending:
        if before is not None and after is not None:
            alpha = (times[j] - times[before]) / max(times[after] - times[before], 1e-12)
            poses[j] = interpolate_pose(poses[before], poses[after], alpha)
        elif after is not None:  # leading bad frames: hold the first good pose
            poses[j] = poses[after].copy()
        elif before is not None:
            prev = before - 1
            while prev >= 0 and prev in skipped:
                prev -= 1
            if prev < 0:
                poses[j] = poses[before].copy()
            else:
                alpha = (times[j] - times[prev]) / max(times[before] - times[prev], 1e-12)
                poses[j] = interpolate_pose(poses[prev], poses[before], alpha)
        else:
            poses[j] = np.eye(4)


def refill_skipped(poses: list, times: np.ndarray, skipped: Sequence[int]) -> None:
    """:func:`fill_skipped` for every run of consecutive unreadable frames (in place), e.g.
    after a front end replaced the poses of the good frames."""
    skipped_set = set(skipped)
    good = [i for i in range(len(poses)) if i not in skipped_set]
    groups: list[list[int]] = []
    for j in sorted(skipped_set):
        if groups and groups[-1][-1] == j - 1:
            groups[-1].append(j)
        else:
            groups.append([j])
    for group in groups:
        before = max((g for g in good if g < group[0]), default=None)
        after = min((g for g in good if g > group[-1]), default=None)
        fill_skipped(poses, times, group, before, after, skipped)


def frame_keyframes(keyframe_frames: Mapping[int, int], n_frames: int) -> list[int]:
    """For every frame, the id of the latest keyframe at or before it (``keyframe_frames``:
    keyframe id -> frame index; frames before the first keyframe get the first)."""
    by_frame = sorted((frame, key) for key, frame in keyframe_frames.items())
    out, j, current = [], 0, by_frame[0][1]
    for i in range(n_frames):
        while j < len(by_frame) and by_frame[j][0] <= i:
            current = by_frame[j][1]
            j += 1
        out.append(current)
    return out


def corrected_trajectory(poses: Sequence[np.ndarray], keyframe_frames: Mapping[int, int],
                         odometry: Mapping[int, np.ndarray],
                         optimised: Mapping[int, np.ndarray]) -> list[np.ndarray]:  # fmt: skip
    """Every frame's pose moved with its keyframe: ``optimised x odometry^-1 x pose``
    (the frame's odometry offset from the keyframe kept); frames whose keyframe has no
    optimised pose stay as they are."""
    corrections = {k: optimised[k] @ inverse(odometry[k]) for k in optimised}
    owner = frame_keyframes(keyframe_frames, len(poses))
    return [
        corrections[owner[i]] @ pose if owner[i] in corrections else pose
        for i, pose in enumerate(poses)
    ]
