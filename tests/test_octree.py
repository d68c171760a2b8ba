"""Octree backend against brute force: property tests (hypothesis) and degenerate inputs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dlc.errors import ConfigError
from dlc.geometry.neighbors import build
from dlc.geometry.neighbors import octree as octree_mod

pytestmark = pytest.mark.skipif(
    not octree_mod.available(), reason="native dlc._octree not built (make setup)"
)

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def brute_dist(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``(Q, N)`` distances computed the numpy way (the octree's definition of "within r")."""
    return np.linalg.norm(q[:, None, :] - p[None, :, :], axis=2)


# clouds: a few clusters on a coarse lattice (ties and exact boundary distances) plus noise
coord = st.one_of(
    st.integers(-4, 4).map(lambda v: v * 0.25),
    st.floats(-2, 2, allow_nan=False, width=64),
)
clouds = st.integers(1, 120).flatmap(lambda n: arrays(np.float64, (n, 3), elements=coord))
queries = st.integers(0, 12).flatmap(lambda n: arrays(np.float64, (n, 3), elements=coord))
radii = st.one_of(st.sampled_from([0.0, 0.25, 0.5, 2**0.5 * 0.25, 1.0]), st.floats(0, 3))
params = st.tuples(st.integers(1, 8), st.sampled_from([0.0, 0.1, 1.0]))  # bucket, min_extent


@SETTINGS
@given(clouds, queries, radii, params)
def test_radius_is_exactly_brute_force(pts, q, r, bp):
    idx = build(pts, "octree", bucket_size=bp[0], min_extent=bp[1], workers=2)
    got = idx.radius(q, r)
    d = brute_dist(q, pts)
    assert len(got) == len(q)
    for row, g in zip(d, got, strict=True):
        np.testing.assert_array_equal(g, np.flatnonzero(row <= r))  # same set, sorted
    np.testing.assert_array_equal(idx.radius_count(q, r), (d <= r).sum(axis=1))
    if len(q):
        per_query = np.linspace(0, r, len(q))
        np.testing.assert_array_equal(
            idx.radius_count(q, per_query), (d <= per_query[:, None]).sum(axis=1)
        )
    # the indexed points as queries take the octree-order path: same answer
    self_lists = idx.radius(pts, r)
    ds = brute_dist(pts, pts)
    assert all(
        np.array_equal(g, np.flatnonzero(row <= r)) for row, g in zip(ds, self_lists, strict=True)
    )


@SETTINGS
@given(clouds, queries, st.integers(1, 20), params)
def test_knn_distances_equal_brute_force(pts, q, k, bp):
    idx = build(pts, "octree", bucket_size=bp[0], min_extent=bp[1], workers=2)
    d, i = idx.knn(q, k)
    full = brute_dist(q, pts)
    ref = np.sort(full, axis=1)
    ref = np.concatenate([ref, np.repeat(ref[:, -1:], max(0, k - len(pts)), 1)], 1)[:, :k]
    assert d.shape == i.shape == (len(q), k)
    np.testing.assert_array_equal(d, ref)
    np.testing.assert_array_equal(np.take_along_axis(full, i, 1), d)  # indices match distances
    if k <= len(pts):
        assert all(len(set(row.tolist())) == k for row in i)


def candidates(row: np.ndarray, r: float, rmax: float, cap: int | None, kmax: int):
    """Points a draw within ``r`` may return, and whether that set is exact (no distance tie
    at the cap): the whole ball, or with a cap the max(cap, kmax) nearest inside the largest."""
    inside = np.flatnonzero(row <= r)
    if cap is None:
        return inside, True
    c = min(max(cap, kmax), len(row))
    if (row <= rmax).sum() <= c:
        return inside, True
    kth = np.sort(row)[c - 1]
    return np.flatnonzero((row <= r) & (row <= kth)), bool((row <= kth).sum() == c)


