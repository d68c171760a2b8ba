"""Candidate refinement (dlc.loop.refine): a near-miss candidate moves to the keyframe where
registration puts the query, through the detectors' common query (dlc.loop.base)."""

from __future__ import annotations

import numpy as np
import pytest

from dlc.errors import ConfigError
from dlc.geometry.se3 import inverse, make_pose, rotz, transform_points
from dlc.keyframes import Keyframe
from dlc.loop.base import LoopCandidate, LoopDetector
from dlc.loop.refine import CandidateRefiner, make_refiner
from dlc.loop.scancontext import ScanContextDetector

SPACING_M = 2.0


def _street(seed: int = 0, length_m: float = 80.0) -> np.ndarray:
    """World points (metres): ground, two facades with recesses, and boxes along x, distinct
    along the street so that only one offset registers."""
    rng = np.random.default_rng(seed)
    n = 30000
    parts = [np.column_stack([rng.uniform(-5, length_m + 5, n), rng.uniform(-8, 8, n),
                              np.zeros(n)])]  # fmt: skip
    for side in (-8.0, 8.0):
        x = rng.uniform(-5, length_m + 5, n)
        recess = 1.5 * (np.floor(x / 7.0) % 3 == 0) * np.sign(side)
        parts.append(np.column_stack([x, np.full(n, side) + recess, rng.uniform(0, 6, n)]))
    for cx in rng.uniform(0, length_m, 25):
        cy, w, h = rng.uniform(-6, 6), rng.uniform(0.3, 1.5), rng.uniform(0.5, 3)
        m = 800
        parts.append(np.column_stack([cx + rng.uniform(-w, w, m), cy + rng.uniform(-w, w, m),
                                      rng.uniform(0, h, m)]))  # fmt: skip
    pts = np.concatenate(parts)
    return np.column_stack([pts, np.zeros(len(pts))]).astype(np.float32)


def _seen_from(world: np.ndarray, pose: np.ndarray, radius_m: float = 25.0) -> np.ndarray:
    """The points within ``radius_m`` of world_T_lidar ``pose``, in its LiDAR frame."""
    near = np.linalg.norm(world[:, :2] - pose[:2, 3], axis=1) < radius_m
    local = transform_points(inverse(pose), world[near, :3].astype(np.float64))
    return np.column_stack([local, world[near, 3]]).astype(np.float32)


def _drive(world: np.ndarray, n: int) -> list[Keyframe]:
    """``n`` keyframes heading +x, every SPACING_M metres, 10 s apart."""
    out = []
    for k in range(n):
        pose = make_pose(np.eye(3), [k * SPACING_M, 0.0, 0.0])
        out.append(Keyframe.of_cloud(k, pose, _seen_from(world, pose), k, 10.0 * k))
    return out


def test_refiner_moves_a_near_miss_to_the_registered_place():
    world = _street()
    keyframes = _drive(world, 30)
    refiner = CandidateRefiner()
    for kf in keyframes:
        refiner.add(kf.cloud())
    poses = np.stack([kf.pose for kf in keyframes])
    # an opposite-direction revisit at x = 30.4 m; the detector said keyframe 18 (x = 36 m)
    query_pose = make_pose(rotz(np.pi - 0.05), [30.4, 0.3, 0.0])
    query = _seen_from(world, query_pose)
    at, yaw, weight = refiner.refine(query, 18, np.pi, poses)
    assert at == 15  # x = 30 m
    assert weight == 1.0  # the recesses and boxes pin the place down along the street
    true_yaw = np.arctan2(*(inverse(query_pose) @ poses[15])[[1, 0], 0])
    assert abs(np.angle(np.exp(1j * (yaw - true_yaw)))) < np.deg2rad(1.0)
    # the answer stays within radius_m of the candidate and among the searchable entries
    near_only = CandidateRefiner(radius_m=3.0)
    for kf in keyframes:
        near_only.add(kf.cloud())
    assert near_only.refine(query, 18, np.pi, poses)[0] == 17
    # a query at x = 36.4 m when only keyframes up to x = 32 m are searchable
    ahead = _seen_from(world, make_pose(rotz(np.pi), [36.4, 0.0, 0.0]))
    assert refiner.refine(ahead, 15, np.pi, poses[:17])[0] == 16


def test_refiner_keeps_the_candidate_when_it_cannot_register():
    world = _street()
    keyframes = _drive(world, 5)
    refiner = CandidateRefiner()
    for kf in keyframes[:-1]:
        refiner.add(kf.cloud())
    refiner.add(None)  # a keyframe without a description
    poses = np.stack([kf.pose for kf in keyframes])
    few = np.zeros((10, 4), np.float32)
    assert refiner.refine(few, 2, 0.3, poses) == (2, 0.3, 1.0)
    assert refiner.refine(keyframes[1].cloud(), 4, 0.3, poses) == (4, 0.3, 1.0)


