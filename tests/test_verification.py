"""Loop verification accepts a true loop under a yaw offset and rejects a wrong place."""

from __future__ import annotations

import numpy as np
import pytest

from dlc.geometry.se3 import inverse, make_pose, rotz, transform_points
from dlc.slam.verification import LoopVerifier


def structured_scene(seed: int, n: int = 40000) -> np.ndarray:
    """Ground plane + a few walls and boxes, distinct per seed (metres)."""
    rng = np.random.default_rng(seed)
    parts = [np.column_stack([rng.uniform(-30, 30, n), rng.uniform(-30, 30, n), np.zeros(n)])]
    for _ in range(6):
        cx, cy = rng.uniform(-20, 20, 2)
        w, d, h = rng.uniform(2, 8), rng.uniform(0.5, 6), rng.uniform(2, 6)
        m = n // 6
        face = rng.integers(0, 4, m)
        u, v = rng.uniform(0, 1, m), rng.uniform(0, h, m)
        x = np.where(face < 2, cx + (u - 0.5) * w, cx + np.where(face == 2, -w / 2, w / 2))
        y = np.where(face < 2, cy + np.where(face == 0, -d / 2, d / 2), cy + (u - 0.5) * d)
        parts.append(np.column_stack([x, y, v]))
    pts = np.concatenate(parts)
    return np.column_stack([pts, np.zeros(len(pts))]).astype(np.float32)


@pytest.mark.parametrize("method", ["open3d", "kiss"])
def test_true_loop_accepted_with_yaw_guess(method):
    world = structured_scene(0)
    candidate_T_query = make_pose(rotz(np.deg2rad(100)), [1.5, -1.0, 0.05])
    query = transform_points(inverse(candidate_T_query), world)
    noise = np.random.default_rng(1).normal(scale=0.02, size=(len(query), 3))
    query[:, :3] += noise.astype(np.float32)
    verifier = LoopVerifier(method=method)
    result = verifier.verify(query, world, initial_yaw_rad=np.deg2rad(95))
    assert result.accepted, result.reason
    np.testing.assert_allclose(result.candidate_T_query[:3, 3], [1.5, -1.0, 0.05], atol=0.1)
    yaw = np.arctan2(result.candidate_T_query[1, 0], result.candidate_T_query[0, 0])
    assert np.rad2deg(yaw) == pytest.approx(100, abs=0.5)


@pytest.mark.parametrize("method", ["open3d", "kiss"])
def test_prepared_map_verifies_as_the_array(method):
    """A map prepared once (thinned, normals, kd-tree) gives every start the result the raw
    array gives, and too small a map is still "too few points"."""
    world = structured_scene(0)
    candidate_T_query = make_pose(rotz(np.deg2rad(30)), [1.0, 0.5, 0.0])
    query = transform_points(inverse(candidate_T_query), world)
    verifier = LoopVerifier(method=method)
    prepared = verifier.prepare(world)
    assert verifier.prepare(prepared) is prepared
    for yaw in (27.0, 33.0):
        direct = verifier.verify(query, world, initial_yaw_rad=np.deg2rad(yaw))
        again = verifier.verify(query, prepared, initial_yaw_rad=np.deg2rad(yaw))
        assert direct.accepted and again.accepted
        assert again.fitness == pytest.approx(direct.fitness, abs=1e-9)
        np.testing.assert_allclose(again.candidate_T_query, direct.candidate_T_query, atol=1e-6)
    tiny = verifier.prepare(world[:10])
    assert verifier.verify(query, tiny).reason == "too few points"


def test_wrong_place_rejected():
    result = LoopVerifier().verify(structured_scene(3), structured_scene(4))
    assert not result.accepted
    assert result.structure_fitness < 0.5


def test_too_few_points_rejected():
    result = LoopVerifier().verify(np.zeros((10, 4), np.float32), structured_scene(0))
    assert not result.accepted and result.reason == "too few points"


def corridor(n: int = 30000, seed: int = 0) -> np.ndarray:
    """A straight corridor along x: floor and two flat walls 4 m apart, nothing across it."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-40, 40, n)
    side = rng.integers(0, 3, n)
    y = np.where(side == 0, rng.uniform(-2, 2, n), np.where(side == 1, -2.0, 2.0))
    z = np.where(side == 0, 0.0, rng.uniform(0, 3, n))
    return np.column_stack([x, y, z, np.zeros(n)]).astype(np.float32)


def test_an_alignment_that_holds_along_a_corridor_pins_no_loop():
    """The query 10 m further along a featureless corridor registers anywhere along it:
    distinctiveness near 0, rejected with min_distinctiveness (the default's 0.1 too, accepted
    with the gate off); a structured place is distinctive and kept."""
    walls = corridor()
    query = walls.copy()
    query[:, 0] -= 10.0  # seen from 10 m further along
    verifier = LoopVerifier(min_distinctiveness=0.3, max_translation_m=None)
    result = verifier.verify(query[np.abs(query[:, 0]) < 25], walls[np.abs(walls[:, 0]) < 25])
    assert result.distinctiveness < 0.3
    assert not result.accepted and result.reason.startswith("distinctiveness")
    near_query, near_walls = query[np.abs(query[:, 0]) < 25], walls[np.abs(walls[:, 0]) < 25]
    gate_off = LoopVerifier(min_distinctiveness=0.0, max_translation_m=None)
    assert gate_off.verify(near_query, near_walls).accepted
    assert not LoopVerifier(max_translation_m=None).verify(near_query, near_walls).accepted
    world = structured_scene(0)
    kept = verifier.verify(world, world)
    assert kept.accepted and kept.distinctiveness > 0.5


def test_the_loop_joins_the_keyframe_holding_most_inliers():
    """A candidate map of two keyframes' clouds: the query that matches the second one's
    joins it, and the distance cap is measured to that keyframe."""
    world = structured_scene(0)
    first = world[world[:, 0] < 0]
    second = world[world[:, 0] >= 0]
    cand_map = np.concatenate([first, second])
    owners = np.repeat([0, 1], [len(first), len(second)])
    anchors = np.array([[-40.0, 0.0, 0.0], [1.0, 0.0, 0.0]])  # the first keyframe far away
    query = second[second[:, 0] > 5]  # sees only the second keyframe's part
    verifier = LoopVerifier(method="open3d", max_translation_m=3.8)
    result = verifier.verify(query, cand_map, anchors=anchors, owners=owners)
    assert result.anchor == 1 and result.apart_m == pytest.approx(1.0, abs=0.05)
    assert result.accepted, result.reason
    alone = verifier.verify(query, cand_map, anchors=anchors[:1], owners=np.zeros_like(owners))
    assert alone.anchor == 0 and not alone.accepted  # 40 m from the first keyframe