@SETTINGS
@given(clouds, st.floats(0.05, 2.0), st.floats(0.05, 2.0), st.integers(1, 20), st.integers(0, 99))
def test_sampling_within_r_distinct_padded_seeded(pts, r1, r2, k, seed):
    idx = build(pts, "octree", bucket_size=4, workers=2)
    ks = (k, k + 1)
    # shifted queries (one traversal each) and the points themselves (one per leaf octant)
    for q, cap in itertools.product((pts[:15] + 0.01, pts), (None, 8)):
        full = brute_dist(q, pts)
        a = idx.sample_two_radii(q, (r1, r2), ks, rng=seed, nearest_cap=cap)
        b, counts = idx.sample_two_radii(
            q, (r1, r2), ks, rng=seed, max_candidates=5, return_counts=True, nearest_cap=cap
        )
        count_cap = min(max(5, max(ks)), len(pts))
        for c, r in zip(counts.T, (r1, r2), strict=True):  # points inside each ball, capped
            np.testing.assert_array_equal(c, np.minimum((full <= r).sum(1), count_cap))
        for s_a, s_b, r, kk in zip(a, b, (r1, r2), ks, strict=True):
            np.testing.assert_array_equal(s_a, s_b)  # reproducible
            assert s_a.shape == (len(q), kk) and s_a.dtype == np.int64
            for row, srow in zip(full, s_a, strict=True):
                allowed, exact = candidates(row, r, max(r1, r2), cap, max(ks))
                if len(allowed) == 0:  # empty ball -> the nearest point
                    assert (row[srow] == row.min()).all()
                    continue
                assert np.isin(srow, allowed).all(), "sampled a point outside the ball"
                distinct = len(set(srow.tolist()))
                if not exact:
                    continue
                assert distinct == min(kk, len(allowed))  # no duplicates unless too few
                if len(allowed) < kk:  # all candidates, then repeated cyclically
                    assert set(srow.tolist()) == set(allowed.tolist())
                    np.testing.assert_array_equal(srow[len(allowed) :], srow[: kk - len(allowed)])


def test_sampling_independent_of_threads_and_random():
    pts = np.random.default_rng(0).uniform(-3, 3, (4000, 3))
    one = build(pts, "octree", workers=1).sample_two_radii(pts, (0.3, 1.0), (16, 16), rng=5)
    two = build(pts, "octree", workers=2).sample_two_radii(pts, (0.3, 1.0), (16, 16), rng=5)
    other = build(pts, "octree", workers=2).sample_two_radii(pts, (0.3, 1.0), (16, 16), rng=6)
    for a, b, c in zip(one, two, other, strict=True):
        np.testing.assert_array_equal(a, b)
        assert (a != c).mean() > 0.5
    # arbitrary queries (per-query traversal, not per leaf) are seeded the same way
    q = pts + 1e-9
    moved = [build(pts, "octree", workers=w).sample_two_radii(q, (0.3, 1.0), (16, 16), rng=5)
             for w in (1, 2)]  # fmt: skip
    for a, b in zip(*moved, strict=True):
        np.testing.assert_array_equal(a, b)


def test_uniform_whole_ball_sampling_covers_the_ball():
    """Every point of the ball is drawn about equally often (whatever max_candidates)."""
    pts = np.random.default_rng(1).uniform(-1, 1, (3000, 3))
    idx = build(pts, "octree", bucket_size=8)
    q = np.zeros((2000, 3))
    s = idx.sample_within(q, 0.5, 16, rng=0, max_candidates=4)
    inside = np.flatnonzero(np.linalg.norm(pts, axis=1) <= 0.5)
    counts = np.bincount(s.ravel(), minlength=len(pts))[inside]
    assert (counts > 0).all() and np.isin(np.unique(s), inside).all()
    expected = s.size / len(inside)
    assert abs(counts.mean() - expected) < 1e-9 and counts.std() < 0.35 * expected