def _flat_street(length_m: float = 80.0) -> np.ndarray:
    """World points: ground and two flat facades along x, the same at every x."""
    x = np.arange(-5.0, length_m + 5.0, 0.25)
    height = np.arange(0.0, 6.0, 0.25)
    across = np.arange(-8.0, 8.0, 0.25)
    gx, gy = np.meshgrid(x, across)
    parts = [np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])]
    for side in (-8.0, 8.0):
        fx, fz = np.meshgrid(x, height)
        parts.append(np.column_stack([fx.ravel(), np.full(fx.size, side), fz.ravel()]))
    pts = np.concatenate(parts)
    return np.column_stack([pts, np.zeros(len(pts))]).astype(np.float32)


def test_distinctiveness_scores_a_featureless_street_as_no_place():
    world = _flat_street()
    keyframes = _drive(world, 30)
    poses = np.stack([kf.pose for kf in keyframes])
    query = _seen_from(world, make_pose(np.eye(3), [30.0, 0.0, 0.0]))
    scored, unscored = CandidateRefiner(), CandidateRefiner(min_distinctiveness=0)
    for kf in keyframes:
        scored.add(kf.cloud())
        unscored.add(kf.cloud())
    # it registers to any keyframe along the street: nothing but the ends of the field of view
    # tells one place from another (the street with recesses and boxes keeps weight 1)
    assert scored.refine(query, 15, 0.0, poses).weight < 0.3
    assert unscored.refine(query, 15, 0.0, poses).weight == 1.0


class _FirstEntry(LoopDetector):
    """Always answers the oldest searchable entry with score 1 and yaw 0."""

    name = "first"

    def _add(self, kf_id, points):
        pass

    def _add_empty(self, kf_id):
        pass

    def _query(self, kf_id, points, k, n_searchable):
        return [LoopCandidate(self.ids[0], 1.0, 0.0), LoopCandidate(self.ids[1], 0.5, 0.0)]


def test_detectors_refine_through_the_common_query():
    world = _street()
    keyframes = _drive(world, 12)
    query_pose = make_pose(rotz(0.04), [4.3, -0.2, 0.0])
    query = Keyframe.of_cloud(99, query_pose, _seen_from(world, query_pose), 99, 500.0)

    def detector(refine):
        det = _FirstEntry(refine=refine, min_travelled_m=0.0)
        for kf in keyframes:
            det.add(kf)
        return det

    assert [c.candidate_id for c in detector(False).query(query, k=2)] == [0, 1]
    found = detector(True).query(query, k=2)
    # both candidates register to keyframe 2 (x = 4 m): one answer, with the better score
    assert [(c.candidate_id, c.score) for c in found] == [(2, 1.0)]
    assert found[0].yaw == pytest.approx(-0.04, abs=np.deg2rad(1.0))


def test_the_common_query_weights_a_featureless_alignment_down():
    world = _flat_street()
    keyframes = _drive(world, 12)
    query_pose = make_pose(np.eye(3), [4.0, 0.0, 0.0])
    query = Keyframe.of_cloud(99, query_pose, _seen_from(world, query_pose), 99, 500.0)

    def score(refine):
        det = _FirstEntry(refine=refine, min_travelled_m=0.0)
        for kf in keyframes:
            det.add(kf)
        return det.query(query, k=1)[0].score

    assert score({"min_distinctiveness": 0}) == 1.0  # weight off: the detector's score
    assert score(True) < 0.3  # on: the street looks the same 3 m along


def test_refine_auto_follows_the_context():
    assert ScanContextDetector(refine="auto", context_m=0).refiner() is None
    assert isinstance(ScanContextDetector(refine="auto", context_m=20).refiner(), CandidateRefiner)
    assert ScanContextDetector(refine={"radius_m": 5}).refiner().radius_m == 5
    with pytest.raises(ConfigError, match="auto, true, false"):
        ScanContextDetector(refine="yes")
    with pytest.raises(ConfigError, match="unknown keys"):
        make_refiner({"radius": 5})
    with pytest.raises(ConfigError, match="voxel_size_m=0: voxel_size_m, shift_m, inlier_m"):
        CandidateRefiner(voxel_size_m=0)
    with pytest.raises(ConfigError, match="min_distinctiveness=-1"):
        CandidateRefiner(min_distinctiveness=-1)
