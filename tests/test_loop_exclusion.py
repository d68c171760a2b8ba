"""Loop candidates are excluded by time and distance travelled (dlc.loop.base): a short
handheld loop is found, a revisit too soon or after standing still is not, the searchable
prefix matches a brute-force count, and the evaluation's ground truth never counts a pair the
detectors may not propose. A candidate whose yaw disagrees with the poses' heading change is
dropped."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dlc.errors import ConfigError, DataError
from dlc.eval.loop_ground_truth import distance_ground_truth, overlap_ground_truth
from dlc.geometry.se3 import inverse, make_pose, rotz, transform_points
from dlc.keyframes import Keyframe
from dlc.loop.base import (
    HEADING_TOLERANCE_DEG,
    NoLoopDetector,
    heading_disagreement_deg,
    travelled_m,
)
from dlc.loop.range_image import RangeProjection
from dlc.loop.scancontext import ScanContextDetector


def _world(rng: np.random.Generator) -> np.ndarray:
    """A ground plane and walls of random boxes around a 10 m x 10 m clearing (world frame)."""
    ground = np.c_[rng.uniform(-30, 30, (6000, 2)), np.full(6000, -1.5)]
    walls = []
    for _ in range(40):
        c = rng.uniform(-28, 28, 2)
        if np.all(np.abs(c) < 6):
            continue
        w, h = rng.uniform(1, 5, 2), rng.uniform(1, 8)
        s = rng.uniform(-0.5, 0.5, (300, 2)) * w
        side = rng.integers(0, 2, 300)
        s[side == 0, 0] = np.sign(s[side == 0, 0]) * w[0] / 2
        s[side == 1, 1] = np.sign(s[side == 1, 1]) * w[1] / 2
        walls.append(np.c_[c + s, rng.uniform(-1.5, h, 300)])
    return np.concatenate([ground, *walls])


def _keyframe(kid: int, pose: np.ndarray, time: float, world: np.ndarray) -> Keyframe:
    scan = transform_points(inverse(pose), world)
    scan = scan[np.linalg.norm(scan[:, :2], axis=1) < 40.0]
    return Keyframe.of_cloud(kid, pose, np.c_[scan, np.zeros(len(scan))].astype(np.float32),
                             time=time)  # fmt: skip


def _handheld_loop(duration_s: float) -> list[tuple[np.ndarray, float]]:
    """(pose, time) every 0.5 m around a 3 m x 2 m rectangle (10 m), walking along it, back
    at the start pose after ``duration_s`` seconds."""
    corners = np.array([[0, 0], [3, 0], [3, 2], [0, 2], [0, 0]], dtype=float)
    out = []
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        yaw = np.arctan2(*(b - a)[::-1])
        for f in np.arange(0.0, np.linalg.norm(b - a) - 1e-9, 0.5) / np.linalg.norm(b - a):
            out.append(make_pose(rotz(yaw), np.r_[a + f * (b - a), 0.0]))
    out.append(out[0].copy())  # back where it started, facing the same way
    times = np.linspace(0.0, duration_s, len(out))
    return list(zip(out, times, strict=True))


def _run(detector, keyframes: list[Keyframe]):
    """Add all but the last keyframe, then query with the last."""
    for kf in keyframes[:-1]:
        detector.add(kf)
    return detector.query(keyframes[-1], k=3)


def test_handheld_loop_after_35_s_and_10_m_is_found():
    world = _world(np.random.default_rng(0))
    kfs = [_keyframe(i, p, t, world) for i, (p, t) in enumerate(_handheld_loop(35.0))]
    assert len(kfs) == 21 and np.array_equal(kfs[-1].cloud(), kfs[0].cloud())
    found = _run(ScanContextDetector(), kfs)  # the defaults: 30 s, 8 m
    assert found and found[0].candidate_id == 0
    assert found[0].score == pytest.approx(1.0) and found[0].yaw == pytest.approx(0.0)
    # the ground truth (default settings) counts the same revisit
    gt = distance_ground_truth(
        np.arange(len(kfs)), np.stack([k.pose for k in kfs]), np.array([k.time for k in kfs])
    )
    assert 0 in gt.positives[-1]


def test_the_same_loop_29_s_after_the_start_gets_no_candidate():
    world = _world(np.random.default_rng(0))
    kfs = [_keyframe(i, p, t, world) for i, (p, t) in enumerate(_handheld_loop(29.0))]
    assert _run(ScanContextDetector(), kfs) == []
    # at exactly 30 s the start is old enough for the detector (the ground truth wants more)
    kfs = [_keyframe(i, p, t, world) for i, (p, t) in enumerate(_handheld_loop(30.0))]
    assert [c.candidate_id for c in _run(ScanContextDetector(), kfs)][:1] == [0]


def _stand_still() -> list[tuple[np.ndarray, float]]:
    """Keyframes every 2 m for 4 m, a 40 s stop (no keyframe while standing), 2 m on."""
    at = [(0.0, 0.0), (2.0, 1.0), (4.0, 2.0), (6.0, 43.0)]
    return [(make_pose(np.eye(3), [x, 0.0, 0.0]), t) for x, t in at]


def test_standing_still_for_40_s_gives_no_candidate():
    # A featureless corridor: every keyframe sees the same cloud, so any searchable keyframe
    # would be proposed.
    cloud = _world(np.random.default_rng(1)).astype(np.float32)
    kfs = [Keyframe.of_cloud(i, p, cloud, time=t) for i, (p, t) in enumerate(_stand_still())]
    assert _run(ScanContextDetector(), kfs) == []  # 41 s, but 2 m (6 m from the start)
    # time alone would let the keyframe it stopped at (2 m away) match
    fresh = [Keyframe.of_cloud(k.id, k.pose, cloud, time=k.time) for k in kfs]
    assert 2 in [c.candidate_id for c in _run(ScanContextDetector(min_travelled_m=0.0), fresh)]


def _database(steps, query_step, gap_s: float, travel_m: float):
    """A detector fed keyframes from (dt, dx, dy, dz) steps, and the query keyframe."""
    det = NoLoopDetector(min_time_gap_s=gap_s, min_travelled_m=travel_m)
    t, xyz, kfs = 0.0, np.zeros(3), []
    for i, (dt, *d) in enumerate([*steps, query_step]):
        t, xyz = t + dt, xyz + np.asarray(d)
        kfs.append(Keyframe(i, i, t, make_pose(np.eye(3), xyz)))
    for kf in kfs[:-1]:
        det.add(kf)
    return det, kfs


_step = st.tuples(
    st.sampled_from([0.0, 0.5, 3.0, 30.0]) | st.floats(0.0, 60.0),
    *[st.sampled_from([0.0, 2.0]) | st.floats(-5.0, 5.0)] * 3,
)


@settings(max_examples=200, deadline=None)
@given(
    steps=st.lists(_step, max_size=30),
    query_step=_step,
    gap_s=st.sampled_from([0.0, 30.0]) | st.floats(0.0, 100.0),
    travel_m=st.sampled_from([0.0, 8.0]) | st.floats(0.0, 50.0),
)
def test_searchable_count_equals_brute_force(steps, query_step, gap_s, travel_m):
    det, kfs = _database(steps, query_step, gap_s, travel_m)
    times = np.array([k.time for k in kfs])
    path = travelled_m(np.stack([k.pose for k in kfs]))
    ok = [j for j in range(len(kfs) - 1)
          if times[j] <= times[-1] - gap_s and path[j] <= path[-1] - travel_m]  # fmt: skip
    n = det.n_searchable(kfs[-1])
    assert n == len(ok) and ok == list(range(n))  # a prefix of the database


def test_keyframes_out_of_time_order_are_refused():
    det = NoLoopDetector()
    det.add(Keyframe(0, 0, 5.0, np.eye(4)))
    with pytest.raises(DataError, match="time order"):
        det.add(Keyframe(1, 1, 4.0, np.eye(4)))


def _mixed_trajectory(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Keyframe poses and times wandering in a 12 m square with stops of up to 60 s."""
    xyz, t, poses, times = np.zeros(3), 0.0, [], []
    for _ in range(300):
        if rng.random() < 0.1:
            t += rng.uniform(20.0, 60.0)  # stood still, then a step on
        xyz = np.clip(xyz + np.r_[rng.normal(0, 1.5, 2), 0.0], -6, 6)
        t += rng.uniform(0.2, 2.0)
        poses.append(make_pose(rotz(rng.uniform(-np.pi, np.pi)), xyz))
        times.append(t)
    return np.stack(poses), np.array(times)