def test_degenerate_clouds():
    same = np.ones((50, 3))
    idx = build(same, "octree", bucket_size=2)
    assert len(idx.radius(np.ones((1, 3)), 0.0)[0]) == 50  # radius 0: exact duplicates
    assert len(idx.radius(np.ones((1, 3)) + 1e-6, 0.0)[0]) == 0
    d, i = idx.knn(np.zeros((2, 3)), 60)  # k > N pads with the farthest
    assert d.shape == (2, 60) and np.allclose(d, np.sqrt(3))
    s = idx.sample_within(np.ones((3, 3)), 0.1, 16, rng=0)
    assert all(len(set(r.tolist())) == 16 for r in s)
    line = np.c_[np.linspace(0, 10, 1001), np.zeros(1001), np.zeros(1001)]  # collinear
    idx = build(line, "octree", bucket_size=4)
    got = idx.radius(line[500:501], 0.05)[0]
    np.testing.assert_array_equal(got, np.arange(495, 506))
    one = build(np.array([[1.0, 2.0, 3.0]]), "octree")
    assert one.knn(np.zeros((1, 3)), 3)[1].tolist() == [[0, 0, 0]]
    assert one.sample_within(np.zeros((1, 3)), 0.5, 4, rng=0).tolist() == [[0, 0, 0, 0]]
    assert one.radius(np.zeros((1, 3)), 1.0)[0].size == 0


def test_empty_queries_and_errors():
    pts = np.random.default_rng(2).normal(size=(100, 3))
    idx = build(pts, "octree")
    empty = np.zeros((0, 3))
    assert idx.radius(empty, 0.5) == [] and idx.count(empty, 0.5).shape == (0,)
    assert idx.knn(empty, 4)[0].shape == (0, 4)
    assert [a.shape for a in idx.sample_two_radii(empty, (0.3, 1.0), (16, 8))] == [
        (0, 16),
        (0, 8),
    ]
    bad = np.array([[0.0, np.nan, 0.0]])
    for call in (
        lambda: idx.radius(bad, 0.5),
        lambda: idx.knn(bad, 2),
        lambda: idx.sample_within(bad, 0.5, 4),
    ):
        with pytest.raises(ValueError, match="NaN"):
            call()
    with pytest.raises(ValueError, match="NaN"):
        build(np.array([[np.inf, 0.0, 0.0]]), "octree")
    with pytest.raises(ValueError, match="radius"):
        idx.radius(pts[:1], -1.0)
    with pytest.raises(ValueError, match="radii"):
        idx.sample_within(pts[:1], 0.0, 4)
    with pytest.raises(ValueError, match="empty"):
        build(np.zeros((0, 3)), "octree").sample_within(np.zeros((1, 3)), 0.1, 4)
    with pytest.raises(ConfigError, match="bucket_size"):
        build(pts, "octree", bucket_size=0)
    with pytest.raises(ConfigError, match="workers"):
        build(pts, "octree", workers=0)


def test_missing_native_module_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(octree_mod, "_octree", None)
    monkeypatch.setattr(octree_mod, "_IMPORT_ERROR", ImportError("no module named dlc._octree"))
    with pytest.raises(ConfigError, match="make setup.*kdtree") as info:
        build(np.zeros((4, 3)), "octree")
    assert isinstance(info.value, ImportError)
    assert build(np.zeros((4, 3)), "kdtree").knn(np.zeros((1, 3)), 1)[0][0, 0] == 0.0


def test_kitti_scan_matches_kdtree(shared_data):
    from dlc.io.kitti import read_scan

    velodyne = shared_data / "kitti00_first16" / "sequences" / "00" / "velodyne"
    scan = read_scan(velodyne / "000000.bin")
    xyz = scan[::4, :3].astype(np.float64)
    ours, ref = build(xyz, "octree"), build(xyz, "kdtree")
    q = xyz[::50]
    for a, b in zip(ours.radius(q, 1.0), ref.radius(q, 1.0), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(ours.knn(q, 16)[0], ref.knn(q, 16)[0], atol=1e-12)