def _searchable(poses: np.ndarray, times: np.ndarray) -> list[int]:
    det, n = NoLoopDetector(), []  # default settings
    for i, (pose, t) in enumerate(zip(poses, times, strict=True)):
        kf = Keyframe(i, i, float(t), pose)
        n.append(det.n_searchable(kf))
        det.add(kf)
    return n


def test_ground_truth_positives_are_always_searchable():
    poses, times = _mixed_trajectory(np.random.default_rng(2))
    gt = distance_ground_truth(np.arange(len(poses)), poses, times)  # default settings
    n = _searchable(poses, times)
    assert sum(len(p) for p in gt.positives) > 100  # plenty of revisits to check
    assert all(np.all(p < n[q]) for q, p in enumerate(gt.positives))
    # the stand-still case: old enough in time, within 4 m, but too little travel
    still_p, still_t = (np.stack([p for p, _ in _stand_still()]),
                        np.array([t for _, t in _stand_still()]))  # fmt: skip
    still = distance_ground_truth(np.arange(4), still_p, still_t)
    assert not still.has_loop.any() and _searchable(still_p, still_t) == [0, 0, 0, 0]
    assert (
        2 in distance_ground_truth(np.arange(4), still_p, still_t, min_travelled_m=0).positives[3]
    )


def test_overlap_ground_truth_keeps_the_travel_criterion():
    proj = RangeProjection(rows=16, cols=90, fov_up_deg=15.0, fov_down_deg=-15.0, max_range=50.0)
    world = _world(np.random.default_rng(3))
    poses = np.stack([p for p, _ in _stand_still()])
    times = np.array([t for _, t in _stand_still()])
    clouds = [transform_points(inverse(p), world) for p in poses]
    for travel, expect in ((8.0, False), (0.0, True)):
        gt = distance_ground_truth(np.arange(4), poses, times, min_travelled_m=travel)
        gt = overlap_ground_truth(gt, lambda i: clouds[i], proj, threshold=0.3)
        assert (2 in gt.positives[3]) is expect


def _drifted(kf: Keyframe, heading_error_deg: float) -> Keyframe:
    """``kf`` whose pose is turned by ``heading_error_deg`` about z (its cloud unchanged): a
    query whose odometry heading has drifted."""
    pose = kf.pose @ make_pose(rotz(np.radians(heading_error_deg)), np.zeros(3))
    return Keyframe.of_cloud(kf.id, pose, kf.cloud(), time=kf.time)


def test_a_candidate_whose_yaw_disagrees_with_the_poses_is_dropped():
    """Scan Context finds the start of the handheld loop with yaw 0; a query pose turned by
    90 deg (a look-alike cross street) loses it, one turned by 20 deg (drift) keeps it, and
    without the check (``heading_tolerance_deg=None``, Scan Context as published) it stays."""
    world = _world(np.random.default_rng(0))
    kfs = [_keyframe(i, p, t, world) for i, (p, t) in enumerate(_handheld_loop(35.0))]
    for turn, kept in ((0.0, True), (20.0, True), (-20.0, True), (90.0, False), (180.0, False)):
        detector = ScanContextDetector(heading_tolerance_deg=HEADING_TOLERANCE_DEG)
        found = _run(detector, kfs[:-1] + [_drifted(kfs[-1], turn)])
        assert (0 in [c.candidate_id for c in found]) == kept, turn
    found = _run(ScanContextDetector(), kfs[:-1] + [_drifted(kfs[-1], 90.0)])  # as published
    assert found and found[0].candidate_id == 0


@settings(max_examples=200, deadline=None)
@given(
    query_yaw=st.floats(-np.pi, np.pi),
    cand_yaw=st.floats(-np.pi, np.pi),
    error_deg=st.floats(-179.0, 179.0),
    turns=st.integers(-2, 2),
)
def test_heading_disagreement_is_the_wrapped_yaw_error(query_yaw, cand_yaw, error_deg, turns):
    """A detector yaw equal to the poses' heading change plus ``error_deg`` (plus whole
    turns) disagrees by ``|error_deg|``, whatever the two headings."""
    query = make_pose(rotz(query_yaw), np.array([1.0, 2.0, 0.0]))
    cand = make_pose(rotz(cand_yaw), np.array([-3.0, 0.5, 0.0]))
    yaw = cand_yaw - query_yaw + np.radians(error_deg) + 2 * np.pi * turns
    assert heading_disagreement_deg(yaw, query, cand) == pytest.approx(abs(error_deg), abs=1e-6)


@pytest.mark.parametrize("bad", [0.0, -5.0, 200.0, "wide", True])
def test_heading_tolerance_outside_0_180_is_refused(bad):
    with pytest.raises(ConfigError, match="heading_tolerance_deg"):
        ScanContextDetector(heading_tolerance_deg=bad)


def test_lcnet_checks_the_heading_by_default_and_the_baselines_do_not():
    """configs/loop: LC-Net's check at HEADING_TOLERANCE_DEG, Scan Context and MapClosures
    as published (the README's claim), and the code defaults agree."""
    import inspect

    from omegaconf import OmegaConf

    from dlc.config_path import config_dir
    from dlc.loop.lcnet import LCNetDetector

    loops = config_dir() / "loop"
    assert OmegaConf.load(loops / "lcnet.yaml").heading_tolerance_deg == HEADING_TOLERANCE_DEG
    for name in ("scancontext", "mapclosures"):
        assert OmegaConf.load(loops / f"{name}.yaml").heading_tolerance_deg is None
    default = inspect.signature(LCNetDetector).parameters["heading_tolerance_deg"].default
    assert default == HEADING_TOLERANCE_DEG
    assert ScanContextDetector().heading_tolerance_deg is None
    # the SLAM loop verifies LC-Net's best 3; the start of a recording is not described alone
    lcnet = OmegaConf.load(loops / "lcnet.yaml")
    code = inspect.signature(LCNetDetector).parameters
    assert (lcnet.top_k, lcnet.start_alone) == (3, False)
    assert (code["top_k"].default, code["start_alone"].default) == (3, False)
